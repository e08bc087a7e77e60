"""Many seeds of one experiment, in chunks, sharded over devices, checkpointed, resumable.

`run(config, seeds, out)` runs seeds 0..S-1 of `soiam_jax.experiment` in chunks of
`chunk` seeds. Each chunk is one `jit(vmap(...))` call whose seed axis is sharded over all
local devices (`NamedSharding` over a 1-D `Mesh`), so the same code uses 1 or 8 GPUs and
compiles once (the last chunk is padded to the same shape). Seed i's key is
`fold_in(key(base_seed), i)`, so a seed's result does not depend on the chunking, the
device count or an interruption. After each chunk its per-seed metrics (JSON) and learned
memories (orbax, `soiam_jax.checkpoint`) are written; `resume(out)` runs only the chunks
that are not complete. `results.json`, `results.csv`, a summary table and plots come at the end.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import math
import os
import pathlib
import platform
import time

import jax
import jax.numpy as jnp
import numpy as np
from jax.sharding import Mesh, NamedSharding, PartitionSpec

from soiam_jax import checkpoint, experiment, memory, navigate, programs, splits, stats
from soiam_jax.world import env

RATES = ("success", "false_arrival", "stopped_near", "baseline_success", "path_found", "goal_visited")  # pooled over seeds x tasks: Wilson
MEANS = ("spl", "recall_at_1", "place_clusters", "place_nodes", "action_clusters", "associations",
         "map_edges", "map_precision", "map_recall", "moves", "replans", "goal_coverage")
FRACTIONS = ("spl", "recall_at_1", "map_precision", "map_recall", "goal_coverage")  # in [0, 1]; the rest are counts


def bounds_of(name: str) -> tuple[float, float]:
    """The range a mean measure lies in, to which its interval is clipped."""
    return (0.0, 1.0) if name in FRACTIONS else (0.0, math.inf)


def versions() -> dict:
    import importlib.metadata as md

    out = {"python": platform.python_version()}
    for name in ("jax", "jaxlib", "mujoco", "mujoco-mjx", "orbax-checkpoint", "soiam_jax"):
        try:
            out[name] = md.version(name)
        except md.PackageNotFoundError:
            out[name] = None
    return out


def device_info() -> dict:
    devices = jax.devices()
    return {"backend": jax.default_backend(), "devices": len(devices), "local_devices": jax.local_device_count(),
            "device_kind": devices[0].device_kind, "processes": jax.process_count()}


def seed_keys(base_seed: int, seeds: np.ndarray) -> jax.Array:
    """Seed i's key: fold_in(key(base_seed), i), independent of chunking and devices."""
    base = jax.random.key(base_seed)
    return jax.vmap(lambda s: jax.random.fold_in(base, s))(jnp.asarray(seeds, jnp.uint32))


def seed_rows(metrics: dict, seeds: np.ndarray, seconds_per_seed: float) -> list[dict]:
    """Per-seed scalar metrics from one chunk's batched metrics (tasks averaged)."""
    m = {k: np.asarray(v) for k, v in metrics.items()}
    rows = []
    for i, seed in enumerate(seeds):
        outcome = m["outcome"][i]
        row = {"seed": int(seed), "tasks": int(outcome.shape[0]),
               "successes": int(m["success"][i].sum()),
               "baseline_successes": int(m["baseline_success"][i].sum()),
               "false_arrivals": int(m["false_arrival"][i].sum()),
               "stopped_nears": int(m["stopped_near"][i].sum()),
               "paths_found": int(m["path_found"][i].sum()),
               "goals_visited": int(m["goal_visited"][i].sum()),
               "success_rate": float(m["success"][i].mean()),
               "baseline_success_rate": float(m["baseline_success"][i].mean()),
               "spl": float(m["spl"][i].mean()),
               "moves": float(m["moves"][i].mean()), "replans": float(m["replans"][i].mean()),
               "goal_coverage": float(m["goal_coverage"][i].mean())}
        for code, name in enumerate(navigate.OUTCOMES):
            if code:
                row[name] = int((outcome == code).sum())
        for name in ("recall_at_1", "map_precision", "map_recall"):
            row[name] = float(m[name][i])
        for name in ("place_clusters", "place_nodes", "action_clusters", "associations", "map_edges"):
            row[name] = int(m[name][i])
        row["seconds"] = seconds_per_seed
        rows.append(row)
    return rows


