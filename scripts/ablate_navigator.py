"""The paper's navigator against the repeat navigator and each of its pieces, same memories.

    python scripts/ablate_navigator.py                          # Exp 4 and the tour, 16 seeds
    python scripts/ablate_navigator.py --protocol exp4 --seeds 256 --out results/ablation
    python scripts/ablate_navigator.py --protocol tour --only 0,2 --seeds 32 --merge   # add a protocol

Each seed explores once; every variant of `soiam_jax.report.ablation.VARIANTS` navigates
the same memories with the same task keys; the random walk with an oracle stop is the
baseline of the same tasks. Writes ABLATION.md and ablation.json into --out (default
results/) and prints the table; with --merge, the protocols already in that ablation.json
are kept (their seeds and base seed must be this run's), and so are the rows of this run's
protocols that it does not rerun: rerun rows replace their earlier ones. A merge into a
protocol refuses a run whose memories differ from the kept rows' (each row records every
seed's place nodes, clusters, associations and map edges; rows written before that are
compared by their random walk, which checks the tasks but not the memories): such rows
would not compare, so they are written beside it instead. Seeds are keys
fold_in(key(--seed), i), as in the sweep.
"""

from __future__ import annotations

import argparse
import datetime
import json
import pathlib
import sys
import time

ROOT = pathlib.Path(__file__).resolve().parent.parent


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--protocol", default="exp4,tour", help="comma-separated single-phase protocols (default exp4,tour)")
    p.add_argument("--only", default=None, help="comma-separated row numbers of VARIANTS to run (default all)")
    p.add_argument("--seeds", type=int, default=16)
    p.add_argument("--seed", type=int, default=0, help="base PRNG seed")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="a config field for every variant")
    p.add_argument("--out", default=str(ROOT / "results"), help="output folder (default results/)")
    p.add_argument("--merge", action="store_true",
                   help="keep the other protocols of the ablation.json in --out (same --seeds and --seed)")
    args = p.parse_args(sys.argv[1:] if argv is None else argv)
    import jax
    import numpy as np

    from soiam_jax import protocols, sweep
    from soiam_jax.report import ablation

    try:
        if args.seeds < 1:
            raise ValueError(f"--seeds must be at least 1, got {args.seeds}")
        bases = {name: protocols.get(name).config("full", args.set) for name in args.protocol.split(",")}
        out = pathlib.Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        variants = ablation.VARIANTS if not args.only else _pick(args.only)
        for base in bases.values():
            ablation.configs(base, variants)  # a variant that is no valid config fails here, before any run
        saved = _kept(out / "ablation.json", args) if args.merge else {}
        for name in saved.get("rows", {}):
            protocols.get(name)  # a kept protocol this version does not know fails here, before any run
    except (ValueError, OSError, KeyError, IndexError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    device = f"{len(jax.devices())} x {jax.devices()[0].device_kind} ({jax.default_backend()})"
    command = (f"python scripts/ablate_navigator.py --protocol {args.protocol} --seeds {args.seeds}"
               f"{' --seed ' + str(args.seed) if args.seed else ''}{' --only ' + args.only if args.only else ''}"
               + "".join(f" --set {s}" for s in args.set) + (" --merge" if args.merge else ""))
    rows, about = saved.get("rows", {}), saved.get("about", {})
    for name, base in bases.items():
        t0 = time.perf_counter()
        new = ablation.run(base, sweep.seed_keys(args.seed, np.arange(args.seeds)), variants)
        seconds = time.perf_counter() - t0
        made = (f"{args.seeds} seeds × {len(base.tasks_for(_world(base)))} tasks, {base.explore.moves} "
                f"exploration moves ({base.explore.policy}), {base.nav.moves} moves a task; `{command}` on "
                f"{datetime.date.today()} ({device}), {seconds:.0f} s including compilation.")
        rerun = {v for v, _ in variants} | {ablation.RANDOM_WALK}
        kept = [r for r in rows.get(name, []) if r["variant"] not in rerun]  # earlier rows of this protocol
        if kept:
            problem = _differs(kept, rows[name], new)
            if problem:
                aside = out / f"ablation.{name}.unmerged.json"
                aside.write_text(json.dumps(new, indent=1, default=str))
                print(f"error: {name}: {problem}; not merged, this run's rows are in {aside}", file=sys.stderr)
                return 1
            rows[name] = ablation.ordered(kept + new)
            about[name] = f"{about[name]} Then {made}"  # the command names the rows it ran (--only)
        else:
            rows[name], about[name] = new, made
        print(f"{name}: {seconds:.0f} s\n{ablation.markdown(rows[name])}\n", flush=True)
        # after every protocol: nothing lost if stopped
        (out / "ABLATION.md").write_text(_markdown(rows, about))
        (out / "ablation.json").write_text(json.dumps(dict(seeds=args.seeds, seed=args.seed, device=device,
                                                           about=about, rows=rows), indent=1, default=str))
    print(f"wrote {out / 'ABLATION.md'}, {out / 'ablation.json'}")
    return 0


def _pick(only: str) -> tuple:
    """The `VARIANTS` rows that --only names: row numbers, each once."""
    from soiam_jax.report import ablation

    numbers = [int(i) for i in only.split(",")]
    if any(i < 0 or i >= len(ablation.VARIANTS) for i in numbers) or len(set(numbers)) != len(numbers):
        raise ValueError(f"--only takes distinct row numbers 0..{len(ablation.VARIANTS) - 1}, got {only}")
    return tuple(ablation.VARIANTS[i] for i in numbers)


def _differs(kept: list, earlier: list, new: list) -> str:
    """Why this run's rows do not compare with the kept ones ('' if they do): other memories
    (every row records them), else, for rows written before that, another random walk."""
    theirs = next((r["memories"] for r in kept if "memories" in r), None)
    if theirs is not None:
        return "" if theirs == new[0]["memories"] else "this run's memories differ from the kept rows'"
    walk = next((r for r in earlier if r["variant"] == new[-1]["variant"]), None)
    if walk is not None and (walk["success"], walk["runs"]) != (new[-1]["success"], new[-1]["runs"]):
        return (f"the random walk reached {new[-1]['success']}/{new[-1]['runs']} against "
                f"{walk['success']}/{walk['runs']} in the earlier rows: other tasks")
    return ""


def _kept(path: pathlib.Path, args) -> dict:
    """The rows of an earlier ablation.json to keep beside this run's (--merge): only from the
    same seeds and base seed, so that every protocol's rows share their keys. Every earlier
    row is kept here; a protocol's rerun rows are replaced only when its run is merged, so a
    run stopped part-way loses nothing."""
    if not path.exists():
        return {}
    earlier = json.loads(path.read_text())
    if "seeds" not in earlier or "seed" not in earlier:
        raise ValueError(f"--merge: {path} does not say its seeds and base seed")
    if (earlier["seeds"], earlier["seed"]) != (args.seeds, args.seed):
        raise ValueError(f"--merge: {path} holds {earlier['seeds']} seeds from base seed {earlier['seed']}, "
                         f"this run {args.seeds} from {args.seed}")
    about = earlier.get("about", {})
    rows = earlier["rows"]
    return dict(rows=rows, about={name: about.get(name, f"an earlier run on {earlier['device']}") for name in rows})


def _markdown(rows: dict, about: dict) -> str:
    """ABLATION.md: one section per protocol, with how its rows were made."""
    from soiam_jax import protocols
    from soiam_jax.report import ablation

    text = ["# Navigators and their pieces, on the same memories\n",
            "Written by `python scripts/ablate_navigator.py`. Each seed explores once; every row of a protocol "
            "navigates the same memories with the same task keys (`soiam_jax.report.ablation`). Success is the "
            "simulator's: the robot ends within 0.1 m of the goal.\n"]
    for name, table in rows.items():
        text += [f"## {protocols.get(name).title} (`{name}`)\n", about[name] + "\n", ablation.markdown(table), ""]
    return "\n".join(text) + "\n"


def _world(config):
    from soiam_jax import experiment

    return experiment.load_world(config)


if __name__ == "__main__":
    sys.exit(main())
