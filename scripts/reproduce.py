"""Reproduce the paper's Experiments 1-4 (Sec. 5) over many seeds, beside the paper's numbers.

    python scripts/reproduce.py                  # full: 32 seeds of every experiment
    python scripts/reproduce.py --quick          # 3 seeds, short explorations: minutes on 2 CPU cores
    python scripts/reproduce.py --seeds 64 --out results/full --only exp1,exp4
    python scripts/reproduce.py --set nav_moves=30          # any experiment.Config field, every experiment

Writes into --out (default results/): REPORT.md (the paper's numbers and ours side by side,
with 95 % intervals: Wilson for rates, mean +- 1.96 s.e. over seeds for counts), results.json
(every number of the report, per-seed rows, configs, versions, timings), figures (*.png) and one
navigation episode per experiment as an animated GIF.

What runs (Tangruamsub et al., IEICE 2012, Sec. 5; scenes/ holds the arenas):
  Exp 1  exp1_blocks, random walk: image clusters (also after exactly the paper's 40 images x 20
         windows = 800 sub-images), cluster representatives, associations, map, and navigation
         from the 1st training image to the 40th and the 100th (Fig. 12), plus spawn -> each block.
  Exp 2  phase 1 in exp2_phase1 (red wall), phase 2 in exp2_phase2 (blue wall) continuing from
         phase 1's memories; one -> two evaluated in exp2_open after phase 1 (expected: no path)
         and after phase 2 (expected: reached).
  Exp 3  exp3_symbols, goals by word: "ichi kara ni e ite", "san kara yon e ite" and the English
         forms, parsed with symbols.parse_command.
  Exp 4  exp3_symbols, guided exploration (one leg per numbered box, each first turning the
         robot around at the centre: experiment.EXP4_PROTOCOL), spawn -> room by its name
         (Table 2: about 90 %).
  Robustness: more image noise, action noise (Exp 1 arena), a start never seen in training and
         an unreachable goal (Exp 2 after phase 1): every run ends with a recorded outcome.

Seeds are vmapped: every experiment phase is one jit(vmap) call over all seeds; seed i's key is
fold_in(fold_in(key(--seed), i), experiment), so results do not depend on which experiments run.
Tracing the vmapped navigation takes about a minute per experiment on 2 CPU cores, so each
traced program is saved with jax.export beside XLA's persistent cache (SOIAM_JAX_CACHE,
default ~/.cache/soiam_jax/xla) and reloaded while the library, the scenes and this script
are unchanged; programs compile in a thread pool while the next one is traced. The first run
after a change of the library therefore traces and compiles everything (on 2 shared CPU cores
about 5-10 minutes with --quick); a repeated run starts in seconds. --quick also sets XLA's
CPU optimisation level to 0 (unless XLA_FLAGS sets it): compiling is then about 3x faster and
running about 2.5x slower, the better trade for a few seeds. Timings are per phase, measured
with block_until_ready, compilation apart.
"""

from __future__ import annotations

import argparse
import concurrent.futures
import dataclasses
import datetime
import json
import math
import os
import pathlib
import platform
import sys
import threading
import time
import traceback

ROOT = pathlib.Path(__file__).resolve().parent.parent

EXPERIMENTS = ("exp1", "exp2", "exp3", "exp4")
COMMANDS = ("ichi kara ni e ite", "san kara yon e ite", "go from one to two", "go from three to four")
PAPER_GOAL_IMAGES = (40, 100)  # Fig. 12: the 40th and the 100th training images as goals
# `experiment.toward_goal` in words, for Exp 4's goal by room name (our reading of Table 2, which counts
# "the times that a robot goes in the correct path")
TOWARD = "at the named box or nearer it than any other place, at least half way"

# Exploration moves per experiment; the rest of Config keeps its defaults (other work tunes them).
SIZES = {
    "full": dict(seeds=32, exp1=150, exp2=150, exp3=200, exp4_legs=4),
    "quick": dict(seeds=3, exp1=100, exp2=60, exp3=60, exp4_legs=4),  # exp1 needs >= 100 moves (train:100)
}
ROBUST_NOISE = (("image noise x4", 4.0, None), ("action noise 0.2", 1.0, 0.2))  # (label, image-noise factor, action noise)

PAPER = {
    "clusters": "11 clusters (40 images x 20 sub-images = 800)",
    "fig12": "reached (one run shown, Fig. 12)",
    "exp2_phase1": "no path (Sec. 5.4)",
    "exp2_phase2": "reached (one run shown, Fig. 14)",
    "exp3": "reached (one run shown, Fig. 17)",
    "exp4": "about 90 % (Table 2, Sec. 5.7)",
    "map_s": "about 16 s to build the map (Sec. 5.7)",
    "path_s": "under 2 min to find a path (Sec. 5.7)",
}


def parse(argv):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__.split("\n\n", 1)[1])
    p.add_argument("--quick", action="store_true",
                   help="3 seeds, short explorations, XLA CPU optimisation level 0 (compiles 3x faster)")
    p.add_argument("--seeds", type=int, default=None, help="seeds per experiment (default 32; 3 with --quick)")
    p.add_argument("--out", default=None, help="output folder (default results/)")
    p.add_argument("--only", default=",".join(EXPERIMENTS), help="comma-separated subset of exp1,exp2,exp3,exp4")
    p.add_argument("--seed", type=int, default=0, help="base PRNG seed")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="an experiment.Config field for every experiment; it wins over this script's own settings")
    p.add_argument("--no-robustness", action="store_true", help="skip the extra noise runs of Exp 1")
    p.add_argument("--no-gif", action="store_true", help="skip the GIFs")
    p.add_argument("--threads", type=int, default=2, help="compile threads (default 2)")
    p.add_argument("--report-only", action="store_true",
                   help="rewrite REPORT.md from the results.json in --out, running nothing")
    p.add_argument("--no-export-cache", action="store_true",
                   help="always trace the programs (do not load or save them with jax.export)")
    return p.parse_args(argv)


# --------------------------------------------------------------------------------------------
# Compiled units: lowered on the main thread, compiled in a pool, run with block_until_ready.


_REGISTERED: set = set()


def _tuplify(value):
    return tuple(_tuplify(v) for v in value) if isinstance(value, list) else value


def _register_tree_types(treedef) -> list[str]:
    """Make the custom pytree nodes of `treedef` (the library's state dataclasses) known to
    jax.export's serializer; returns their import names for the cache's sidecar."""
    from jax import export

    names, stack = [], [treedef]
    while stack:
        td = stack.pop()
        data = td.node_data()
        if data is not None and data[0] not in (dict, list, tuple, type(None)):
            cls = data[0]
            name = f"{cls.__module__}:{cls.__qualname__}"
            names.append(name)
            if name not in _REGISTERED:
                export.register_pytree_node_serialization(
                    cls, serialized_name=name, serialize_auxdata=lambda aux: json.dumps(aux).encode(),
                    deserialize_auxdata=lambda b: _tuplify(json.loads(b)))
                _REGISTERED.add(name)
        stack.extend(td.children())
    return sorted(set(names))


def _register_names(names) -> None:
    import importlib
    from jax import export

    for name in names:
        if name in _REGISTERED:
            continue
        module, _, qual = name.partition(":")
        obj = importlib.import_module(module)
        for part in qual.split("."):
            obj = getattr(obj, part)
        export.register_pytree_node_serialization(
            obj, serialized_name=name, serialize_auxdata=lambda aux: json.dumps(aux).encode(),
            deserialize_auxdata=lambda b: _tuplify(json.loads(b)))
        _REGISTERED.add(name)


def source_fingerprint() -> str:
    """Hash of everything a program depends on: the library, the scenes, this script's
    program builders, the versions and the XLA flags."""
    import hashlib
    import inspect
    import jax

    h = hashlib.sha256()
    host_only = {"animate.py", "plot.py", "stats.py", "sweep.py", "checkpoint.py"}  # never inside a program
    for folder, pattern in ((ROOT / "soiam_jax", "**/*.py"), (ROOT / "scenes", "**/*")):
        for path in sorted(folder.glob(pattern)):
            if path.is_file() and not (folder.name == "soiam_jax" and path.name in host_only):
                h.update(str(path.relative_to(ROOT)).encode())
                h.update(path.read_bytes())
    for fn in (_noisy, explore_program, _join_traces, evaluate_program, map_program, plan_program):
        h.update(inspect.getsource(fn).encode())
    import importlib.metadata as md
    for name in ("jax", "jaxlib", "mujoco", "mujoco-mjx"):
        try:
            h.update(f"{name}={md.version(name)}".encode())
        except md.PackageNotFoundError:
            pass
    h.update(jax.default_backend().encode())
    h.update(os.environ.get("XLA_FLAGS", "").encode())
    return h.hexdigest()


class Units:
    """Every program of the run: traced on the main thread, compiled in a thread pool.

    Tracing the vmapped navigation is slow (about a minute per experiment on 2 CPU cores,
    and XLA's persistent cache still needs it to find its entry). So each traced program is
    also saved with jax.export (StableHLO, no pickle) under the cache folder, keyed by a hash
    of the library's and this script's sources, the scenes, the config and the shapes; a
    later run with nothing changed loads it instead of tracing. Without flatbuffers (which
    jax.export's serializer needs), or if exporting fails, it simply traces."""

    def __init__(self, threads: int, cache: pathlib.Path | None):
        self.pool = concurrent.futures.ThreadPoolExecutor(max_workers=max(1, threads))
        self.units = {}
        self.timing = {}
        self.lock = threading.Lock()
        self.cache = cache
        self.fingerprint = None
        if cache is not None:
            try:
                import flatbuffers  # noqa: F401
                cache.mkdir(parents=True, exist_ok=True)
                self.fingerprint = source_fingerprint()
            except (ImportError, OSError) as error:
                print(f"  (no export cache: {error}; every program is traced)", flush=True)
                self.cache = None

    def _exported(self, name, fn, args, ident):
        """(callable, how): the program loaded from the export cache, or exported and saved."""
        import hashlib
        import jax
        from jax import export

        specs = jax.tree.map(lambda a: jax.ShapeDtypeStruct(a.shape, a.dtype), args)
        key = hashlib.sha256("|".join([self.fingerprint, name, ident, str(jax.tree.structure(specs)),
                                       str([(a.shape, str(a.dtype)) for a in jax.tree.leaves(specs)])]).encode())
        stem = f"{name}-{key.hexdigest()[:24]}"
        blob, meta = self.cache / f"{stem}.stablehlo", self.cache / f"{stem}.json"
        if blob.exists() and meta.exists():
            _register_names(json.loads(meta.read_text())["types"])
            return jax.jit(export.deserialize(bytearray(blob.read_bytes())).call), "loaded from the export cache"
        _register_tree_types(jax.tree.structure(specs))
        exported = export.export(fn)(*specs)
        types = _register_tree_types(exported.in_tree) + _register_tree_types(exported.out_tree)
        tmp = self.cache / f"{stem}.tmp"
        tmp.write_bytes(exported.serialize())
        os.replace(tmp, blob)
        meta.write_text(json.dumps({"name": name, "types": sorted(set(types))}))
        return jax.jit(exported.call), "traced and exported"

    def add(self, name: str, fn, *args, ident: str = ""):
        """Trace `fn` at `args` (arrays or ShapeDtypeStructs), or load it from the export
        cache, and compile it in the pool; returns the lowered object (`out_info` gives the
        output shapes). `ident` names what the program closes over (its config)."""
        t0 = time.perf_counter()
        how = "traced"
        lowered = None
        if self.cache is not None:
            try:
                program, how = self._exported(name, fn, args, ident)
                lowered = program.lower(*args)
            except Exception as error:  # noqa: BLE001 -- any failure: trace as usual
                print(f"  ({name}: export cache not used: {type(error).__name__}: {str(error)[:600]})", flush=True)
                how, lowered = "traced", None
        if lowered is None:
            lowered = fn.lower(*args)
        lower_s = time.perf_counter() - t0

        def compile_it():
            t = time.perf_counter()
            compiled = lowered.compile()
            with self.lock:
                self.timing.setdefault(name, {})["compile_s"] = time.perf_counter() - t
            return compiled

        self.timing.setdefault(name, {}).update(lower_s=lower_s, how=how)
        self.units[name] = self.pool.submit(compile_it)
        print(f"  {name}: {how} in {lower_s:.1f} s; compiling", flush=True)
        return lowered

    def wait(self):
        for future in self.units.values():
            future.result()

    def run(self, name: str, *args, label: str | None = None):
        import jax

        compiled = self.units[name].result()
        t0 = time.perf_counter()
        out = jax.block_until_ready(compiled(*args))
        seconds = time.perf_counter() - t0
        self.timing.setdefault(name, {}).setdefault("runs", []).append(
            {"label": label or name, "run_s": seconds})
        return out, seconds