PER_TASK = ("success", "false_arrival", "baseline_success", "goal_visited", "spl")  # [seeds, tasks] kept per chunk


def task_values(metrics: dict) -> dict:
    """One chunk's `PER_TASK` metrics as lists [seeds][tasks] (JSON)."""
    return {name: np.asarray(metrics[name]).astype(float).tolist() for name in PER_TASK}


def summarize_tasks(tasks: list[str], values: dict) -> list[dict]:
    """Per task: Wilson intervals of its rates and the mean interval of its SPL over seeds
    (`values`: `PER_TASK` name -> [seeds, tasks])."""
    out = []
    for t, task in enumerate(tasks):
        col = {name: np.asarray(values[name])[:, t] for name in PER_TASK if name in values}
        entry = {"task": task, "seeds": int(col["success"].size)}
        for name in ("success", "false_arrival", "baseline_success", "goal_visited"):
            if name not in col:  # chunks written before a metric existed lack it
                continue
            v = stats.wilson(int(col[name].sum()), col[name].size)
            entry[name] = {"value": v[0], "low": v[1], "high": v[2], "count": int(col[name].sum())}
        v = stats.mean_interval(col["spl"].tolist(), bounds=bounds_of("spl"))
        entry["spl"] = {"value": v[0], "low": v[1], "high": v[2]}
        out.append(entry)
    return out


def format_tasks(per_task: list[dict]) -> str:
    """The per-task table the sweep prints under its summary."""
    lines = [f"{'task':<28} {'success':>16} {'false arrival':>16} {'random walk':>16} {'goal visited':>16} {'SPL':>6}"]
    for e in per_task:
        cell = lambda m: f"{m['count']}/{e['seeds']} {100 * m['value']:5.1f}%"
        false = cell(e["false_arrival"]) if "false_arrival" in e else "-"
        lines.append(f"{e['task']:<28} {cell(e['success']):>16} {false:>16} {cell(e['baseline_success']):>16} "
                     f"{cell(e['goal_visited']):>16} {e['spl']['value']:6.2f}")
    return "\n".join(lines)


def summarize(rows: list[dict]) -> dict:
    """metric -> (value, low, high): Wilson intervals for rates pooled over seeds x tasks,
    mean ± Student's t s.e. over seeds for the rest, clipped to each measure's range."""
    out = {}
    trials = sum(r["tasks"] for r in rows)
    for name, key in (("success", "successes"), ("false_arrival", "false_arrivals"), ("stopped_near", "stopped_nears"),
                      ("baseline_success", "baseline_successes"),
                      ("path_found", "paths_found"), ("goal_visited", "goals_visited")):
        if all(key in r for r in rows):  # chunks written before a metric existed lack it
            out[name] = stats.wilson(sum(r[key] for r in rows), trials)
    for name in MEANS:
        if all(name in r for r in rows):
            out[name] = stats.mean_interval([r[name] for r in rows], bounds=bounds_of(name))
    return out


def format_summary(summary: dict, seeds: int, tasks: int) -> str:
    lines = [f"{'metric':<18} {'value':>9}   95% interval   (seeds: {seeds}, tasks per seed: {tasks})"]
    for name, (value, low, high) in summary.items():
        pct = name in RATES
        fmt = (lambda v: f"{100 * v:8.1f}%") if pct else (lambda v: f"{v:9.3f}")
        lines.append(f"{name:<18} {fmt(value)}   [{fmt(low).strip()}, {fmt(high).strip()}]")
    return "\n".join(lines)


def _mesh():
    return Mesh(np.asarray(jax.devices()), ("seeds",))


