"""Benchmark of the main job: wall time and seeds/s of the default sweep (the tour protocol) against the number of
seeds, compile time apart.

Baseline, measured in the same run: the same experiment one seed per call (what a loop over
seeds would do). The paper's single map took about 16 s (Sec. 5.3); per-seed time is shown
against that too. Each row is a complete `soiam_jax.sweep.run` (checkpoints and results
included) into a temporary directory.

    python scripts/bench_sweep.py                  # 8 and 64 seeds (CPU); add --seeds 8,64,512 on a GPU
    python scripts/bench_sweep.py --json docs/bench_sweep_cpu.json
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time

os.environ.setdefault("XLA_PYTHON_CLIENT_PREALLOCATE", "false")

import jax  # noqa: E402

from soiam_jax import experiment, protocols, sweep  # noqa: E402

PAPER_MAP_SECONDS = 16.0


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--seeds", default=None, help="comma-separated seed counts (default 8,64; GPU 8,64,512)")
    p.add_argument("--chunk", type=int, default=512, help="seeds per call (default 512)")
    p.add_argument("--json", default=None, help="write the rows here")
    p.add_argument("--protocol", default="tour", help="the sweep's protocol (default tour, the main job's)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    args = p.parse_args()
    gpu = jax.default_backend() != "cpu"
    counts = [int(s) for s in (args.seeds or ("8,64,512" if gpu else "8,64")).split(",")]
    config = protocols.get(args.protocol).config("full", args.set)
    info = sweep.device_info()
    print(f"# bench_sweep: {info['device_kind']} x{info['devices']} ({info['backend']}), jax {jax.__version__}")
    print(f"# config: {config.world.scene}, {config.explore.policy} exploration of {config.explore.moves} moves, "
          f"{len(config.tasks_for(experiment.load_world(config)))} tasks x {config.nav.moves} moves per seed")

    # Baseline: one seed per call, compiled once for a batch of 1.
    world, fn = experiment.compile_run(config)
    keys = sweep.seed_keys(0, [0])
    t0 = time.perf_counter()
    one = fn.lower(world, keys).compile()
    compile_one = time.perf_counter() - t0
    jax.block_until_ready(one(world, keys))
    t0 = time.perf_counter()
    for s in range(1, 4):
        jax.block_until_ready(one(world, sweep.seed_keys(0, [s])))
    per_seed_one = (time.perf_counter() - t0) / 3
    rows = [dict(seeds=1, mode="one seed per call (baseline)", compile_s=compile_one, wall_s=per_seed_one,
                 seeds_per_s=1 / per_seed_one, speedup=1.0, s_per_seed=per_seed_one)]
    for n in counts:
        with tempfile.TemporaryDirectory() as out:
            t0 = time.perf_counter()
            result = sweep.run(config, n, out, chunk=min(args.chunk, n), progress=False)
            wall = time.perf_counter() - t0
        t = result["timing"]
        rows.append(dict(seeds=n, mode=f"sweep, chunk {min(args.chunk, n)}", compile_s=t["compile_s"],
                         wall_s=wall, run_s=t["run_s"], seeds_per_s=n / t["run_s"],
                         speedup=(n / t["run_s"]) * per_seed_one, s_per_seed=t["run_s"] / n))
    print("\n| seeds | mode | compile s | wall s (all) | seeds/s (run) | x baseline | s per seed | vs paper's 16 s map |")
    print("|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['seeds']} | {r['mode']} | {r['compile_s']:.1f} | {r['wall_s']:.1f} | {r['seeds_per_s']:.2f} | "
              f"{r['speedup']:.1f} | {r['s_per_seed']:.3f} | {PAPER_MAP_SECONDS / r['s_per_seed']:.0f}x faster |")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(dict(device=info, jax=jax.__version__, config=str(config), rows=rows), f, indent=1)


if __name__ == "__main__":
    main()