# --------------------------------------------------------------------------------------------
# The experiment phases as jit(vmap) over seeds. Image and action noise are traced arguments
# (the World's noise fields are plain multipliers), so the robustness rows reuse the programs.


def _noisy(world, image_noise, action_noise):
    return dataclasses.replace(world, image_noise=image_noise, action_noise=action_noise)


def explore_program(world, config):
    import jax
    from soiam_jax import experiment

    def one(key, image_noise, action_noise, state):
        return experiment.explore(_noisy(world, image_noise, action_noise), config, key, state)
    return jax.jit(jax.vmap(one, in_axes=(0, None, None, 0)))


def _join_traces(first, second):
    """One exploration trace out of two phases (the second's move indices shifted)."""
    import jax
    import jax.numpy as jnp

    joined = jax.tree.map(lambda a, b: jnp.concatenate([a, b], axis=0),
                          dataclasses.replace(first, encoder=None), dataclasses.replace(second, encoder=None))
    return dataclasses.replace(joined, encoder=first.encoder, move_from=jnp.concatenate(
        [first.move_from, second.move_from + first.poses.shape[0]]))


def evaluate_program(world, config, two_traces: bool = False):
    """evaluate() vmapped over seeds. With `two_traces`, the trace is the join of two phases'
    traces (Exp 2; after phase 1 the phase-1 trace is passed twice, which leaves every
    metric unchanged -- they use the set of places seen -- and keeps one program for both)."""
    import jax
    from soiam_jax import experiment

    if two_traces:
        def one(key, state, trace_a, trace_b, image_noise, action_noise):
            return experiment.evaluate(_noisy(world, image_noise, action_noise), config, key, state,
                                       _join_traces(trace_a, trace_b))
        return jax.jit(jax.vmap(one, in_axes=(0, 0, 0, 0, None, None)))

    def one(key, state, trace, image_noise, action_noise):
        return experiment.evaluate(_noisy(world, image_noise, action_noise), config, key, state, trace)
    return jax.jit(jax.vmap(one, in_axes=(0, 0, 0, None, None)))


def map_program(config):
    import jax
    from soiam_jax import experiment, learner

    params = experiment.learner_params(config)
    return jax.jit(jax.vmap(lambda state: learner.build_map(params, state, unit=config.place_unit)))


def plan_program():
    import jax
    from soiam_jax import graph

    return jax.jit(jax.vmap(graph.plan))


# --------------------------------------------------------------------------------------------
# Numbers.


def to_host(tree):
    import jax
    import numpy as np

    return jax.tree.map(np.asarray, tree)


def wilson(successes, trials):
    from soiam_jax import stats

    rate, low, high = stats.wilson(int(successes), int(trials))
    return {"rate": rate, "low": low, "high": high, "k": int(successes), "n": int(trials)}


def mean_ci(values):
    import numpy as np
    from soiam_jax import stats

    mean, low, high = stats.mean_interval(values)
    v = np.asarray(values, float)
    v = v[np.isfinite(v)]
    return {"mean": mean, "low": low, "high": high, "min": float(v.min()) if v.size else math.nan,
            "median": float(np.median(v)) if v.size else math.nan,
            "max": float(v.max()) if v.size else math.nan, "n": int(v.size)}


def outcome_counts(outcome):
    import numpy as np
    from soiam_jax import navigate

    counts = np.bincount(np.asarray(outcome).ravel().astype(int), minlength=len(navigate.OUTCOMES))
    return {name: int(counts[i]) for i, name in enumerate(navigate.OUTCOMES) if i > 0 or counts[i]}


def task_table(metrics, tasks):
    """Per task: success, path found and random-walk success (Wilson), outcome counts."""
    rows = []
    for j, task in enumerate(tasks):
        n = metrics["success"].shape[0]
        rows.append({"task": task,
                     "success": wilson(metrics["success"][:, j].sum(), n),
                     "path_found": wilson(metrics["path_found"][:, j].sum(), n),
                     "baseline_success": wilson(metrics["baseline_success"][:, j].sum(), n),
                     "toward_goal": wilson(metrics["toward_goal"][:, j].sum(), n),
                     "baseline_toward_goal": wilson(metrics["baseline_toward_goal"][:, j].sum(), n),
                     "goal_off_map": int((metrics["goal_cluster"][:, j] < 0).sum()),
                     "reached_at_start": int(((metrics["outcome"][:, j] == 1) & (metrics["moves"][:, j] == 0)).sum()),
                     "reached_at_start_true": int(((metrics["outcome"][:, j] == 1) & (metrics["moves"][:, j] == 0)
                                                   & metrics["success"][:, j]).sum()),
                     "moves": mean_ci(metrics["moves"][:, j]),
                     "outcomes": outcome_counts(metrics["outcome"][:, j])})
    return rows


def pooled(metrics, columns=None):
    import numpy as np

    cols = slice(None) if columns is None else list(columns)
    s, p, b, w, bw = (np.asarray(metrics[k])[:, cols] for k in ("success", "path_found", "baseline_success",
                                                                "toward_goal", "baseline_toward_goal"))
    return {"success": wilson(s.sum(), s.size), "path_found": wilson(p.sum(), p.size),
            "baseline_success": wilson(b.sum(), b.size), "toward_goal": wilson(w.sum(), w.size),
            "baseline_toward_goal": wilson(bw.sum(), bw.size),
            "outcomes": outcome_counts(np.asarray(metrics["outcome"])[:, cols])}


def start_recognition(metrics, tolerance: float = 0.15):
    """Where the exploration image nearest to each start view was taken, against the true
    start heading (`start_heading_error`): within `tolerance` rad, about a quarter turn off,
    about a half turn off, or elsewhere (Wilson rates over seeds × tasks)."""
    import numpy as np

    e = np.asarray(metrics["start_heading_error"], float).ravel()
    n = e.size
    quarter = np.abs(e - np.pi / 2) < tolerance
    half = e > np.pi - tolerance
    right = e < tolerance
    return {"tolerance": tolerance, "right": wilson(right.sum(), n), "quarter_turn": wilson(quarter.sum(), n),
            "half_turn": wilson(half.sum(), n), "other": wilson((~(right | quarter | half)).sum(), n),
            "position_error_m": mean_ci(metrics["start_position_error"])}


def extent(trace_poses):
    """Per seed: the farthest true distance (m) of an exploration image from the first one."""
    import numpy as np

    p = np.asarray(trace_poses)[..., :2]
    return mean_ci(np.linalg.norm(p - p[:, :1], axis=-1).max(axis=1))


def memory_stats(metrics):
    return {k: mean_ci(metrics[k]) for k in ("place_clusters", "place_nodes", "action_clusters", "associations",
                                             "map_edges", "recall_at_1", "map_precision", "map_recall")}


def cluster_sizes(places_batched, trace_centre=None):
    """Per seed: cluster sizes in nodes (and in exploration images, if the centres are given)."""
    import jax
    import numpy as np
    from soiam_jax import memory

    labels = np.asarray(jax.vmap(memory.clusters)(places_batched))
    alive = np.asarray(places_batched.alive)
    out = []
    for s in range(labels.shape[0]):
        ids, sizes = np.unique(labels[s][alive[s]], return_counts=True)
        row = {"clusters": int(ids.size), "nodes": int(alive[s].sum()),
               "singletons": int((sizes == 1).sum()), "largest": int(sizes.max()) if sizes.size else 0,
               "sizes": sorted((int(v) for v in sizes), reverse=True)}
        out.append(row)
    if trace_centre is not None:
        node = np.asarray(jax.vmap(lambda st, x: memory.predict(st, x)[0])(places_batched, trace_centre))
        for s, row in enumerate(out):
            per = np.bincount(labels[s][node[s]][labels[s][node[s]] >= 0])
            per = per[per > 0]
            row["images_per_cluster"] = sorted((int(v) for v in per), reverse=True)
            row["clusters_holding_images"] = int(per.size)
    return out


def size_summary(rows):
    import numpy as np

    return {"clusters": mean_ci([r["clusters"] for r in rows]), "nodes": mean_ci([r["nodes"] for r in rows]),
            "singletons": mean_ci([r["singletons"] for r in rows]),
            "largest_share": mean_ci([r["largest"] / max(r["nodes"], 1) for r in rows]),
            "clusters_holding_images": mean_ci([r.get("clusters_holding_images", np.nan) for r in rows]),
            "largest_image_share": mean_ci([r["images_per_cluster"][0] / max(sum(r["images_per_cluster"]), 1)
                                            if r.get("images_per_cluster") else np.nan for r in rows])}


def verdict(rate: dict, paper: float = 0.9) -> str:
    if not rate["n"] or math.isnan(rate["rate"]):
        return "no trials"
    if rate["high"] < paper:
        return f"below the paper's {100 * paper:.0f} % (the whole 95 % interval is)"
    if rate["low"] > paper:
        return f"above the paper's {100 * paper:.0f} %"
    return f"consistent with the paper's {100 * paper:.0f} % (the interval contains it)"


def pct(r: dict) -> str:
    if not r["n"] or math.isnan(r["rate"]):
        return "n/a"
    return f"{100 * r['rate']:.0f} % [{100 * r['low']:.0f}, {100 * r['high']:.0f}] ({r['k']}/{r['n']})"