def _padded_chunks(num_seeds: int, chunk: int) -> list[np.ndarray]:
    return [np.arange(start, min(start + chunk, num_seeds)) for start in range(0, num_seeds, chunk)]


def _atomic_json(path: pathlib.Path, obj) -> None:
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(json.dumps(obj, indent=1))
    os.replace(tmp, path)


def check_out_dir(out: pathlib.Path, resume: bool) -> None:
    """Fail early, with the path named, when results cannot be written there."""
    if not resume and (out / "config.json").exists():
        raise ValueError(f"--out {out} already holds a sweep: resume it with --resume {out} or choose another --out")
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / ".write-test"
        probe.write_text("ok")
        probe.unlink()
    except OSError as error:
        raise ValueError(f"--out {out} is not writable ({error.strerror or error})") from None


def _chunk_size(chunk: int, devices: int) -> int:
    return int(math.ceil(chunk / devices) * devices)


def _cluster_positions(state, trace, unit: str) -> dict:
    """Mean true (x, y) of the exploration images of each place, for drawing the map."""
    labels = np.asarray(memory.place_labels(state.places, unit))[np.asarray(memory.predict(state.places, trace.centre)[0])]
    poses = np.asarray(trace.poses)
    return {int(c): tuple(poses[labels == c, :2].mean(axis=0)) for c in np.unique(labels) if c >= 0}


def save_chunk(out: pathlib.Path, index: int, host: dict, ids: np.ndarray, base_seed: int, first_seed: int = 0) -> None:
    """Checkpoint one chunk: the seeds' memories and maps (`host`: the run's outputs as
    NumPy, batched over `ids`), their keys, their explorations' traces (the repeat
    navigator's views) and, with `memory.features="learned"`, each seed's own encoder.
    Seed i's key is seed `first_seed + i`'s (`seed_keys`)."""
    tree = {"state": host["state"], "map": host["map"], "seeds": np.asarray(ids, np.int32),
            "keys": np.asarray(jax.random.key_data(seed_keys(base_seed, first_seed + np.asarray(ids))))}
    if host.get("trace") is not None:
        tree["trace"] = dataclasses.replace(host["trace"], encoder=None)  # the encoder is saved on its own
    learned = host.get("encoder") is not None
    if learned:
        tree["encoder"] = host["encoder"]
    checkpoint.save_chunk(out, index, overwrite=True, tree=tree, encoder_batched=True if learned else None)


