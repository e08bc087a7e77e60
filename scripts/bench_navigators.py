"""Benchmark of navigation: the repeat navigator against the paper's (the baseline), same run.

For one protocol's explorations (learned once, outside the timing), each navigator's
`experiment.evaluate` over S seeds is compiled (timed apart) and run: the table gives the
compile time, the time per navigation move (seeds × tasks × move budget, the baseline's
random walk included, as in every evaluation) and seeds/s, with the ratio to the paper's
navigator measured in the same run.

    python scripts/bench_navigators.py                      # tour, 16 seeds (CPU)
    python scripts/bench_navigators.py --seeds 256 --json docs/bench_navigators_gpu.json
    python scripts/bench_navigators.py --variant repeat.belief=false   # a third row: the repeat navigator so changed
"""

from __future__ import annotations

import argparse
import json
import os
import time

os.environ.setdefault("XLA_PYTHON_CLIENT_PREALLOCATE", "false")

import jax  # noqa: E402
import numpy as np  # noqa: E402

from soiam_jax import experiment, protocols, sweep  # noqa: E402


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--protocol", default="tour")
    p.add_argument("--seeds", type=int, default=16)
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--json", default=None, help="write the rows here")
    p.add_argument("--variant", action="append", default=[], metavar="KEY=VALUE",
                   help="also time the repeat navigator with these config fields changed (a third row)")
    args = p.parse_args()
    base = protocols.get(args.protocol).config("full")
    world = experiment.load_world(base)
    keys = sweep.seed_keys(0, np.arange(args.seeds))
    k_explore = jax.vmap(lambda k: jax.random.split(k)[0])(keys)
    k_eval = jax.vmap(lambda k: jax.random.split(k)[1])(keys)
    learned = jax.jit(jax.vmap(lambda k: experiment.explore(world, base, k, experiment.init_state(base))))(k_explore)
    jax.block_until_ready(learned)
    tasks = len(base.tasks_for(world))
    info = sweep.device_info()
    print(f"# bench_navigators: {info['device_kind']} x{info['devices']} ({info['backend']}), jax {jax.__version__}; "
          f"{args.protocol}: {args.seeds} seeds x {tasks} tasks x {base.nav.moves} moves")
    rows = []
    variants = [("paper", "paper", []), ("repeat", "repeat", [])]
    if args.variant:
        variants.append(("repeat, " + ", ".join(args.variant), "repeat", args.variant))
    for name, navigator, overrides in variants:
        config = base.replace({"nav.navigator": navigator}).with_overrides(overrides)
        fn = jax.jit(jax.vmap(lambda k, s, t: experiment.evaluate(world, config, k, s, t)["metrics"]))
        t0 = time.perf_counter()
        compiled = fn.lower(k_eval, *learned).compile()
        compile_s = time.perf_counter() - t0
        jax.block_until_ready(compiled(k_eval, *learned))
        t0 = time.perf_counter()
        for _ in range(args.repeats):
            out = jax.block_until_ready(compiled(k_eval, *learned))
        run_s = (time.perf_counter() - t0) / args.repeats
        moves = args.seeds * tasks * (base.nav.moves + 1)
        rows.append(dict(navigator=name, compile_s=compile_s, run_s=run_s, us_per_move=1e6 * run_s / moves,
                         seeds_per_s=args.seeds / run_s, success=float(np.mean(out["success"]))))
    paper = rows[0]
    print("\n| navigator | compile s | x paper | evaluate s | µs per move | x paper | seeds/s | success |")
    print("|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['navigator']} | {r['compile_s']:.1f} | {r['compile_s'] / paper['compile_s']:.2f} | "
              f"{r['run_s']:.2f} | {r['us_per_move']:.0f} | {r['us_per_move'] / paper['us_per_move']:.2f} | "
              f"{r['seeds_per_s']:.1f} | {100 * r['success']:.1f} % |")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(dict(device=info, jax=jax.__version__, protocol=args.protocol, seeds=args.seeds, rows=rows), f,
                      indent=1)


if __name__ == "__main__":
    main()