def num(m: dict, digits: int = 1) -> str:
    if math.isnan(m["mean"]):
        return "n/a"
    return (f"{m['mean']:.{digits}f} [{m['low']:.{digits}f}, {m['high']:.{digits}f}] "
            f"(median {m['median']:.{digits}f}, range {m['min']:.{digits}f}-{m['max']:.{digits}f})")


def outcomes_text(o: dict) -> str:
    """Outcome counts; 'reached' is the robot's belief, so it is labelled as such."""
    names = {"reached": "believed reached"}
    return ", ".join(f"{names.get(k, k)} {v}" for k, v in o.items() if v) or "none"


# --------------------------------------------------------------------------------------------
# Figures.


def _fig(*size):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=size)
    FigureCanvasAgg(fig)
    return fig


def cluster_positions(places, trace, unit):
    """Mean true (x, y) of the exploration images of each place (map figure layout)."""
    import numpy as np
    from soiam_jax import memory

    labels = np.asarray(memory.place_labels(places, unit))[np.asarray(memory.predict(places, trace.centre)[0])]
    poses = np.asarray(trace.poses)
    return {int(c): tuple(poses[labels == c, :2].mean(axis=0)) for c in np.unique(labels) if c >= 0}


def fig_clusters(path, places0, sizes, paper_clusters, images_label, cluster40=None):
    import numpy as np
    from soiam_jax import memory

    fig = _fig(11, 5.6)
    grid = fig.add_gridspec(2, 3, height_ratios=[1, 1.25])
    ax = fig.add_subplot(grid[0, 0])
    counts = [r["clusters"] for r in sizes] + [r["clusters"] for r in cluster40 or []]
    bins = np.histogram_bin_edges(counts + [paper_clusters], bins=min(40, max(10, len(counts))))
    ax.hist([r["clusters"] for r in sizes], bins=bins, color="tab:gray", label=f"ours, {images_label}")
    if cluster40 is not None:
        ax.hist([r["clusters"] for r in cluster40], bins=bins, color="tab:blue",
                alpha=0.6, label="ours, 40 images (800 sub-images)")
    ax.axvline(paper_clusters, c="tab:red", lw=2, label=f"paper: {paper_clusters}")
    ax.set(xlabel="image clusters", ylabel="seeds", title="image clusters per seed")
    ax.legend(fontsize=6, frameon=False)
    ax = fig.add_subplot(grid[0, 1])
    s0 = sizes[0]["sizes"]
    ax.bar(np.arange(len(s0)), s0, color="tab:gray")
    ax.set(xlabel="cluster (by size)", ylabel="nodes", title=f"seed 0: nodes per cluster ({len(s0)} clusters)")
    ax = fig.add_subplot(grid[0, 2])
    per = sizes[0].get("images_per_cluster", [])
    ax.bar(np.arange(len(per)), per, color="tab:blue")
    ax.set(xlabel="cluster (by images)", ylabel="exploration images",
           title="seed 0: images localized per cluster")
    # Cluster representatives: the prototype window (Eq. 13) of the largest clusters (Fig. 9).
    proto = np.asarray(memory.prototypes(places0))
    labels = np.asarray(memory.clusters(places0))
    ids = np.flatnonzero(proto >= 0)
    size_of = np.bincount(labels[labels >= 0], minlength=places0.capacity)[ids]
    order = np.argsort(-size_of, kind="stable")[:24]
    side = math.isqrt(places0.dim)
    windows = np.asarray(places0.weights)[proto[ids[order]]].reshape(-1, side, side)
    sub = grid[1, :].subgridspec(2, 12, wspace=0.1, hspace=0.35)
    for k in range(24):
        ax = fig.add_subplot(sub[k // 12, k % 12])
        ax.axis("off")
        if k < len(windows):
            ax.imshow(windows[k], cmap="gray", vmin=0, vmax=1)
            ax.set_title(f"{ids[order][k]} ({size_of[order][k]})", fontsize=6)
    fig.suptitle(f"Exp 1: cluster representatives of seed 0 (prototype windows of the {min(24, len(ids))} largest of "
                 f"{len(ids)} clusters; id (nodes)); cf. Fig. 9", fontsize=9)
    fig.subplots_adjust(left=0.05, right=0.98, top=0.9, bottom=0.03, hspace=0.45, wspace=0.3)
    fig.savefig(path, dpi=100)


def fig_assoc_map(path_assoc, path_map, world, state0, trace0, the_map0, unit):
    from soiam_jax import animate, plot

    fig = _fig(6, 6)
    ax = fig.add_subplot(1, 1, 1)
    plot.draw_associations(state0.assoc, state0.places, state0.actions, ax,
                           title=f"Exp 1, seed 0: {int(state0.assoc.valid.sum())} associations q ∧ a → f (cf. Fig. 10)")
    fig.savefig(path_assoc, dpi=100, bbox_inches="tight")
    fig = _fig(6.4, 6.4)
    ax = fig.add_subplot(1, 1, 1)
    animate.draw_arena(world, ax, fontsize=7)
    plot.draw_map(the_map0, ax, positions=cluster_positions(state0.places, trace0, unit),
                  title="Exp 1, seed 0: the map at the mean true position of each place's images (cf. Fig. 11)")
    fig.savefig(path_map, dpi=100, bbox_inches="tight")


def fig_action_sequences(path, world, episodes, trace, seed, task_ids, names):
    """Fig. 12: the executed action sequence from the 1st training image to the K-th."""
    import numpy as np
    from soiam_jax import animate, navigate

    fig = _fig(5.2 * len(task_ids), 6.2)
    for col, (j, name) in enumerate(zip(task_ids, names)):
        ax = fig.add_subplot(1, len(task_ids), col + 1)
        poses = episodes.poses[seed, j]
        moves = int(episodes.moves[seed, j])
        goal_k = int(name.split("train:")[-1])
        goal = trace.poses[seed, goal_k, :2]
        animate.draw_arena(world, ax, fontsize=6)
        ax.plot(trace.poses[seed, :, 0], trace.poses[seed, :, 1], "-", c="0.8", lw=0.6, zorder=2,
                label="exploration (training images)")
        ax.plot(poses[:moves + 1, 0], poses[:moves + 1, 1], "-o", c="tab:blue", ms=2.5, lw=1.2, zorder=4,
                label="navigation (true path)")
        ax.plot([goal[0]], [goal[1]], "*", c="orange", ms=12, mec="k", zorder=5, label=f"training image {goal_k}")
        ax.plot([trace.poses[seed, 0, 0]], [trace.poses[seed, 0, 1]], "s", c="tab:green", ms=6, zorder=5,
                label="training image 0 (start)")
        acts = episodes.actions[seed, j][:moves]
        seq = " → ".join(f"({a[0]:+.2f},{a[1]:+.2f})" for a in acts[:12]) + (" …" if moves > 12 else "")
        plan = episodes.first_plan
        nodes = plan.nodes[seed, j][:int(plan.num_nodes[seed, j])]
        outcome = navigate.OUTCOMES[int(episodes.outcome[seed, j])]
        final = poses[moves, :2]
        dist = float(np.linalg.norm(final - goal))
        ax.set_title(f"goal: training image {goal_k}; {outcome}, {moves} moves,\n"
                     f"ends {dist:.2f} m from the goal; first plan {len(nodes)} places", fontsize=8)
        ax.set_xlabel("actions (L,R): " + _wrap(seq, 60), fontsize=6.5)
        ax.legend(fontsize=5.5, loc="upper right", frameon=True)
    fig.suptitle(f"Exp 1, seed {seed}: action sequences to training images (cf. Fig. 12)", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=100)


def _wrap(text, width):
    out, line = [], ""
    for part in text.split(" "):
        if len(line) + len(part) + 1 > width:
            out.append(line)
            line = part
        else:
            line = f"{line} {part}".strip()
    return "\n".join(out + [line])


def fig_rates(path, groups, title, paper_line=None, ylabel="rate"):
    """Grouped bars with Wilson intervals: groups = [(label, {series: wilson dict})]; the
    series are the first group's, and a group may leave some of them out (no bar)."""
    import numpy as np

    series = list(groups[0][1])
    fig = _fig(max(6.5, 1.5 * len(groups) + 2), 3.4)
    ax = fig.add_subplot(1, 1, 1)
    width = 0.8 / len(series)
    colours = ["tab:blue", "tab:orange", "0.6", "tab:green", "tab:purple"]  # red is the paper line
    for i, name in enumerate(series):
        x = np.arange(len(groups)) + (i - (len(series) - 1) / 2) * width
        missing = {"rate": np.nan, "low": np.nan, "high": np.nan}
        r = [g[1].get(name, missing) for g in groups]
        val = np.array([v["rate"] for v in r], float)
        err = np.clip(np.nan_to_num(np.array([[v["rate"] - v["low"], v["high"] - v["rate"]] for v in r], float).T), 0, 1)
        ax.bar(x, val, width, yerr=err, capsize=3, color=colours[i % len(colours)], label=name)
    if paper_line is not None:
        ax.axhline(paper_line, c="tab:red", ls="--", lw=1, label=f"paper ({100 * paper_line:.0f} %)")
    ax.set_xticks(np.arange(len(groups)))
    ax.set_xticklabels([g[0] for g in groups], fontsize=7)
    ax.set(ylim=(0, 1.05), ylabel=ylabel, title=title)
    ax.title.set_fontsize(9)
    ax.legend(fontsize=6.5, frameon=False, ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=100)


def fig_exp2_coverage(path, world_open, trace1, trace2, seed):
    from soiam_jax import animate

    fig = _fig(4.6, 4.6)
    ax = fig.add_subplot(1, 1, 1)
    animate.draw_arena(world_open, ax, fontsize=7)
    ax.axvline(0.2, c="tab:red", lw=2, alpha=0.5, label="red wall (phase 1)")
    ax.axvline(-0.2, c="tab:blue", lw=2, alpha=0.5, label="blue wall (phase 2)")
    ax.plot(trace1.poses[seed, :, 0], trace1.poses[seed, :, 1], ".", c="tab:red", ms=3, label="phase 1 images")
    ax.plot(trace2.poses[seed, :, 0], trace2.poses[seed, :, 1], ".", c="tab:blue", ms=3, label="phase 2 images")
    ax.legend(fontsize=6, loc="lower center", frameon=True)
    ax.set_title(f"Exp 2, seed {seed}: where each phase took its training images", fontsize=8)
    fig.savefig(path, dpi=100, bbox_inches="tight")


def fig_outcomes(path, rows):
    import numpy as np
    from soiam_jax import navigate

    names = [n for n in navigate.OUTCOMES[1:]]
    fig = _fig(max(6.0, 1.1 * len(rows) + 2), 3.6)
    ax = fig.add_subplot(1, 1, 1)
    bottom = np.zeros(len(rows))
    colours = {"reached": "tab:green", "no_path": "tab:orange", "lost": "tab:red", "out_of_moves": "0.6"}
    for name in names:
        v = np.array([r["outcomes"].get(name, 0) / max(sum(r["outcomes"].values()), 1) for r in rows])
        ax.bar(np.arange(len(rows)), v, bottom=bottom, color=colours.get(name, "tab:purple"),
               label=f"outcome: {name}" + (" (belief)" if name == "reached" else ""))
        bottom += v
    ax.plot(np.arange(len(rows)), [r["success"]["rate"] for r in rows], "k*", ms=9, label="true success")
    ax.set_xticks(np.arange(len(rows)))
    ax.set_xticklabels([_wrap(r["condition"], 16) for r in rows], fontsize=6.5)
    ax.set(ylim=(0, 1.05), ylabel="share of runs", title="Robustness: recorded outcome of every run")
    ax.title.set_fontsize(9)
    ax.legend(fontsize=6, frameon=False, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    fig.tight_layout()
    fig.savefig(path, dpi=100)


# --------------------------------------------------------------------------------------------
# GIFs.


def pick_episode(metrics, task):
    """The first seed whose run of `task` really succeeded, else seed 0 (said in the caption)."""
    import numpy as np

    ok = np.flatnonzero(np.asarray(metrics["success"])[:, task])
    return (int(ok[0]), True) if ok.size else (0, False)


def pick_gif_episode(metrics, preferred: int = 0):
    """(seed, task, why) of the episode to animate: a true success that moved (the preferred
    task first), else the run with the most moves (preferred task first); said in the report."""
    import numpy as np

    success = np.asarray(metrics["success"])
    moves = np.asarray(metrics["moves"])
    order = [preferred] + [j for j in range(success.shape[1]) if j != preferred]
    for j in order:
        ok = np.flatnonzero(success[:, j] & (moves[:, j] > 0))
        if ok.size:
            return int(ok[0]), j, "the first seed whose run of this task moved and really succeeded"
    for j in order:
        if moves[:, j].max() > 0:
            s = int(np.argmax(moves[:, j]))
            return s, j, "no run of this experiment both moved and succeeded; this is the longest run of the task"
    return 0, preferred, "no run of this experiment moved at all (every run ended at step 0)"


def write_gif(out, name, world, result, metrics, tasks, preferred, goal_of, caption, notes):
    """One episode as a GIF; `goal_of(seed, task)` gives the goal (a place word or (x, y))."""
    import jax
    from soiam_jax import animate, navigate

    seed, task, why = pick_gif_episode(metrics, preferred)
    episode = jax.tree.map(lambda a: a[seed, task], result["episodes"])
    outcome = navigate.OUTCOMES[int(episode.outcome)]
    truth = "success" if bool(metrics["success"][seed, task]) else "failure"
    title = f"{caption}: {tasks[task]}, seed {seed}; outcome {outcome}, ground truth {truth}"
    path = animate.episode_gif(world, episode, out / name, title=title, goal=goal_of(seed, task))
    notes.append(f"- `{name}`: {caption}, task `{tasks[task]}`, seed {seed} ({why}); outcome `{outcome}`, "
                 f"ground truth {truth}, {int(episode.moves)} moves ({path.stat().st_size // 1024} KB).")
    return path, seed


# --------------------------------------------------------------------------------------------


def build_configs(only, sizes: dict, quick: bool, overrides=()) -> tuple[dict, dict]:
    """(configs, worlds) of the experiments in `only`, with this script's settings (`SIZES`)
    and then the user's `--set key=value` overrides, which win, `explore_moves` included
    (for Exp 4 the script's own value keeps its number of legs when only `guide_leg_moves`
    changes), except the 40-image Exp 1 run, which is always 39 moves. Raises ValueError (or
    KeyError) on a bad override or task."""
    from soiam_jax import experiment, symbols

    base = experiment.Config()
    overrides = tuple(overrides)

    def make(**fields):
        return dataclasses.replace(base, **fields).with_overrides(overrides)

    worlds, configs = {}, {}
    if "exp1" in only:
        w = experiment.load_world(base, "exp1_blocks")
        tasks = tuple(f"train:0>train:{k}" for k in PAPER_GOAL_IMAGES)
        if not quick:  # beyond the paper's Fig. 12: spawn -> each block, goal by image
            tasks += tuple(f"spawn>{p}" for p in w.places)
        configs["exp1"] = make(scene="exp1_blocks", policy="random", explore_moves=sizes["exp1"], tasks=tasks)
        if not quick:  # the paper's 40 images x 20 windows = 800 sub-images (one more program)
            configs["exp1_40"] = dataclasses.replace(configs["exp1"], explore_moves=39)
        worlds["exp1"] = experiment.load_world(configs["exp1"])
        configs["exp1"].tasks_for(worlds["exp1"])
    if "exp2" in only:
        configs["exp2"] = make(scene="exp2_phase1", policy="random", explore_moves=sizes["exp2"],
                               tasks=("one>two", "two>one"))
        for phase in ("exp2_phase1", "exp2_phase2", "exp2_open"):
            worlds[phase] = experiment.load_world(configs["exp2"], phase)
        configs["exp2"].tasks_for(worlds["exp2_open"])
    if "exp3" in only:
        w3 = experiment.load_world(base, "exp3_symbols")
        parsed = [symbols.parse_command(c, tuple(w3.places)) for c in COMMANDS]
        configs["exp3"] = make(scene="exp3_symbols", policy="random", goal_by="word",
                               explore_moves=sizes["exp3"], tasks=tuple(f"{s}>{g}" for s, g in parsed))
        worlds["exp3"] = experiment.load_world(configs["exp3"])
        configs["exp3"].tasks_for(worlds["exp3"])
    if "exp4" in only:
        c4 = make(**experiment.EXP4_PROTOCOL)  # the paper's Sec. 5.6 read closely (experiment.py)
        if not any(item.partition("=")[0].strip() == "explore_moves" for item in overrides):
            c4 = dataclasses.replace(c4, explore_moves=sizes["exp4_legs"] * c4.guide_leg_moves)
        configs["exp4"] = c4
        worlds["exp4"] = experiment.load_world(c4)
        c4.tasks_for(worlds["exp4"])
        c4.guide_plan(worlds["exp4"])
    if any(c.features != "raw" for c in configs.values()):
        raise ValueError("reproduce.py runs the paper's raw-pixel input layer; for learned features "
                         "use scripts/compare_features.py")
    return configs, worlds


def main(argv=None) -> int:
    args = parse(sys.argv[1:] if argv is None else argv)
    mode = "quick" if args.quick else "full"
    if args.quick and "xla_backend_optimization_level" not in os.environ.get("XLA_FLAGS", ""):
        # A few seeds: compiling dominates, and XLA's CPU backend compiles about 3x faster at
        # level 0 while running about 2.5x slower. (Must be set before jax starts.)
        os.environ["XLA_FLAGS"] = (os.environ.get("XLA_FLAGS", "") + " --xla_backend_optimization_level=0").strip()
    os.environ.setdefault("XLA_PYTHON_CLIENT_PREALLOCATE", "false")
    only = [e.strip() for e in args.only.split(",") if e.strip()]
    bad = [e for e in only if e not in EXPERIMENTS]
    if bad or not only:
        print(f"error: --only takes a subset of {','.join(EXPERIMENTS)}, got {args.only!r}", file=sys.stderr)
        return 2
    sizes = dict(SIZES[mode])
    seeds = args.seeds if args.seeds is not None else sizes["seeds"]
    if seeds < 1:
        print(f"error: --seeds must be at least 1, got {seeds}", file=sys.stderr)
        return 2
    out = pathlib.Path(args.out) if args.out else ROOT / "results"
    try:
        out.mkdir(parents=True, exist_ok=True)
        (out / ".write-test").write_text("ok")
        (out / ".write-test").unlink()
    except OSError as error:
        print(f"error: --out {out} is not writable ({error})", file=sys.stderr)
        return 2

    if args.report_only:
        from soiam_jax import experiment

        try:
            saved = json.loads((out / "results.json").read_text())
        except (OSError, ValueError) as error:
            print(f"error: --report-only needs {out / 'results.json'} ({error})", file=sys.stderr)
            return 2
        fields = {f.name for f in dataclasses.fields(experiment.Config)}
        configs = {k: experiment.Config(**{f: v for f, v in c.items() if f in fields})
                   for k, c in saved["configs"].items()}
        print(write_report(out, saved, configs).split("## Experiment 1")[0])
        return 0

    wall0 = time.perf_counter()
    import jax
    import jax.numpy as jnp
    import numpy as np

    jax.config.update("jax_compilation_cache_dir", os.environ.get(
        "SOIAM_JAX_CACHE", str(pathlib.Path.home() / ".cache" / "soiam_jax" / "xla")))
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 1.0)
    from soiam_jax import experiment, sweep

    # ---- configs (errors before anything is compiled) ------------------------------------
    try:
        configs, worlds = build_configs(only, sizes, args.quick, args.set)
    except (ValueError, KeyError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2

    print(f"reproduce ({mode}): {seeds} seeds of {', '.join(only)} on {jax.device_count()} {jax.default_backend()} "
          f"device(s) -> {out}", flush=True)
    seed_ids = np.arange(seeds)
    root_keys = sweep.seed_keys(args.seed, seed_ids)

    def keys_for(tag: int, parts: int):
        ks = jax.vmap(lambda k: jax.random.split(jax.random.fold_in(k, tag), parts))(root_keys)
        return [ks[:, i] for i in range(parts)]

    def empty_states(config):
        one = experiment.init_state(config)
        return jax.tree.map(lambda a: jnp.broadcast_to(a, (seeds,) + a.shape), one)

    def noise(config, factor=1.0, action=None):
        return (jnp.float32(config.image_noise * factor),
                jnp.float32(config.action_noise if action is None else action))

    # ---- trace and compile every program -------------------------------------------------
    cache_dir = pathlib.Path(jax.config.jax_compilation_cache_dir)
    units = Units(args.threads, None if args.no_export_cache else cache_dir.parent / "reproduce-exports")
    t_compile0 = time.perf_counter()
    print("tracing and compiling (cached on disk after the first run) ...", flush=True)
    if "exp1" in only:
        c1, w1 = configs["exp1"], worlds["exp1"]
        kx, ke = keys_for(1, 2)
        st0 = empty_states(c1)
        id1 = f"exp1_blocks {c1!r}"
        low = units.add("exp1.explore", explore_program(w1, c1), kx, *noise(c1), st0, ident=id1)
        st_spec, tr_spec = low.out_info
        units.add("exp1.evaluate", evaluate_program(w1, c1), ke, st_spec, tr_spec, *noise(c1), ident=id1)
        if "exp1_40" in configs:
            units.add("exp1.explore40", explore_program(w1, configs["exp1_40"]), kx, *noise(c1), st0,
                      ident=f"exp1_blocks {configs['exp1_40']!r}")
        low_m = units.add("exp1.build_map", map_program(c1), st_spec, ident=id1)
        map_spec = low_m.out_info
        ij = jax.ShapeDtypeStruct((seeds,), jnp.int32)
        units.add("exp1.plan", plan_program(), map_spec, ij, ij, ident=id1)
    if "exp2" in only:
        c2 = configs["exp2"]
        st0_2 = empty_states(c2)
        kx1, kx2, ke2 = keys_for(2, 3)
        low = units.add("exp2.explore_phase1", explore_program(worlds["exp2_phase1"], c2), kx1, *noise(c2), st0_2,
                        ident=f"exp2_phase1 {c2!r}")
        st_spec2, tr_spec2 = low.out_info
        units.add("exp2.explore_phase2", explore_program(worlds["exp2_phase2"], c2), kx2, *noise(c2), st_spec2,
                  ident=f"exp2_phase2 {c2!r}")
        units.add("exp2.evaluate_open", evaluate_program(worlds["exp2_open"], c2, two_traces=True),
                  ke2, st_spec2, tr_spec2, tr_spec2, *noise(c2), ident=f"exp2_open {c2!r}")
    for name in ("exp3", "exp4"):
        if name in only:
            c, w = configs[name], worlds[name]
            kx_, ke_ = keys_for(int(name[-1]), 2)
            low = units.add(f"{name}.explore", explore_program(w, c), kx_, *noise(c), empty_states(c),
                            ident=f"exp3_symbols {c!r}")
            s_spec, t_spec = low.out_info
            units.add(f"{name}.evaluate", evaluate_program(w, c), ke_, s_spec, t_spec, *noise(c),
                      ident=f"exp3_symbols {c!r}")
            if name == "exp4":  # the recognition ablation: the same memories, perfect place recognition
                oracle = dataclasses.replace(c, perception="oracle")
                units.add("exp4.evaluate_oracle", evaluate_program(w, oracle), ke_, s_spec, t_spec, *noise(c),
                          ident=f"exp3_symbols {oracle!r}")
    units.wait()
    compile_wall = time.perf_counter() - t_compile0
    print(f"all programs ready in {compile_wall:.1f} s (tracing + compiling, {args.threads} threads)", flush=True)

    # ---- run -------------------------------------------------------------------------------
    results = {"mode": mode, "seeds": seeds, "base_seed": args.seed, "experiments": {}, "robustness": [],
               "timing": {}, "versions": sweep.versions(), "device": sweep.device_info(),
               "xla_flags": os.environ.get("XLA_FLAGS", ""), "command": " ".join(["python", "scripts/reproduce.py"] + (sys.argv[1:] if argv is None else list(argv))),
               "date": datetime.datetime.now().isoformat(timespec="seconds"), "host": platform.node(),
               "configs": {k: dataclasses.asdict(v) for k, v in configs.items()}}
    gif_notes = []
    plots_ok = True
    try:
        import matplotlib  # noqa: F401
        import PIL  # noqa: F401
    except ImportError:
        plots_ok = False
        print("matplotlib or pillow missing: no figures or GIFs", flush=True)

    def guarded(what, fn, *a, **k):
        """Figures and GIFs never stop the run: a failure is reported and recorded."""
        if not plots_ok:
            return None
        try:
            return fn(*a, **k)
        except Exception as error:  # noqa: BLE001
            traceback.print_exc()
            results.setdefault("figure_errors", []).append(f"{what}: {type(error).__name__}: {error}")
            return None

    robust_rows = []

    if "exp1" in only:
        print("Exp 1 ...", flush=True)
        c1, w1 = configs["exp1"], worlds["exp1"]
        (st1, tr1), t_explore = units.run("exp1.explore", kx, *noise(c1), st0, label="explore+learn")
        r1, t_eval = units.run("exp1.evaluate", ke, st1, tr1, *noise(c1), label="evaluate")
        if "exp1_40" in configs:
            (st40, _), t40 = units.run("exp1.explore40", kx, *noise(c1), st0, label="explore+learn 40 images")
            sizes40 = cluster_sizes(st40.places)
        else:
            t40, sizes40 = None, None
        map1, t_map = units.run("exp1.build_map", st1, label="build map")
        start_c = jnp.asarray(r1["episodes"].believed[:, 0, 0], jnp.int32)
        goal_c = jnp.asarray(r1["metrics"]["goal_cluster"][:, 1], jnp.int32)
        _, t_plan = units.run("exp1.plan", map1, start_c, goal_c, label="plan")
        m1 = to_host(r1["metrics"])
        host1 = to_host({"episodes": r1["episodes"], "map": r1["map"]})
        tr1h, st1h = to_host(tr1), to_host(st1)
        sizes1 = cluster_sizes(st1.places, tr1.centre)
        rows1 = sweep.seed_rows(m1, seed_ids, t_explore / seeds)
        n_img = c1.num_images
        exp1 = {"tasks": list(c1.tasks), "per_task": task_table(m1, c1.tasks), "pooled": pooled(m1),
                "pooled_spawn": pooled(m1, range(len(PAPER_GOAL_IMAGES), len(c1.tasks))),
                "memory": memory_stats(m1), "cluster_sizes": size_summary(sizes1),
                "cluster_sizes_40_images": size_summary(sizes40) if sizes40 else None, "per_seed_clusters": sizes1,
                "per_seed_clusters_40_images": [{k: v for k, v in r.items() if k != "sizes"} for r in sizes40 or []],
                "images": n_img, "sub_images": n_img * c1.windows, "extent_m": extent(tr1h.poses),
                "summary": {k: list(v) for k, v in sweep.summarize(rows1).items()}, "per_seed": rows1}
        results["experiments"]["exp1"] = exp1
        results["timing"]["exp1"] = {"explore_learn_s": t_explore, "evaluate_s": t_eval, "build_map_s": t_map,
                                     "plan_s": t_plan, "explore_learn_40_s": t40, "seeds": seeds,
                                     "tasks": len(c1.tasks), "images": n_img}
        robust_rows.append({"condition": "Exp 1 as configured", "scene": "exp1_blocks",
                            "image_noise": c1.image_noise, "action_noise": c1.action_noise, **pooled(m1)})
        if not args.no_robustness:
            for label, factor, action in ROBUST_NOISE:
                (s_, t_), _ = units.run("exp1.explore", kx, *noise(c1, factor, action), st0, label=f"explore {label}")
                r_, _ = units.run("exp1.evaluate", ke, s_, t_, *noise(c1, factor, action), label=f"evaluate {label}")
                m_ = to_host(r_["metrics"])
                robust_rows.append({"condition": f"Exp 1, {label}", "scene": "exp1_blocks",
                                    "image_noise": float(c1.image_noise * factor),
                                    "action_noise": float(c1.action_noise if action is None else action),
                                    **pooled(m_), "clusters": mean_ci(m_["place_clusters"])})
        state0 = jax.tree.map(lambda a: a[0], st1h)
        trace0 = jax.tree.map(lambda a: a[0], tr1h)
        map0 = jax.tree.map(lambda a: a[0], host1["map"])
        guarded("exp1 clusters", fig_clusters, out / "exp1_clusters.png", state0.places, sizes1, 11,
                f"{n_img} images", sizes40)
        guarded("exp1 associations/map", fig_assoc_map, out / "exp1_associations.png", out / "exp1_map.png",
                w1, state0, trace0, map0, c1.place_unit)
        seed_fig = pick_episode(m1, 1)[0]
        guarded("exp1 action sequences", fig_action_sequences, out / "exp1_action_sequences.png", w1,
                host1["episodes"], tr1h, seed_fig, [0, 1], list(c1.tasks[:2]))
        if not args.no_gif:
            def goal1(seed, task, tasks=c1.tasks):
                token = tasks[task].split(">")[1]
                return token if not token.startswith("train:") else tuple(tr1h.poses[seed, int(token[6:]), :2])
            guarded("exp1 gif", write_gif, out, "exp1_episode.gif", w1, host1, m1, c1.tasks, 0, goal1,
                    "Exp 1", gif_notes)

    if "exp2" in only:
        print("Exp 2 ...", flush=True)
        c2 = configs["exp2"]
        (s1, t1), tx1 = units.run("exp2.explore_phase1", kx1, *noise(c2), st0_2, label="explore+learn phase 1")
        o1, te1 = units.run("exp2.evaluate_open", ke2, s1, t1, t1, *noise(c2), label="evaluate after phase 1")
        (s2, t2), tx2 = units.run("exp2.explore_phase2", kx2, *noise(c2), s1, label="explore+learn phase 2")
        o2, te2 = units.run("exp2.evaluate_open", ke2, s2, t1, t2, *noise(c2), label="evaluate after phase 2")
        m21, m22 = to_host(o1["metrics"]), to_host(o2["metrics"])
        t1h, t2h = to_host(t1), to_host(t2)
        site_two = np.asarray(worlds["exp2_open"].places["two"][:2])
        site_one = np.asarray(worlds["exp2_open"].places["one"][:2])
        nearest_two = np.linalg.norm(t1h.poses[:, :, :2] - site_two, axis=-1).min(axis=1)
        max_x1 = t1h.poses[:, :, 0].max(axis=1)
        min_x2 = t2h.poses[:, :, 0].min(axis=1)
        exp2 = {"tasks": list(c2.tasks),
                "after_phase1": {"per_task": task_table(m21, c2.tasks), "memory": memory_stats(m21)},
                "after_phase2": {"per_task": task_table(m22, c2.tasks), "memory": memory_stats(m22)},
                "phase1_max_x": mean_ci(max_x1), "phase2_min_x": mean_ci(min_x2),
                "extent_m": {"phase1": extent(t1h.poses), "phase2": extent(t2h.poses)},
                "phase1_nearest_to_two_m": mean_ci(nearest_two),
                "phase2_nearest_to_one_m": mean_ci(np.linalg.norm(t2h.poses[:, :, :2] - site_one, axis=-1).min(axis=1))}
        results["experiments"]["exp2"] = exp2
        results["timing"]["exp2"] = {"explore_learn_phase1_s": tx1, "explore_learn_phase2_s": tx2,
                                     "evaluate_after_phase1_s": te1, "evaluate_after_phase2_s": te2,
                                     "seeds": seeds, "tasks": len(c2.tasks), "images_per_phase": c2.num_images}
        robust_rows.append({"condition": "Exp 2 after phase 1: goal behind the wall (one>two)",
                            "scene": "exp2_open", **pooled(m21, [0])})
        robust_rows.append({"condition": "Exp 2 after phase 1: start never seen (two>one)",
                            "scene": "exp2_open", **pooled(m21, [1]),
                            "note": f"phase-1 images came no nearer than {nearest_two.min():.2f} m to the start site"})
        p1, p2 = exp2["after_phase1"]["per_task"][0], exp2["after_phase2"]["per_task"][0]
        guarded("exp2 rates", fig_rates, out / "exp2_incremental.png",
                [("one>two after phase 1", {"path found": p1["path_found"], "true success": p1["success"],
                                            "random walk": p1["baseline_success"]}),
                 ("one>two after phase 2", {"path found": p2["path_found"], "true success": p2["success"],
                                            "random walk": p2["baseline_success"]})],
                "Exp 2: incremental learning, evaluated in the open arena (95 % Wilson)")
        guarded("exp2 coverage", fig_exp2_coverage, out / "exp2_coverage.png", worlds["exp2_open"], t1h, t2h, 0)
        if not args.no_gif:
            guarded("exp2 gif", write_gif, out, "exp2_episode.gif", worlds["exp2_open"], to_host(o2), m22, c2.tasks, 0,
                    lambda seed, task: c2.tasks[task].split(">")[1], "Exp 2 after phase 2", gif_notes)

    for name, tag in (("exp3", "Exp 3"), ("exp4", "Exp 4")):
        if name not in only:
            continue
        print(f"{tag} ...", flush=True)
        c, w = configs[name], worlds[name]
        kx_, ke_ = keys_for(int(name[-1]), 2)
        (s_, t_), tx = units.run(f"{name}.explore", kx_, *noise(c), empty_states(c), label="explore+learn")
        r_, te = units.run(f"{name}.evaluate", ke_, s_, t_, *noise(c), label="evaluate")
        m_ = to_host(r_["metrics"])
        rows_ = sweep.seed_rows(m_, seed_ids, tx / seeds)
        entry = {"tasks": list(c.tasks), "per_task": task_table(m_, c.tasks), "pooled": pooled(m_),
                 "extent_m": extent(to_host(t_.poses)),
                 "memory": memory_stats(m_), "summary": {k: list(v) for k, v in sweep.summarize(rows_).items()},
                 "per_seed": rows_}
        if name == "exp3":
            entry["commands"] = [{"command": cmd, "task": task} for cmd, task in zip(COMMANDS, c.tasks)]
        else:
            entry["start_recognition"] = start_recognition(m_)
            r_o, _ = units.run("exp4.evaluate_oracle", ke_, s_, t_, *noise(c), label="evaluate, oracle perception")
            m_o = to_host(r_o["metrics"])
            entry["oracle_perception"] = {"per_task": task_table(m_o, c.tasks), "pooled": pooled(m_o)}
        results["experiments"][name] = entry
        results["timing"][name] = {"explore_learn_s": tx, "evaluate_s": te, "seeds": seeds, "tasks": len(c.tasks),
                                   "images": c.num_images}
        if name == "exp4":
            guarded("exp4 rooms", fig_rates, out / "exp4_rooms.png",
                    [(f"room {row['task'].split('>')[1]}", {"true success": row["success"],
                                                             "on the goal's way": row["toward_goal"],
                                                             "path found": row["path_found"],
                                                             "random walk": row["baseline_success"],
                                                             "random walk, goal's way": row["baseline_toward_goal"]})
                     for row in entry["per_task"]] +
                    [("all rooms", {"true success": entry["pooled"]["success"],
                                    "on the goal's way": entry["pooled"]["toward_goal"],
                                    "path found": entry["pooled"]["path_found"],
                                    "random walk": entry["pooled"]["baseline_success"],
                                    "random walk, goal's way": entry["pooled"]["baseline_toward_goal"]})] +
                    [("all rooms, oracle perception", {k: entry["oracle_perception"]["pooled"][v] for k, v in (
                        ("true success", "success"), ("on the goal's way", "toward_goal"),
                        ("path found", "path_found"))})],
                    "Exp 4: guided training, goal by room name (95 % Wilson)", paper_line=0.9)
        else:
            guarded("exp3 commands", fig_rates, out / "exp3_commands.png",
                    [(f'"{row["command"]}"', {"true success": t["success"], "path found": t["path_found"],
                                              "random walk": t["baseline_success"]})
                     for row, t in zip(entry["commands"], entry["per_task"])],
                    "Exp 3: goals given by spoken commands (95 % Wilson)")
        if not args.no_gif:
            guarded(f"{name} gif", write_gif, out, f"{name}_episode.gif", w, to_host(r_), m_, c.tasks, 0,
                    lambda seed, task, tasks=c.tasks: tasks[task].split(">")[1], tag, gif_notes)

    results["robustness"] = robust_rows
    if robust_rows:
        guarded("robustness", fig_outcomes, out / "robustness_outcomes.png", robust_rows)
    results["timing"]["compile_wall_s"] = compile_wall
    results["timing"]["units"] = units.timing
    results["timing"]["total_wall_s"] = time.perf_counter() - wall0
    results["gifs"] = gif_notes
    (out / "results.json").write_text(json.dumps(results, indent=1, default=_json_default))
    report = write_report(out, results, configs)
    print(report.split("## Experiment 1")[0])
    print(f"done in {results['timing']['total_wall_s']:.0f} s: {out / 'REPORT.md'}, {out / 'results.json'}")
    return 0


def _json_default(value):
    import numpy as np

    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, (np.floating,)):
        return float(value)
    if isinstance(value, np.ndarray):
        return value.tolist()
    return str(value)


# --------------------------------------------------------------------------------------------
# The report.


def write_report(out: pathlib.Path, R: dict, configs: dict) -> str:
    E, T = R["experiments"], R["timing"]
    L = []
    add = L.append
    quick = R["mode"] == "quick"
    add("# Reproduction of Tangruamsub et al. (IEICE 2012), Sec. 5, with soiam_jax\n")
    add(f"Generated by `{R['command']}` on {R['date']} ({R['device']['backend']}, "
        f"{R['device']['devices']} × {R['device']['device_kind']}; jax {R['versions'].get('jax')}, "
        f"mujoco-mjx {R['versions'].get('mujoco-mjx')}). Mode **{R['mode']}**: {R['seeds']} seeds per "
        f"experiment{' — a smoke test: intervals are wide; run without --quick for numbers to quote' if quick else ''}. "
        f"Total wall time {T['total_wall_s']:.0f} s, of which tracing + compiling {T['compile_wall_s']:.0f} s.\n")
    add("Success is ground truth: the robot's final true position lies within "
        f"{next(iter(configs.values())).success_radius} m of the goal (a place's site or the pose of the goal "
        "training image). *Path found* is the robot's own first plan on its map. *Random walk* is the baseline "
        "run by `evaluate` on every task: random actions with the same move budget and an oracle stop at the "
        "goal (generous to it). *On the goal's way* (`experiment.toward_goal`) is looser than success: the run ends "
        "at the goal or nearer it than any other place and at least half way there, our reading of the paper's Table 2 "
        "(\"the times that a robot goes in the correct path\"). "
        "Rates: 95 % Wilson intervals over seeds × tasks; counts: mean [95 % interval] "
        "over seeds. The paper reports single runs (figures) except Table 2.\n")

    add("Reproduce: `python scripts/reproduce.py` (full, 32 seeds) or `python scripts/reproduce.py --quick`; "
        "`--seeds N`, `--only exp1,exp4`, `--set key=value` (any `experiment.Config` field).\n")
    add("## Headline: the paper and this reproduction\n")
    add("| experiment | quantity | paper | ours | random walk |")
    add("|---|---|---|---|---|")
    if "exp1" in E:
        e = E["exp1"]
        c40 = e["cluster_sizes_40_images"]
        add(f"| 1 | image clusters after 40 images × 20 sub-images (800) | 11 | "
            f"{num(c40['clusters']) if c40 else 'not run in --quick (one more program to compile)'} | |")
        add(f"| 1 | image clusters after the whole exploration ({e['images']} images, {e['sub_images']} sub-images) "
            f"| — | {num(e['memory']['place_clusters'])} | |")
        for j, k in enumerate(PAPER_GOAL_IMAGES):
            t = e["per_task"][j]
            add(f"| 1 | reach training image {k} from image 0 (Fig. 12) | {PAPER['fig12']} | "
                f"{pct(t['success'])}; path found {pct(t['path_found'])} | {pct(t['baseline_success'])} |")
        s = e["pooled_spawn"]
        if s["success"]["n"]:
            add(f"| 1 | spawn → each of the 4 blocks (goal by image) | — | {pct(s['success'])} | "
                f"{pct(s['baseline_success'])} |")
    if "exp2" in E:
        a, b = E["exp2"]["after_phase1"]["per_task"][0], E["exp2"]["after_phase2"]["per_task"][0]
        add(f"| 2 | one → two after phase 1 only: path found | {PAPER['exp2_phase1']} | {pct(a['path_found'])} "
            f"(true success {pct(a['success'])}) | {pct(a['baseline_success'])} |")
        add(f"| 2 | one → two after phases 1 + 2: true success | {PAPER['exp2_phase2']} | {pct(b['success'])}; "
            f"path found {pct(b['path_found'])} | {pct(b['baseline_success'])} |")
    if "exp3" in E:
        for cmd, t in zip(E["exp3"]["commands"], E["exp3"]["per_task"]):
            paper = PAPER["exp3"] if "kara" in cmd["command"] else "— (English form, ours)"
            add(f"| 3 | \"{cmd['command']}\" → `{cmd['task']}` | {paper} | {pct(t['success'])}; "
                f"path found {pct(t['path_found'])} | {pct(t['baseline_success'])} |")
    if "exp4" in E:
        p = E["exp4"]["pooled"]
        add(f"| 4 | spawn → room by name, guided training (all rooms) | {PAPER['exp4']} | {pct(p['success'])}; "
            f"path found {pct(p['path_found'])} | {pct(p['baseline_success'])} |")
        add(f"| 4 | the same runs: ended on the goal's way ({TOWARD}; the paper counted \"the times that a robot "
            f"goes in the correct path\") | {PAPER['exp4']} | "
            f"{pct(p['toward_goal'])} | {pct(p['baseline_toward_goal'])} |")
        o = E["exp4"].get("oracle_perception")
        if o:
            add(f"| 4 | the same memories, navigating with perfect place recognition (ablation, "
                f"`perception=oracle`) | — | {pct(o['pooled']['success'])}; path found "
                f"{pct(o['pooled']['path_found'])} | {pct(o['pooled']['baseline_success'])} |")
    if "exp1" in T:
        t = T["exp1"]
        if "optimization_level=0" in R["xla_flags"]:
            speed_note = " (XLA optimisation level 0 in --quick: about 2.5x slower than a full run's)"
        else:
            speed_note = ""
        add(f"| time | explore + learn ({t['images']} images) and build the map, per seed{speed_note} | {PAPER['map_s']} | "
            f"{(t['explore_learn_s'] + t['build_map_s']) / t['seeds']:.2f} s (map alone "
            f"{t['build_map_s'] / t['seeds'] * 1000:.1f} ms) | |")
        add(f"| time | shortest path (one plan), per seed{speed_note} | {PAPER['path_s']} | {t['plan_s'] / t['seeds'] * 1000:.2f} ms; "
            f"closed-loop navigation of {t['tasks']} tasks {t['evaluate_s'] / t['seeds']:.2f} s | |")
    add("")

    add("## Where this reproduction differs from the paper\n")
    for line in differences(R):
        add(f"- {line}")
    add("")

    if "exp1" in E:
        e, c = E["exp1"], configs["exp1"]
        add("## Experiment 1: associations and map (Sec. 5.3, exp1_blocks, random walk)\n")
        add(f"Exploration: {c.explore_moves} random moves from the centre ({e['images']} images, {c.windows} "
            f"random 24×24 windows each, learned online); tasks: {', '.join(f'`{t}`' for t in e['tasks'])}. "
            + ("A second exploration of exactly 40 images (39 moves, same keys) gives the paper's 800 sub-images.\n"
               if e["cluster_sizes_40_images"] else "(The 40-image exploration runs only without --quick.)\n"))
        cs, cs40 = e["cluster_sizes"], e["cluster_sizes_40_images"]
        na = {"mean": math.nan}
        c40 = cs40 or {"clusters": na, "nodes": na, "singletons": na, "largest_share": na}
        add("| memory | 40 images (800 sub-images) | whole exploration |")
        add("|---|---|---|")
        add(f"| image clusters | {num(c40['clusters'])} | {num(cs['clusters'])} |")
        add(f"| image nodes | {num(c40['nodes'])} | {num(cs['nodes'])} |")
        add(f"| single-node clusters | {num(c40['singletons'])} | {num(cs['singletons'])} |")
        add(f"| largest cluster's share of nodes | {num(c40['largest_share'], 2)} | {num(cs['largest_share'], 2)} |")
        add(f"| clusters holding ≥ 1 exploration image | | {num(cs['clusters_holding_images'])} |")
        add(f"| share of exploration images in the largest cluster | | {num(cs['largest_image_share'], 2)} |")
        m = e["memory"]
        add(f"| action clusters | | {num(m['action_clusters'])} |")
        add(f"| associations | | {num(m['associations'])} |")
        add(f"| map edges | | {num(m['map_edges'])} |")
        add(f"| map precision / recall vs the moves really made | | {num(m['map_precision'], 2)} / {num(m['map_recall'], 2)} |")
        add(f"| recall@1 of place views | | {num(m['recall_at_1'], 2)} |")
        s0 = e["per_seed_clusters"][0]
        add(f"\nSeed 0: {s0['clusters']} clusters of sizes (nodes) {s0['sizes'][:20]}{' …' if len(s0['sizes']) > 20 else ''}; "
            f"exploration images per cluster {s0.get('images_per_cluster', [])[:20]}.\n")
        add(task_markdown(e["per_task"]))
        add("\n![clusters](exp1_clusters.png)\n\n![associations](exp1_associations.png) ![map](exp1_map.png)\n")
        add("![action sequences](exp1_action_sequences.png)\n")

    if "exp2" in E:
        e, c = E["exp2"], configs["exp2"]
        add("## Experiment 2: incremental learning (Sec. 5.4)\n")
        add(f"Phase 1: {c.explore_moves} random moves in exp2_phase1 (red wall at x = 0.2); phase 2: "
            f"{c.explore_moves} moves in exp2_phase2 (blue wall at x = −0.2), continuing from phase 1's memories. "
            f"Both evaluations run in exp2_open (no wall) with the same keys. Phase-1 images reached at most "
            f"x = {e['phase1_max_x']['max']:.2f} m and came no nearer than {e['phase1_nearest_to_two_m']['min']:.2f} m "
            f"to place two's site; phase-2 images no nearer than {e['phase2_nearest_to_one_m']['min']:.2f} m to "
            f"place one's.\n")
        add("After phase 1:\n")
        add(task_markdown(e["after_phase1"]["per_task"]))
        add("\nAfter phases 1 + 2:\n")
        add(task_markdown(e["after_phase2"]["per_task"]))
        m1, m2 = e["after_phase1"]["memory"], e["after_phase2"]["memory"]
        add(f"\nImage clusters {num(m1['place_clusters'])} → {num(m2['place_clusters'])}; map edges "
            f"{num(m1['map_edges'])} → {num(m2['map_edges'])}.\n")
        add("![exp2](exp2_incremental.png) ![coverage](exp2_coverage.png)\n")

    if "exp3" in E:
        e, c = E["exp3"], configs["exp3"]
        add("## Experiment 3: symbol-based goals (Sec. 5.5, exp3_symbols)\n")
        add(f"Exploration: {c.explore_moves} random moves; the words are bound to views of their places and name "
            f"the goal (`goal_by=word`). Commands parsed by `symbols.parse_command`:\n")
        for cmd in e["commands"]:
            add(f"- \"{cmd['command']}\" → task `{cmd['task']}`")
        add("")
        add(task_markdown(e["per_task"]))
        add(f"\nImage clusters {num(e['memory']['place_clusters'])}, map edges {num(e['memory']['map_edges'])}.\n")
        add("![exp3](exp3_commands.png)\n")

    if "exp4" in E:
        e, c = E["exp4"], configs["exp4"]
        add("## Experiment 4: combined, guided training, goal by room name (Sec. 5.6, Table 2)\n")
        turn = (f"first turns the robot once around at the centre ({c.guide_spin:g} of full wheel speed), then "
                if c.guide_turn_around else "")
        add(f"Guided exploration: {c.explore_moves // c.guide_leg_moves} legs of {c.guide_leg_moves} moves; each leg "
            f"starts at the centre with a random heading, {turn}drives to one numbered box in turn "
            f"({', '.join(c.guide_targets)}), turning clockwise for odd box numbers (\"turning the robot around; then "
            f"guiding the robot to a box\"). Words are bound to "
            f"{'the images taken at the box' if c.word_binding == 'visit' else 'views of the box shown with them'}; "
            f"{c.windows} training window(s) per image; {c.hypotheses} place hypotheses while navigating; "
            f"failed fragments cost {c.failure_penalty:g} more when replanning; {c.nav_moves} moves per task "
            f"(`experiment.EXP4_PROTOCOL`). Test: start at the centre facing a random direction, goal given by the "
            f"room's name. The paper's per-room values of Table 2 are not in the text we have; Sec. 5.7 gives about "
            f"90 % overall.\n")
        add(task_markdown(e["per_task"]))
        add(f"\nAll rooms: {pct(e['pooled']['success'])} — {verdict(e['pooled']['success'])}. Ended on the goal's way "
            f"({TOWARD}; the paper's \"goes in the correct path\"): {pct(e['pooled']['toward_goal'])}, random walk {pct(e['pooled']['baseline_toward_goal'])}.\n")
        r = e["start_recognition"]
        add(f"Place recognition at the start (ground truth): the exploration image nearest to the start view was "
            f"taken facing within {r['tolerance']} rad of the robot's true heading in {pct(r['right'])} of the runs, "
            f"about a quarter turn off in {pct(r['quarter_turn'])}, about a half turn off in {pct(r['half_turn'])}, "
            f"elsewhere in {pct(r['other'])} (taken {r['position_error_m']['mean']:.3f} m from the start on average)."
            + (" The blocks stand every 45° on one circle, so a view a quarter or half turn away shows the same "
               "layout with other textures." if c.scene == "exp3_symbols" else "") + "\n")
        o = e.get("oracle_perception")
        if o:
            add(f"Ablation, perfect place recognition (`perception=oracle`, not the paper): the same memories and "
                f"map, but while navigating the robot's test window is that of the exploration image taken nearest "
                f"to its true pose (`navigate.oracle_view`). True success {pct(o['pooled']['success'])} against "
                f"{pct(e['pooled']['success'])} with the camera; on the goal's way {pct(o['pooled']['toward_goal'])}; "
                f"path found {pct(o['pooled']['path_found'])}; outcomes {outcomes_text(o['pooled']['outcomes'])}. "
                f"What recognition alone cannot recover is the map's: its places and links were learned from "
                f"the camera.\n")
        add("![exp4](exp4_rooms.png)\n")

    if R["robustness"]:
        add("## Robustness: every run ends with a recorded outcome\n")
        add("| condition | image noise | action noise | runs | believed reached | no_path | lost | out_of_moves | true success | path found |")
        add("|---|---|---|---|---|---|---|---|---|---|")
        for r in R["robustness"]:
            o = r["outcomes"]
            n = sum(o.values())
            add(f"| {r['condition']} | {r.get('image_noise', '')} | {r.get('action_noise', '')} | {n} | "
                f"{o.get('reached', 0)} | {o.get('no_path', 0)} | {o.get('lost', 0)} | {o.get('out_of_moves', 0)} | "
                f"{pct(r['success'])} | {pct(r['path_found'])} |")
        notes = [r["note"] for r in R["robustness"] if r.get("note")]
        if notes:
            add("\n" + "; ".join(notes) + ".")
        add("\nNo run crashed: every episode's outcome is one of reached / no_path / lost / out_of_moves "
            "(`navigate.OUTCOMES`); *reached* is the robot's belief, *true success* the simulator's verdict.\n")
        add("![robustness](robustness_outcomes.png)\n")

    add("## Timings\n")
    add(f"Per phase, all seeds in one vmapped call, measured with `block_until_ready`, compilation apart "
        f"({R['device']['backend']}, {R['device']['device_kind']}"
        f"{'; XLA flags ' + R['xla_flags'] if R['xla_flags'] else ''}). On a CPU the seeds of a vmapped call run "
        "largely one after another, so per-seed time ≈ call time / seeds. The paper's times are for one run "
        "on a 2012 PC.\n")
    add("| program | traced (s) | compiled (s) | runs: seconds per call (per seed) |")
    add("|---|---|---|---|")
    seeds = R["seeds"]
    for name, u in T["units"].items():
        runs = "; ".join(f"{r['label']} {r['run_s']:.2f} ({r['run_s'] / seeds:.3f})" for r in u.get("runs", []))
        add(f"| {name} | {u.get('lower_s', math.nan):.1f} | {u.get('compile_s', math.nan):.1f} | {runs} |")
    add(f"\nCompile times overlap (a pool of threads compiles while the next program is traced); all programs "
        f"were ready after {T['compile_wall_s']:.0f} s of wall time. A second run with the same settings loads them "
        f"from the persistent cache.\n")

    if R["gifs"]:
        add("## Episodes (GIFs)\n")
        add("Left: the arena from above (walls, blocks, place sites), the true path so far (red dashes: the random-walk baseline from the same start, in step, up to the robot's last move), the goal site with the "
            "success radius; right: the camera image, the place the robot believes it is at, the place its plan "
            "expected, the next action, and the first plan.\n")
        L.extend(R["gifs"])
        for g in R["gifs"]:
            name = g.split("`")[1]
            add(f"\n![{name}]({name})")
        add("")
    if R.get("figure_errors"):
        add("## Figure errors\n")
        L.extend(f"- {e}" for e in R["figure_errors"])
        add("")
    add("## Configurations\n")
    for name, cfg in R["configs"].items():
        changed = {k: tuple(v) if isinstance(v, list) else v for k, v in cfg.items()}  # JSON (--report-only) keeps lists
        add(f"- **{name}**: " + ", ".join(f"{k}={v}" for k, v in changed.items()))
    add("\nEverything above is in `results.json` (per-seed rows included).")
    text = "\n".join(L) + "\n"
    report = out / "REPORT.md"
    old = report.read_text() if report.exists() else ""
    begin, end = "<!-- features:begin -->", "<!-- features:end -->"  # scripts/compare_features.py's section
    if begin in old and end in old:
        text += "\n" + old[old.index(begin):old.index(end) + len(end)] + "\n"
    report.write_text(text)
    return text


def task_markdown(rows) -> str:
    lines = ["| task | true success | path found | random walk | on the goal's way (random walk) | goal off the map "
             "| believed reached at step 0 | moves | outcomes |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| `{r['task']}` | {pct(r['success'])} | {pct(r['path_found'])} | {pct(r['baseline_success'])} | "
                     f"{pct(r['toward_goal'])} ({pct(r['baseline_toward_goal'])}) | "
                     f"{r['goal_off_map']} | {r['reached_at_start']} | {r['moves']['mean']:.1f} | "
                     f"{outcomes_text(r['outcomes'])} |")
    return "\n".join(lines)


def differences(R) -> list[str]:
    """Plain statements of where our numbers and the paper's disagree, with the evidence."""
    E = R["experiments"]
    out = []
    if R["mode"] == "quick":
        out.append(f"This is a quick run ({R['seeds']} seeds, short explorations): differences below may be noise; "
                   "the full run decides.")
    if "exp1" in E:
        e = E["exp1"]
        c40 = e["cluster_sizes_40_images"]
        what = "from the same 800 sub-images (40 images × 20 windows)"
        if c40 is None:
            c40 = e["cluster_sizes"]
            what = f"from {e['sub_images']} sub-images ({e['images']} images; the 40-image run is skipped in --quick)"
        k = c40["clusters"]["mean"]
        if abs(k - 11) > 3:
            out.append(f"Exp 1, clusters: the paper found 11 clusters in 800 sub-images; {what} our memory forms "
                       f"{k:.1f} on average (range {c40['clusters']['min']:.0f}-{c40['clusters']['max']:.0f}), "
                       f"{c40['singletons']['mean']:.1f} of them single nodes, the largest holding "
                       f"{100 * c40['largest_share']['mean']:.0f} % of the nodes. Our arena, textures, noise and SOINN "
                       f"parameters are not the paper's Webots world, so cluster counts are not directly comparable, "
                       f"but a memory made mostly of single-node clusters is not the paper's compact 11-cluster one.")
        else:
            out.append(f"Exp 1, clusters: {k:.1f} clusters {what} on average, close to the paper's 11.")
        for j, kk in enumerate(PAPER_GOAL_IMAGES):
            t = e["per_task"][j]
            if t["success"]["rate"] < 0.5:
                out.append(f"Exp 1, goal = training image {kk}: the paper shows one successful run (Fig. 12); over "
                           f"{t['success']['n']} seeds we reach it in {pct(t['success'])} (outcomes: "
                           f"{outcomes_text(t['outcomes'])}; the robot's first plan existed in {pct(t['path_found'])}).")
            else:
                out.append(f"Exp 1, goal = training image {kk}: reached in {pct(t['success'])} of seeds; the paper "
                           f"shows a single successful run (Fig. 12).")
    if "exp2" in E:
        a, b = E["exp2"]["after_phase1"]["per_task"][0], E["exp2"]["after_phase2"]["per_task"][0]
        if a["path_found"]["rate"] > 0:
            n = a["success"]["n"]
            out.append(f"Exp 2, after phase 1: the paper says no path from one to two exists; our robot planned a "
                       f"path in {pct(a['path_found'])} of seeds although phase 1 never saw place two: the image of "
                       f"block two localized to a phase-1 cluster (within σ_r) in {n - a['goal_off_map']} of {n} seeds, "
                       f"and the map linked the start to that cluster. True success {pct(a['success'])}; outcomes "
                       f"{outcomes_text(a['outcomes'])}.")
        else:
            out.append(f"Exp 2, after phase 1: no path in any seed, as in the paper (outcomes {outcomes_text(a['outcomes'])}).")
        if b["success"]["rate"] < 0.5:
            out.append(f"Exp 2, after phase 2: the paper shows the robot reaching block two (Fig. 14); we reach it in "
                       f"{pct(b['success'])} (path found {pct(b['path_found'])}; outcomes {outcomes_text(b['outcomes'])}).")
        else:
            out.append(f"Exp 2, after phase 2: reached in {pct(b['success'])}, as the paper's Fig. 14 shows "
                       f"(path found {pct(b['path_found'])}).")
        if b["path_found"]["rate"] <= a["path_found"]["rate"]:
            out.append("Exp 2: the second phase did not raise the rate of found paths — the incremental-learning "
                       "effect the paper shows is not visible in these numbers.")
    if "exp3" in E:
        for cmd, t in zip(E["exp3"]["commands"], E["exp3"]["per_task"]):
            if t["success"]["rate"] < 0.5:
                out.append(f"Exp 3, \"{cmd['command']}\": the paper shows one successful run (Fig. 17); we reach the "
                           f"goal in {pct(t['success'])} (outcomes {outcomes_text(t['outcomes'])}).")
    if "exp4" in E:
        p = E["exp4"]["pooled"]
        out.append(f"Exp 4: {pct(p['success'])} of runs reached the named room — {verdict(p['success'])}; "
                   f"random walk {pct(p['baseline_success'])}; outcomes {outcomes_text(p['outcomes'])}.")
        worst = min(E["exp4"]["per_task"], key=lambda r: r["success"]["rate"])
        out.append(f"Exp 4, hardest room: `{worst['task']}` at {pct(worst['success'])}.")
        out.append(f"Exp 4, the paper's measure: Table 2 counts \"the times that a robot goes in the correct path\", "
                   f"not arrivals within a radius. Read as ending on the goal's way ({TOWARD}; "
                   f"`experiment.toward_goal`), ours is {pct(p['toward_goal'])} "
                   f"against the random walk's {pct(p['baseline_toward_goal'])} — "
                   f"{verdict(p['toward_goal'])}.")
        if p["success"]["rate"] < 0.5:
            r = E["exp4"].get("start_recognition")
            seen = (f" Measured in this run: the exploration image nearest to the start view faces within "
                    f"{r['tolerance']} rad of the true heading in {pct(r['right'])} of the runs, and a quarter or "
                    f"half turn off in {pct(r['quarter_turn'])} and {pct(r['half_turn'])}.") if r else ""
            out.append("Exp 4, why below the paper: the start is often recognized right (below), but the map's "
                       "links between the legs' turns at the centre are often wrong. In a session-7 measurement (8 seeds) "
                       "only half of them joined views a turn step apart or less, and 29 % joined views a quarter or "
                       "half turn apart (from the centre such views show the same ring of blocks with other "
                       "textures). After such a link the robot believes it faces another way and turns back and "
                       "forth; most failures end out_of_moves at the centre (README, 'Honest status')." + seen)
            o = E["exp4"].get("oracle_perception")
            if o:
                out.append(f"Exp 4, recognition or map: with perfect place recognition while navigating (the "
                           f"exploration view nearest to the true pose, `perception=oracle`) the same memories reach "
                           f"{pct(o['pooled']['success'])} (outcomes {outcomes_text(o['pooled']['outcomes'])}), "
                           f"against {pct(p['success'])} with the camera: "
                           + ("still below the paper, so the map learned from the camera (its places and links), "
                              "not only recognition while navigating, keeps the robot from the goal."
                              if o["pooled"]["success"]["high"] < 0.9 else
                              "its interval reaches the paper's 90 %, so recognition while navigating may be "
                              "most of the gap."))
    for name, rows in (("Exp 1", E.get("exp1", {}).get("per_task")), ("Exp 2 after phase 2",
                       E.get("exp2", {}).get("after_phase2", {}).get("per_task")),
                       ("Exp 3", E.get("exp3", {}).get("per_task")), ("Exp 4", E.get("exp4", {}).get("per_task"))):
        if rows:
            at_start = sum(r["reached_at_start"] for r in rows)
            really = sum(r["reached_at_start_true"] for r in rows)
            n = sum(r["success"]["n"] for r in rows)
            if at_start:
                out.append(f"{name}: {at_start} of {n} runs stopped at step 0 as 'reached': the start view and the goal "
                           f"localized to the same place, so the robot believed it had arrived without moving; "
                           f"{really} of them were true successes (the start already within the success radius)"
                           + (", the others show places too coarse to tell start from goal." if really < at_start else "."))
    for name, key in (("Exp 1", "exp1"), ("Exp 3", "exp3"), ("Exp 4", "exp4")):
        cap = R["configs"].get(key, {}).get("place_capacity")
        if key in E and cap and E[key]["memory"]["place_nodes"]["max"] >= cap:
            full = E[key]["per_seed"]
            out.append(f"{name}: the image memory was full ({cap} of {cap} nodes) in "
                       f"{sum(r['place_nodes'] >= cap for r in full)} of {len(full)} seeds: further sub-images could "
                       f"only update the nearest node (memory overflow), so the map was learned at capacity.")
    if "exp1" in E and E["exp1"]["cluster_sizes"]["largest_image_share"]["mean"] > 0.5:
        cs = E["exp1"]["cluster_sizes"]
        out.append(f"Exp 1: the largest image cluster holds {100 * cs['largest_image_share']['mean']:.0f} % of the "
                   f"exploration images on average (over {cs['clusters']['n']} seeds), while most other clusters are "
                   f"single nodes ({num(cs['singletons'], 0)} singletons): one catch-all cluster plus noise, not the "
                   f"paper's 11 distinct places."
                   + (" (The map is built over single nodes here, place_unit=node, so navigation does not use these "
                      "clusters as its places.)" if R["configs"]["exp1"].get("place_unit") == "node" else ""))
    for name in ("exp1", "exp3", "exp4"):
        if name in E:
            p = E[name]["pooled"]
            if p["success"]["rate"] <= p["baseline_success"]["rate"]:
                out.append(f"Exp {name[-1]}: the navigator ({pct(p['success'])}) does no better than the random walk with an "
                           f"oracle stop ({pct(p['baseline_success'])}).")
    reach = []
    for label, key, sub in (("Exp 1", "exp1", None), ("Exp 2 phase 1", "exp2", "phase1"),
                            ("Exp 2 phase 2", "exp2", "phase2"), ("Exp 3", "exp3", None)):
        if key in E and "extent_m" in E[key]:
            m = E[key]["extent_m"] if sub is None else E[key]["extent_m"][sub]
            moves = R["configs"][key]["explore_moves"]
            reach.append((label, m, moves))
    if reach and min(m["mean"] for _, m, _ in reach) < 0.3:
        out.append("The random-walk exploration covers little ground: the farthest training image lay, per seed on "
                   "average, " + "; ".join(f"{label} {m['mean']:.2f} m (max {m['max']:.2f} m) in {moves} moves"
                                           for label, m, moves in reach)
                   + " from the start, in arenas 1.2 m wide whose places are 0.25-0.35 m from the centre. Places "
                   "the exploration never came near cannot be on the map, which bounds every navigation result "
                   "above (see exp2_coverage.png). Coverage is not the only limit, though: with "
                   "`--set walk=wander` (full speed on random arcs) and 150 moves a phase, Exp 2's phase 2 came within "
                   "0.04 m of place two's site, yet the goal view's nearest node stayed as far as an unrelated view "
                   "(8.6-9.0 against 8.7; 8 seeds, measured once, experiment.py's docstring): passing a place is not seeing it from the site's "
                   "heading.")
    out.append("Timing: the paper's 16 s (map) and < 2 min (path) were measured on one run in 2012 Webots; ours "
               "include simulating the robot and rendering its camera in MJX, and are per seed of a vmapped batch.")
    return out


if __name__ == "__main__":
    sys.exit(main())