def run(config: experiment.Config, seeds: int, out: str | os.PathLike, chunk: int = 64, base_seed: int = 0,
        progress: bool = True, resume: bool = False, split: str = splits.TUNING_DEFAULT) -> dict:
    """Run (or finish) a sweep into `out`; returns the results dict written to results.json.
    Its seeds are the first `seeds` of `split` (`soiam_jax.splits`): seed index i runs the
    split's seed `split.seeds.start + i`. A resumed sweep keeps the split it began with."""
    out = pathlib.Path(out)
    if seeds < 1:
        raise ValueError(f"--seeds must be at least 1, got {seeds}")
    if chunk < 1:
        raise ValueError(f"--chunk must be at least 1, got {chunk}")
    check_out_dir(out, resume)
    world = experiment.load_world(config)
    tasks = config.tasks_for(world)
    mesh = _mesh()
    chunk = _chunk_size(min(chunk, seeds), mesh.size)
    if resume:
        split = checkpoint.read_meta(out).get("split", "train")  # sweeps from before the split ran the train seeds
    first_seed = splits.check(split, seed=splits.get(split).seed(seeds - 1)).seeds.start
    if not resume:
        checkpoint.write_config(out, config, {"seeds": seeds, "chunk": chunk, "base_seed": base_seed, "split": split,
                                              "first_seed": first_seed, "versions": versions(), "device": device_info()})
    (out / "chunks").mkdir(exist_ok=True)
    plan = _padded_chunks(seeds, chunk)
    done = set(whole_chunks(out, plan, say=print)) if resume else set()
    todo = [i for i in range(len(plan)) if i not in done]

    explore_fn, evaluate_fn = experiment.seed_stages(config)
    sharding = NamedSharding(mesh, PartitionSpec("seeds"))
    if mesh.size > 1:
        world = jax.device_put(world, NamedSharding(mesh, PartitionSpec()))  # replicated
    timing = {"compile_s": 0.0, "run_s": 0.0}
    stages = None
    bar = None
    if progress and todo:
        from tqdm.auto import tqdm
        bar = tqdm(total=sum(len(plan[i]) for i in todo), unit="seed", desc="seeds")
    say = bar.write if bar is not None else (lambda line: None)
    example = None
    for index in todo:
        ids = plan[index]
        padded = np.concatenate([ids, np.full(chunk - len(ids), ids[-1])])
        keys = jax.device_put(jax.random.key_data(seed_keys(base_seed, first_seed + padded)), sharding)
        t0 = time.perf_counter()
        if stages is None:
            say("compiling (the first run of a configuration only) ...")
            stages = [programs.build("sweep-explore", explore_fn, (world, keys), ident=experiment.program_ident(config))]
            timing["compile_s"] += stages[0].trace_s + stages[0].compile_s
            t0 = time.perf_counter()
        state, trace = stages[0](world, keys)
        if len(stages) == 1:
            jax.block_until_ready((state, trace))
            explore_s = time.perf_counter() - t0
            stages.append(programs.build("sweep-evaluate", evaluate_fn, (world, keys, state, trace), ident=experiment.program_ident(config)))
            timing["compile_s"] += stages[1].trace_s + stages[1].compile_s
            timing["programs"] = "loaded" if all(s.how == "loaded" for s in stages) else "traced"
            say(f"{'loaded' if timing['programs'] == 'loaded' else 'compiled'} in {timing['compile_s']:.1f} s "
                f"({mesh.size} device(s), {chunk} seeds per call)")
            t0 = time.perf_counter() - explore_s
            if bar is not None:
                bar.reset()  # the bar's rate counts running, not compiling
        outputs = stages[1](world, keys, state, trace)
        result = jax.block_until_ready(dict(outputs, state=state, trace=trace, encoder=trace.encoder))
        seconds = time.perf_counter() - t0
        timing["run_s"] += seconds
        real = len(ids)
        host = jax.tree.map(lambda a: np.asarray(a)[:real], {k: result[k] for k in ("metrics", "state", "map", "trace", "encoder")})
        rows = seed_rows(host["metrics"], ids, seconds / real)
        _atomic_json(out / "chunks" / f"{index:05d}.json", {"chunk": index, "seeds": ids.tolist(), "rows": rows,
                                                             "per_task": task_values(host["metrics"]),
                                                             "seconds": seconds})
        save_chunk(out, index, host, ids, base_seed, first_seed)
        if example is None:
            trace = jax.tree.map(lambda a: a[0], host["trace"])
            state0 = jax.tree.map(lambda a: a[0], host["state"])
            example = {"map": jax.tree.map(lambda a: a[0], host["map"]), "seed": int(ids[0]),
                       "positions": _cluster_positions(state0, trace, config.memory.place_unit)}
        if bar is not None:
            bar.update(real)
            bar.set_postfix(seeds_per_s=f"{real / seconds:.2f}")
    if bar is not None:
        bar.close()
    return finish(out, config, tasks, timing, example)


def whole_chunks(out: pathlib.Path, plan: list, say=print) -> list[int]:
    """The chunks of a stopped sweep that `--resume` keeps: its orbax checkpoint committed
    and matching its manifest (sizes and checksums, `checkpoint.chunk_problem`), and its
    rows (chunks/NNNNN.json) readable and of the chunk's seeds. Any other chunk is run
    again, and `say` names it and why: a damaged chunk is never kept, nor silently lost."""
    whole = []
    saved = set(checkpoint.completed_chunks(out))
    for index, ids in enumerate(plan):
        rows_file = out / "chunks" / f"{index:05d}.json"
        if index not in saved and not rows_file.exists():
            continue  # not reached before the stop: nothing to say
        problem = checkpoint.chunk_problem(out, index) if index in saved else "its checkpoint was not saved"
        if problem is None:
            try:
                seeds = json.loads(rows_file.read_text())["seeds"]
                problem = None if seeds == list(map(int, ids)) else f"{rows_file} holds seeds {seeds}, not {list(map(int, ids))}"
            except FileNotFoundError:
                problem = f"{rows_file} is missing"
            except (ValueError, KeyError, TypeError) as error:
                problem = f"{rows_file} is damaged ({type(error).__name__})"
        if problem is None:
            whole.append(index)
        else:
            say(f"chunk {index} (seeds {ids[0]}-{ids[-1]}) is run again: {problem}")
    return whole


