"""Benchmark of the learned encoder's training (`memory.features="learned"`): wall time per seed and steps/s.

Baseline, measured in the same run: one seed's encoder per call (what a loop over seeds
would do). The sweep trains every seed's encoder in one `vmap` (`memory.features=learned`), so
the rows show the same training batched over 8, 64, ... seeds. Frames are a random walk's
worth of random images of the sweep's shape (61 frames of 40x40; the training cost does
not depend on what they show). Compile time is apart.

    python scripts/bench_encoder.py                 # 1, 8, 64 seeds
    python scripts/bench_encoder.py --seeds 8,64,512 --json docs/bench_encoder_gpu.json
"""

from __future__ import annotations

import argparse
import json
import os
import time

os.environ.setdefault("XLA_PYTHON_CLIENT_PREALLOCATE", "false")

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402

from soiam_jax import encoder, experiment, sweep  # noqa: E402


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--seeds", default="8,64", help="comma-separated seed counts")
    p.add_argument("--frames", type=int, default=61, help="images per exploration (default: 60 moves + 1)")
    p.add_argument("--steps", type=int, default=experiment.Config().memory.encoder_steps)
    p.add_argument("--json", default=None)
    args = p.parse_args()
    config = encoder.EncoderConfig(steps=args.steps, out_dim=experiment.Config().memory.encoder_dim)
    info = sweep.device_info()
    print(f"# bench_encoder: {info['device_kind']} x{info['devices']} ({info['backend']}), jax {jax.__version__}")
    print(f"# encoder: MLP 576-{'-'.join(map(str, config.hidden))}-{config.out_dim}, {config.steps} Adam steps, "
          f"batch {config.batch}, {args.frames} frames of 40x40")

    def train(keys, frames):
        return jax.vmap(lambda k, f: encoder.train_encoder(k, f, config)[1][-1])(keys, frames)

    rows = []
    per_seed_one = None
    for n in [1] + [int(s) for s in args.seeds.split(",")]:
        keys = jax.random.split(jax.random.key(0), n)
        frames = jax.random.uniform(jax.random.key(1), (n, args.frames, 40, 40))
        fn = jax.jit(train)
        t0 = time.perf_counter()
        compiled = fn.lower(keys, frames).compile()
        compile_s = time.perf_counter() - t0
        jax.block_until_ready(compiled(keys, frames))
        repeats = 3 if n == 1 else 1
        t0 = time.perf_counter()
        for _ in range(repeats):
            jax.block_until_ready(compiled(keys, frames))
        wall = (time.perf_counter() - t0) / repeats
        if n == 1:
            per_seed_one = wall
        rows.append(dict(seeds=n, mode="one seed per call (baseline)" if n == 1 else "vmapped over seeds",
                         compile_s=compile_s, wall_s=wall, s_per_seed=wall / n,
                         steps_per_s=n * config.steps / wall, speedup=per_seed_one * n / wall))
    print("\n| seeds | mode | compile s | wall s | s per seed | seed-steps/s | x baseline |")
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['seeds']} | {r['mode']} | {r['compile_s']:.1f} | {r['wall_s']:.2f} | {r['s_per_seed']:.3f} | "
              f"{r['steps_per_s']:.0f} | {r['speedup']:.1f} |")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(dict(device=info, jax=jax.__version__, config=str(config), rows=rows), f, indent=1)


if __name__ == "__main__":
    jnp.zeros(())  # start the backend before timing anything
    main()
