"""Benchmark of a sweep chunk's checkpoint: save, load one seed and size on disk, with the
exploration's trace (what the sweep saves) against the memories alone (the baseline,
measured in the same run).

The arrays are the main job's shapes (the tour protocol) filled with random values, so no
program is compiled; each variant is saved twice and the second save is timed.

    python scripts/bench_checkpoint.py              # 64 seeds, the default sweep's chunk
    python scripts/bench_checkpoint.py --seeds 512
"""

from __future__ import annotations

import argparse
import pathlib
import shutil
import tempfile
import time

import jax
import jax.numpy as jnp
import numpy as np

from soiam_jax import checkpoint, experiment, learner, protocols


def _chunk(config, seeds: int, rng) -> tuple[dict, experiment.Trace]:
    world = experiment.load_world(config)
    state, trace = jax.eval_shape(lambda k: experiment.explore_seed(world, config, k), jax.random.key(0))
    the_map = jax.eval_shape(lambda s: learner.build_map(experiment.learner_params(config), s), state)

    def fill(x):
        shape = (seeds,) + x.shape
        return rng.random(shape).astype(x.dtype) if jnp.issubdtype(x.dtype, jnp.floating) else np.zeros(shape, x.dtype)
    keys = np.asarray(jax.random.key_data(jax.vmap(jax.random.key)(jnp.arange(seeds))))
    tree = dict(state=jax.tree.map(fill, state), map=jax.tree.map(fill, the_map),
                seeds=np.arange(seeds, dtype=np.int32), keys=keys)
    trace = jax.tree.map(fill, trace)  # move_from zeros: a valid image index
    trace = experiment.Trace(**{name: getattr(trace, name) for name in checkpoint.TRACE_FIELDS})
    return tree, trace


def _time(config, tree: dict) -> tuple[float, float, float]:
    run = pathlib.Path(tempfile.mkdtemp())
    try:
        checkpoint.write_config(run, config, {})
        t0 = time.perf_counter()
        checkpoint.save_chunk(run, 0, tree)
        t1 = time.perf_counter()
        checkpoint.load(run, 1)
        t2 = time.perf_counter()
        size = sum(p.stat().st_size for p in (run / "checkpoints").rglob("*") if p.is_file())
        return t1 - t0, t2 - t1, size / 1e6
    finally:
        shutil.rmtree(run, ignore_errors=True)


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--seeds", type=int, default=64)
    args = p.parse_args()
    config = protocols.get("tour").config("full", [])
    tree, trace = _chunk(config, args.seeds, np.random.default_rng(0))
    rows = {}
    for _ in range(2):  # the first round warms orbax and the file system
        for name, t in (("memories only (baseline)", tree), ("memories + trace (the sweep)", dict(tree, trace=trace))):
            rows[name] = _time(config, t)
    base = rows["memories only (baseline)"]
    print(f"checkpoint of one chunk of {args.seeds} tour seeds ({jax.default_backend()})")
    print("| saved | save (s) | load one seed (s) | size (MB) | size ratio |")
    print("|---|---|---|---|---|")
    for name, (save, load, size) in rows.items():
        print(f"| {name} | {save:.2f} | {load:.2f} | {size:.0f} | {size / base[2]:.2f} |")


if __name__ == "__main__":
    main()
