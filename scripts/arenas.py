"""Evaluate a protocol on many arenas of the procedural family: the held-out number.

    python scripts/arenas.py --arenas 64 --seeds 4          # the test split (the default)
    python scripts/arenas.py --split train --arenas 16      # tuning: the train split
    python scripts/arenas.py --noise-free                   # no wheel slip, tasks from the spawn itself
    python scripts/arenas.py --resume runs/arenas-X         # run the buckets a stopped run did not finish

Every arena of the split from `--first` on is explored and navigated with `--seeds` seeds
(seed i of the split, folded with the arena's key), arenas bucketed by their number of
places, each bucket one compiled program over (arena, seed) pairs (`soiam_jax.family`).
Success is a declared arrival within the radius (`soiam_jax.metrics`). Writes
results.json (every arena's outcomes per place and seed, the summary, the timing) and
grid.png (arenas × places, coloured by success) to `--out`. results.json is rewritten after
every bucket, so `--resume` of a stopped run keeps its finished buckets and runs the rest
(with the stopped run's own arguments).
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import pathlib
import sys
import time

ROOT = pathlib.Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))


def parse(argv):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--split", default=None, choices=("train", "test"), help="whose arenas and seeds (default: test)")
    p.add_argument("--arenas", type=int, default=64, help="number of arenas (default 64)")
    p.add_argument("--first", type=int, default=0, help="index of the first arena in the split (default 0)")
    p.add_argument("--seeds", type=int, default=4, help="seeds per arena (default 4)")
    p.add_argument("--protocol", default="tour", help="a single-phase guided protocol (default tour)")
    p.add_argument("--noise-free", action="store_true", help="world.action_noise=0 and eval.spawn_jitter=0")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="any config field, as for sweep.py")
    p.add_argument("--chunk", type=int, default=16, help="(arena, seed) pairs per call (default 16)")
    p.add_argument("--gallery", type=int, default=12, help="draw up to this many false arrivals (default 12; 0: none)")
    p.add_argument("--out", default=None, help="output directory (default runs/arenas-<timestamp> in the current directory)")
    p.add_argument("--resume", default=None, metavar="DIR", help="finish the stopped run in DIR (its own arguments)")
    return p.parse_args(argv)


DEFAULTS = vars(parse([]))
RUN_ARGS = ("split", "arenas", "first", "seeds", "protocol", "noise_free", "set", "chunk", "gallery")


def resumed(args):
    """(args, arenas, timing) of the stopped run in `args.resume`: its arguments (a run goes
    on as it began) and the buckets it finished. ValueError when there is nothing to go on
    from, or when it was already complete."""
    out = pathlib.Path(args.resume)
    path = out / "results.json"
    if not path.is_file():
        raise ValueError(f"--resume: {path} does not exist (nothing to resume)")
    try:
        saved = json.loads(path.read_text())
        run_args, arenas, timing = saved["args"], saved["arenas"], saved["timing"]
    except (json.JSONDecodeError, KeyError, TypeError) as error:
        raise ValueError(f"--resume: {path} is damaged or not an arenas run ({error})") from None
    if saved.get("complete"):
        raise ValueError(f"--resume: the run in {out} is complete")
    finished = {t["places"] for t in timing}
    if any(len(a["places"]) not in finished for a in arenas):
        raise ValueError(f"--resume: {path} holds arenas of an unfinished bucket")
    given = {k: getattr(args, k) for k in RUN_ARGS if getattr(args, k) != DEFAULTS[k] and getattr(args, k) != run_args[k]}
    if given:
        raise ValueError(f"--resume goes on with the stopped run's own arguments; drop {', '.join(sorted(given))}")
    merged = argparse.Namespace(**{**vars(args), **{k: run_args[k] for k in RUN_ARGS}, "out": str(out)})
    return merged, arenas, timing


def main(argv=None) -> int:
    args = parse(sys.argv[1:] if argv is None else argv)
    import jax
    import numpy as np

    from soiam_jax import experiment, family, programs, protocols, splits, sweep

    programs.enable_cache()
    arenas, timing = [], []
    try:
        if args.resume:
            args, arenas, timing = resumed(args)
        split_name = args.split or splits.REPORTING_DEFAULT
        if args.arenas < 1 or args.seeds < 1 or args.chunk < 1 or args.gallery < 0:
            raise ValueError("--arenas, --seeds and --chunk must be at least 1, --gallery at least 0")
        split = splits.get(split_name)
        split.arena_key(args.first + args.arenas - 1)
        protocol = protocols.get(args.protocol)
        overrides = list(args.set) + (["world.action_noise=0", "eval.spawn_jitter=0"] if args.noise_free else [])
        groups = family.buckets(split_name, range(args.first, args.first + args.arenas))
    except ValueError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    out = pathlib.Path(args.out or pathlib.Path.cwd() / "runs" / datetime.datetime.now().strftime("arenas-%Y%m%d-%H%M%S"))
    out.mkdir(parents=True, exist_ok=bool(args.resume))
    done_buckets = {t["places"] for t in timing}
    print(f"arenas: {args.arenas} {split_name} arenas x {args.seeds} seeds, protocol {protocol.name}, buckets "
          + ", ".join(f"{p} places: {len(ix)}" + (" (done)" if p in done_buckets else "") for p, ix in groups.items())
          + f" -> {out}", flush=True)
    wrongs = []
    for places, indices in groups.items():
        if places in done_buckets:
            continue
        scenes = [family.scene(split_name, i) for i in indices]
        config = family.config(protocol, scenes, overrides=overrides)
        worlds = [experiment.load_world(config, s) for s in scenes]
        explore, evaluate = family.stages(config)
        slots, seed_ix = family.pairs(len(indices), args.seeds)
        seed_keys = sweep.seed_keys(0, split.seeds.start + seed_ix)
        keys = jax.vmap(jax.random.fold_in)(seed_keys, np.asarray([split.arena_key(indices[s]) for s in slots], np.uint32))
        keys = np.asarray(jax.random.key_data(keys))
        results, compile_s, run_s = [], 0.0, 0.0
        for start in range(0, len(slots), args.chunk):
            part = np.arange(start, min(start + args.chunk, len(slots)))
            padded = np.concatenate([part, np.full(args.chunk - len(part), part[-1])])
            batch = family.stack([worlds[slots[i]] for i in padded])
            t0 = time.perf_counter()
            state, trace = jax.block_until_ready(explore(batch, keys[padded]))
            metrics = jax.device_get(evaluate(batch, keys[padded], state, trace))
            seconds = time.perf_counter() - t0
            if start == 0:
                compile_s = seconds  # the first call compiles (or loads) both programs
            else:
                run_s += seconds
            results.append(jax.tree.map(lambda a: np.asarray(a)[:len(part)], metrics))
            print(f"  {places} places: {part[-1] + 1}/{len(slots)} pairs ({seconds:.1f} s)", flush=True)
        merged = {k: np.concatenate([r[k] for r in results]) for k in ("success", "false_arrival", "stopped_near", "spl",
                                                                       "outcome")}
        timing.append({"places": places, "arenas": len(indices), "pairs": len(slots), "first_call_s": round(compile_s, 1),
                       "run_s": round(run_s, 1), "leg_moves": config.explore.guide_leg_moves,
                       "nav_moves": config.nav.moves})
        words = worlds[0].words
        wrong = np.argwhere(merged["false_arrival"])[:max(0, args.gallery - sum(len(w[-1]) for w in wrongs))]
        if len(wrong):  # drawn once the results are written
            wrongs.append((config, worlds, slots, seed_ix, keys, indices, explore, wrong))
        for a, index in enumerate(indices):
            rows = slots == a
            arenas.append({"index": index, "key": split.arena_key(index), "places": list(words),
                           **{k: merged[k][rows].astype(float if k == "spl" else int).tolist()
                              for k in ("success", "false_arrival", "stopped_near", "spl", "outcome")}})
        done = [r for r in arenas if r["index"] in indices]
        rate = np.mean([np.mean(r["success"]) for r in done])
        print(f"  {places} places: {len(done)} arenas, success {rate:.1%}", flush=True)
        write(out, split_name, protocol.name, args, overrides, arenas, timing, complete=False)  # kept if stopped
    summary = write(out, split_name, protocol.name, args, overrides, arenas, timing, complete=True)
    print(format_summary(summary))
    arenas.sort(key=lambda r: r["index"])
    picture = grid(out / "grid.png", arenas, split_name)
    shown = gallery(out / "gallery.png", false_arrivals(wrongs, args.chunk), split_name) if wrongs else None
    print(f"results: {out / 'results.json'}" + (f"; picture: {picture}" if picture else "")
          + (f"; false arrivals: {shown}" if shown else ""))
    return 0


def write(out: pathlib.Path, split: str, protocol: str, args, overrides, arenas: list[dict], timing: list[dict],
          complete: bool) -> dict:
    """results.json of the arenas run so far (`complete` False until every bucket ran); the summary."""
    from soiam_jax import sweep

    summary = summarize(arenas)
    results = {"split": split, "protocol": protocol, "seeds": args.seeds, "first": args.first, "complete": complete,
               "args": {k: getattr(args, k) for k in RUN_ARGS},
               "overrides": overrides, "summary": summary, "timing": timing,
               "arenas": sorted(arenas, key=lambda r: r["index"]),
               "device": sweep.device_info(), "versions": sweep.versions()}
    partial = out / "results.json.partial"
    partial.write_text(json.dumps(results, indent=1))
    partial.replace(out / "results.json")  # atomic: a run stopped while writing keeps the last whole file
    return summary


def summarize(arenas: list[dict]) -> dict:
    """Success, false arrivals and stops near the goal over every run (Wilson intervals), SPL
    (mean interval), and the mean success of the worst tenth of arenas."""
    import numpy as np

    from soiam_jax import stats

    def flat(k):
        return np.concatenate([np.asarray(a[k], float).reshape(-1) for a in arenas])

    out = {}
    for k in ("success", "false_arrival", "stopped_near"):
        v = flat(k)
        out[k] = dict(zip(("value", "low", "high"), stats.wilson(int(v.sum()), v.size)))
    out["spl"] = dict(zip(("value", "low", "high"), stats.mean_interval(flat("spl"), bounds=(0.0, 1.0))))
    per_arena = np.sort([np.mean(a["success"]) for a in arenas])
    tenth = max(1, int(np.ceil(len(per_arena) / 10)))
    out["worst_tenth_success"] = float(np.mean(per_arena[:tenth]))
    out["runs"] = int(flat("success").size)
    out["arenas"] = len(arenas)
    return out


def format_summary(summary: dict) -> str:
    lines = [f"{summary['arenas']} arenas, {summary['runs']} runs"]
    for k in ("success", "false_arrival", "stopped_near", "spl"):
        s = summary[k]
        fmt = "{:.3f}" if k == "spl" else "{:.1%}"
        lines.append(f"  {k:<15} {fmt.format(s['value'])}  [{fmt.format(s['low'])}, {fmt.format(s['high'])}]")
    lines.append(f"  worst tenth of arenas: {summary['worst_tenth_success']:.1%} success")
    return "\n".join(lines)


def grid(path: pathlib.Path, arenas: list[dict], split: str) -> str | None:
    """Arenas (rows) × places (columns), each cell its success over the seeds (green) with
    its false arrivals written in it; None without matplotlib."""
    try:
        from matplotlib.figure import Figure
    except ImportError:
        return None
    import numpy as np

    width = max(len(a["places"]) for a in arenas)
    rate = np.full((len(arenas), width), np.nan)
    for r, a in enumerate(arenas):
        rate[r, :len(a["places"])] = np.mean(np.asarray(a["success"], float), axis=0)
    fig = Figure(figsize=(2 + 0.5 * width, 1 + 0.22 * len(arenas)))
    ax = fig.subplots()
    image = ax.imshow(rate, cmap="RdYlGn", vmin=0, vmax=1, aspect="auto")
    for r, a in enumerate(arenas):
        for c, false in enumerate(np.sum(a["false_arrival"], axis=0)):
            if false:
                ax.text(c, r, f"{int(false)}✗", ha="center", va="center", fontsize=6)
    ax.set_yticks(range(len(arenas)), [str(a["index"]) for a in arenas], fontsize=6)
    ax.set_xticks(range(width), [f"place {i + 1}" for i in range(width)], fontsize=7)
    ax.set_ylabel(f"{split} arena")
    ax.set_title("success per place over the seeds (✗: false arrivals)", fontsize=8)
    fig.colorbar(image, ax=ax, fraction=0.05)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    return str(path)


def false_arrivals(wrongs, chunk: int) -> list[dict]:
    """The gallery's runs once more (`family.final_views`), keeping each one's last image,
    the image at its goal's site and how far off it stopped."""
    import jax
    import numpy as np

    from soiam_jax import family

    failures = []
    for config, worlds, slots, seed_ix, keys, indices, explore, wrong in wrongs:
        final = family.final_views(config)
        chosen = np.concatenate([wrong[:, 0], np.full(-len(wrong) % chunk, wrong[-1, 0])])
        for start in range(0, len(wrong), chunk):
            ix = chosen[start:start + chunk]
            batch = family.stack([worlds[slots[i]] for i in ix])
            last, goal, pose = jax.device_get(final(batch, keys[ix], *explore(batch, keys[ix])))
            for j, (i, task) in enumerate(wrong[start:start + chunk]):
                site = np.asarray(worlds[slots[i]].sites[task])
                failures.append({"arena": indices[slots[i]], "seed": int(seed_ix[i]), "place": worlds[0].words[task],
                                 "off_m": float(np.linalg.norm(pose[j, task, :2] - site[:2])),
                                 "last": last[j, task], "goal": goal[j, task]})
    return failures


def gallery(path: pathlib.Path, failures: list[dict], split: str) -> str | None:
    """False arrivals, one row each: the image at the goal's site and the robot's last image
    where it declared arrival, with its arena, seed and how far off it stopped; None
    without matplotlib."""
    try:
        from matplotlib.figure import Figure
    except ImportError:
        return None
    fig = Figure(figsize=(4.2, 1.2 + 1.1 * len(failures)))
    axes = fig.subplots(len(failures), 2, squeeze=False)
    for row, f in zip(axes, failures):
        for ax, image, title in ((row[0], f["goal"], "goal (at its site)"), (row[1], f["last"], "declared arrival")):
            ax.imshow(image, cmap="gray", vmin=0, vmax=1)
            ax.set_xticks([]), ax.set_yticks([])
            ax.set_title(title, fontsize=6)
        row[0].set_ylabel(f"{split} arena {f['arena']}\nseed {f['seed']}, {f['place']}\n{f['off_m']:.2f} m off", fontsize=6)
    fig.suptitle("false arrivals: the goal against the robot's last view", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    return str(path)


if __name__ == "__main__":
    os.environ.setdefault("XLA_PYTHON_CLIENT_PREALLOCATE", "false")
    sys.exit(main())