def _end_label(end: tuple, words: tuple) -> str:
    """A task's start or goal as the user wrote it: a place's word, "spawn", or "train:K"."""
    kind, index = end
    return words[index] if kind == "place" else "spawn" if kind == "spawn" else f"{kind}:{index}"


def finish(out: pathlib.Path, config, tasks, timing: dict, example: dict | None = None) -> dict:
    """Gather every chunk's rows (ordered by seed) into results.json / results.csv / plots."""
    meta = checkpoint.read_meta(out)
    rows, by_seed, chunk_seconds = [], {}, 0.0
    for path in sorted((out / "chunks").glob("*.json")):
        chunk = json.loads(path.read_text())
        rows.extend(chunk["rows"])
        chunk_seconds += float(chunk.get("seconds", 0.0))
        if "per_task" in chunk:  # chunks written before per-task values existed lack them
            for i, seed in enumerate(chunk["seeds"]):
                by_seed[seed] = {name: chunk["per_task"][name][i] for name in PER_TASK if name in chunk["per_task"]}
    rows.sort(key=lambda r: r["seed"])
    seeds = [r["seed"] for r in rows]
    if seeds != list(range(meta["seeds"])):
        raise RuntimeError(f"{out}: expected seeds 0..{meta['seeds'] - 1}, found {len(seeds)} rows")
    # The whole sweep's running time, every chunk's (a resumed run ran only some); compiling is this process's.
    timing = dict(timing, run_s=chunk_seconds, this_process_run_s=timing.get("run_s", 0.0))
    if example is None or example["seed"] != seeds[0]:  # the summary's map is the first seed's, resumed or not
        example = _example(out, config, seeds[0])
    summary = summarize(rows)
    names = [f"{a[0]}:{a[1]}>{b[0]}:{b[1]}" for a, b in tasks]
    per_task = None
    if sorted(by_seed) == seeds:
        words = env.place_names(config.world.scene)
        per_task = summarize_tasks([f"{_end_label(a, words)}>{_end_label(b, words)}" for a, b in tasks],
                                   {name: [by_seed[s][name] for s in seeds] for name in PER_TASK
                                    if all(name in by_seed[s] for s in seeds)})
    results = {"config": dataclasses.asdict(config), "tasks": names,
               "seeds": meta["seeds"], "chunk": meta["chunk"], "base_seed": meta["base_seed"],
               "split": meta.get("split", "train"), "first_seed": meta.get("first_seed", 0),
               "versions": versions(), "device": device_info(), "timing": timing,
               "summary": {k: {"value": v[0], "low": v[1], "high": v[2]} for k, v in summary.items()},
               "per_task": per_task, "per_seed": rows,
               "summary_map_seed": None if example is None else example["seed"]}  # whose map summary.png draws
    _atomic_json(out / "results.json", results)
    with open(out / "results.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    results["plots"] = plots(out, rows, example, navigator=config.nav.navigator, per_task=per_task,
                             places=_places(config.world.scene))
    results["table"] = format_summary(summary, len(rows), rows[0]["tasks"])
    if per_task is not None:
        results["table"] += "\n\n" + format_tasks(per_task)
    return results


