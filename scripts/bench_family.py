"""Benchmark of many arenas in one program: N test arenas × 1 seed against 1 arena × N seeds.

    python scripts/bench_family.py --count 256        # one GPU
    python scripts/bench_family.py --count 8          # this CPU
    python scripts/bench_family.py --count 8 --json out.json

Both rows run the tour protocol (explore with the guide, then navigate every place) over N
(arena, seed) pairs:

    arenas     N procedural test arenas, one seed each, bucketed by their number of places,
               each bucket one program over stacked worlds (`soiam_jax.family`)
    one arena  the baseline: test arena 0 with N seeds, the sweep's program (one world,
               `experiment.seed_stages`)

Each program is called twice on the same batch: the first call compiles (with every cache
off) and runs, the second only runs. `compile` is the first call less the second; `run` is
the second. The ratio column is a row's seconds over the baseline's (run: per pair).
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import sys
import time

ROOT = pathlib.Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))


def _twice(fn, *args):
    """(first call seconds, second call seconds) of `fn(*args)`, results ready."""
    import jax

    times = []
    for _ in range(2):
        t0 = time.perf_counter()
        jax.block_until_ready(fn(*args))
        times.append(time.perf_counter() - t0)
    return times


def measure_arenas(count: int, protocol, split) -> dict:
    """The family's programs over `count` test arenas × 1 seed: compile and run per bucket."""
    import jax
    import numpy as np

    from soiam_jax import experiment, family, sweep

    buckets = family.buckets(split.name, range(count))
    compile_s = run_s = 0.0
    rows = []
    for places, indices in buckets.items():
        scenes = [family.scene(split.name, i) for i in indices]
        config = family.config(protocol, scenes)
        batch = family.stack([experiment.load_world(config, s) for s in scenes])
        explore, evaluate = family.stages(config)
        keys = jax.vmap(jax.random.fold_in)(sweep.seed_keys(0, np.full(len(indices), split.seeds.start)),
                                            np.asarray([split.arena_key(i) for i in indices], np.uint32))
        keys = jax.random.key_data(keys)
        e1, e2 = _twice(explore, batch, keys)
        state, trace = explore(batch, keys)
        v1, v2 = _twice(evaluate, batch, keys, state, trace)
        rows.append({"places": places, "arenas": len(indices), "compile_s": (e1 - e2) + (v1 - v2), "run_s": e2 + v2})
        compile_s += rows[-1]["compile_s"]
        run_s += rows[-1]["run_s"]
        print(f"  {places} places: {len(indices)} arenas, compile {rows[-1]['compile_s']:.1f} s, "
              f"run {rows[-1]['run_s']:.1f} s", flush=True)
    return {"pairs": count, "programs": len(buckets), "compile_s": compile_s, "run_s": run_s, "buckets": rows}


def measure_one_arena(count: int, protocol, split) -> dict:
    """The sweep's programs over test arena 0 × `count` seeds."""
    import jax
    import numpy as np

    from soiam_jax import experiment, family, sweep

    config = protocol.config("full", [f"world.scene={family.scene(split.name, 0)}"])
    world = experiment.load_world(config)
    explore, evaluate = experiment.seed_stages(config)
    explore, evaluate = jax.jit(explore), jax.jit(evaluate)
    keys = jax.random.key_data(sweep.seed_keys(0, split.seeds.start + np.arange(count)))
    e1, e2 = _twice(explore, world, keys)
    state, trace = explore(world, keys)
    v1, v2 = _twice(evaluate, world, keys, state, trace)
    return {"pairs": count, "programs": 1, "compile_s": (e1 - e2) + (v1 - v2), "run_s": e2 + v2}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--count", type=int, default=8, help="(arena, seed) pairs in each row (default 8)")
    p.add_argument("--protocol", default="tour", help="a single-phase guided protocol (default tour)")
    p.add_argument("--json", default=None, help="also write the table here")
    args = p.parse_args(argv)
    if args.count < 1:
        print("error: --count must be at least 1", file=sys.stderr)
        return 2
    os.environ.setdefault("XLA_PYTHON_CLIENT_PREALLOCATE", "false")
    import jax

    from soiam_jax import protocols, splits, sweep

    jax.config.update("jax_enable_compilation_cache", False)  # compile times are cold, every run
    protocol, split = protocols.get(args.protocol), splits.get("test")
    print(f"bench_family: {args.count} pairs per row, protocol {protocol.name}, {sweep.device_info()}", flush=True)
    print("one arena (baseline):", flush=True)
    base = measure_one_arena(args.count, protocol, split)
    print(f"  compile {base['compile_s']:.1f} s, run {base['run_s']:.1f} s", flush=True)
    print("arenas:", flush=True)
    many = measure_arenas(args.count, protocol, split)
    print(f"\n{'row':<12}{'pairs':>7}{'programs':>10}{'compile s':>11}{'ratio':>7}{'run s':>9}"
          f"{'s/pair':>9}{'ratio':>7}")
    for name, row in (("one arena", base), ("arenas", many)):
        per = row["run_s"] / row["pairs"]
        print(f"{name:<12}{row['pairs']:>7}{row['programs']:>10}{row['compile_s']:>11.1f}"
              f"{row['compile_s'] / base['compile_s']:>7.2f}{row['run_s']:>9.1f}{per:>9.3f}"
              f"{per / (base['run_s'] / base['pairs']):>7.2f}")
    if args.json:
        pathlib.Path(args.json).write_text(json.dumps({"one_arena": base, "arenas": many, "device": sweep.device_info(),
                                                       "versions": sweep.versions()}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