def _example(out: pathlib.Path, config, seed: int) -> dict | None:
    """The summary's map of `seed`, from its checkpoint (None if it cannot be read)."""
    try:
        loaded = checkpoint.load(out, seed=seed)
    except (checkpoint.CheckpointError, OSError, ValueError, KeyError):
        return None
    if loaded.get("trace") is None:
        return None
    return {"map": loaded["map"], "seed": seed,
            "positions": _cluster_positions(loaded["state"], loaded["trace"], config.memory.place_unit)}


def _places(scene: str) -> dict | None:
    """word -> (x, y) of the scene's places, for the summary's map (None if it cannot load)."""
    try:
        return {word: pose[:2] for word, pose in env.place_poses(scene).items()}
    except (ValueError, FileNotFoundError):
        return None


def plots(out: pathlib.Path, rows: list[dict], example: dict | None, navigator: str = "paper",
          per_task: list[dict] | None = None, places: dict | None = None) -> list[str]:
    """summary.png (if matplotlib): `summary_figure`."""
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        return []
    fig = summary_figure(rows, example, navigator, per_task, places)
    fig.savefig(out / "summary.png", dpi=110)
    return [str(out / "summary.png")]


def summary_figure(rows: list[dict], example: dict | None, navigator: str = "paper", per_task: list[dict] | None = None,
                   places: dict | None = None):
    """Success per seed and per task (95 % intervals) of the navigator that ran, against the
    random walk; image clusters per seed; one seed's learned SOIAM map at true positions,
    with the arena's places (`places`: word -> (x, y)) marked."""
    from matplotlib.figure import Figure
    from matplotlib.ticker import MaxNLocator

    from soiam_jax import plot

    fig = Figure(figsize=(14.5, 3.4))
    ax1, ax4, ax2, ax3 = fig.subplots(1, 4)
    seeds = [r["seed"] for r in rows]
    label = f"{navigator} navigator"
    ax1.bar(seeds, [r["success_rate"] for r in rows], color="tab:blue", label=label)
    ax1.plot(seeds, [r["baseline_success_rate"] for r in rows], "k.", label="random walk")
    ax1.set(xlabel="seed", ylabel="success rate", ylim=(0, 1.3), title="success per seed")
    ax1.legend(fontsize=7, frameon=False, loc="upper center", ncol=2)
    if per_task:
        names = [e["task"] for e in per_task]
        at = np.arange(len(names))
        for what, shift, colour, name in (("success", -0.2, "tab:blue", label), ("baseline_success", 0.2, "k", "random walk")):
            if not all(what in e for e in per_task):
                continue
            value = np.array([e[what]["value"] for e in per_task])
            error = np.array([[e[what]["value"] - e[what]["low"], e[what]["high"] - e[what]["value"]] for e in per_task]).T
            ax4.bar(at + shift, value, width=0.4, color=colour, yerr=error, capsize=2, label=name, alpha=0.85)
        ax4.set_xticks(at, names, rotation=30, ha="right", fontsize=7)
        ax4.set(ylabel="success (95 % interval)", ylim=(0, 1.05), title="success per task")
        ax4.legend(fontsize=7, frameon=False)
    else:
        ax4.axis("off")
    ax2.hist([r["place_clusters"] for r in rows], bins=20, color="tab:gray")
    ax2.set(xlabel="image clusters", ylabel="seeds", title="image clusters per seed")
    for ax, axis in ((ax1, ax1.xaxis), (ax2, ax2.yaxis)):  # seeds and counts are whole numbers
        axis.set_major_locator(MaxNLocator(integer=True))
    if example is not None:
        plot.draw_map(example["map"], ax3, positions=example["positions"],
                      title=f"SOIAM map of seed {example['seed']} (at true positions)")
    if places:
        for word, (x, y) in places.items():
            ax3.plot(x, y, "*", color="tab:red", markersize=11, zorder=5)
            ax3.annotate(word, (x, y), textcoords="offset points", xytext=(4, 4), fontsize=7, color="tab:red")
        if example is None:
            ax3.set(title="the arena's places", aspect="equal")
    if example is None and not places:
        ax3.axis("off")
    fig.tight_layout()
    return fig
