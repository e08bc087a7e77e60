"""Benchmark of the memory layer's hot path: inputs/s of `fit` (a lax.scan of `step`).

Single memories at several capacities and memories vmapped over seeds, against two
baselines measured in the same run on the same inputs: the plain NumPy reference
(tests/soiam_reference.py) and the C++ SOINN from PyPI (`soinn==0.2.1`, `bench` extra).
Inputs are the paper's kind (Sec. 5.2): 24x24 noisy sub-images of photographs (576-d),
each seed drawing its own random stream from a common pool. Compile time is reported
apart. The last column compares the rate with a memory-bandwidth bound: reading the
weights once per input at the copy bandwidth measured here.

    python scripts/bench_memory.py                      # CPU table (BENCHMARKS.md)
    python scripts/bench_memory.py --capacities 256 --batches 1024 4096 --no-baselines  # GPU
"""

from __future__ import annotations

import argparse
import json
import pathlib
import sys
import time

import jax
import jax.numpy as jnp
import numpy as np

import soiam_jax as sj
from soiam_jax.toydata import photo_windows

ROOT = pathlib.Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))
sys.path.insert(0, str(ROOT / "scripts"))


def copy_bandwidth(nbytes: int, repeats: int = 50) -> float:
    """Bytes/s (read + write counted) of rewriting an nbytes float32 array in place, as a
    loop inside one program so that small, cache-resident sizes are measured too."""
    a = jnp.ones((max(nbytes // 4, 1),), jnp.float32)
    f = jax.jit(lambda v: jax.lax.fori_loop(0, repeats, lambda _, u: u * 1.0001, v))
    jax.block_until_ready(f(a))
    best = np.inf
    for _ in range(3):
        t = time.perf_counter()
        jax.block_until_ready(f(a))
        best = min(best, time.perf_counter() - t)
    return 2 * a.nbytes * repeats / best


def time_fit(params, capacity, pool, streams):
    """(inputs/s over all memories, compile seconds) for memories learning streams [B, T]."""
    batch, steps = streams.shape

    def run(states, streams):
        def one(state, stream):
            return jax.lax.scan(lambda s, i: sj.step(params, s, pool[i]), state, stream)
        return jax.vmap(one)(states, streams)

    run = jax.jit(run)
    states = jax.tree.map(lambda a: jnp.broadcast_to(a, (batch,) + a.shape), sj.init(capacity, pool.shape[1]))
    start = time.perf_counter()
    compiled = run.lower(states, streams).compile()
    compile_s = time.perf_counter() - start
    jax.block_until_ready(compiled(states, streams))  # warm-up
    best = np.inf
    for _ in range(2):
        start = time.perf_counter()
        out = compiled(states, streams)
        jax.block_until_ready(out)
        best = min(best, time.perf_counter() - start)
    nodes = float(np.mean(np.asarray(out[0].alive).sum(axis=1)))
    return batch * steps / best, compile_s, nodes


def time_single_fit(params, capacity, xs):
    """Inputs/s of the public `sj.fit` on one memory (first call = compile + run)."""
    state = sj.init(capacity, xs.shape[1])
    start = time.perf_counter()
    jax.block_until_ready(sj.fit(params, state, xs))
    first = time.perf_counter() - start
    best = np.inf
    for _ in range(3):
        start = time.perf_counter()
        out, _ = sj.fit(params, state, xs)
        jax.block_until_ready(out)
        best = min(best, time.perf_counter() - start)
    return len(xs) / best, first - best, float(out.alive.sum())


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--capacities", type=int, nargs="+", default=[64, 256, 1024])
    parser.add_argument("--batches", type=int, nargs="+", default=[8, 64, 512],
                        help="numbers of vmapped memories (at capacity 256)")
    parser.add_argument("--steps", type=int, default=3000, help="inputs per single-memory run")
    parser.add_argument("--batch-inputs", type=int, default=40_000, help="inputs per vmapped run, all memories")
    parser.add_argument("--min-steps", type=int, default=400, help="fewest inputs per vmapped memory")
    parser.add_argument("--no-baselines", action="store_true", help="skip NumPy reference and C++ SOINN")
    parser.add_argument("--json", type=pathlib.Path, help="also write the rows as JSON here")
    args = parser.parse_args()

    dim = 576
    pool_np, _ = photo_windows(0, 5000)
    pool = jnp.asarray(pool_np)
    params = sj.Params()
    rng = np.random.default_rng(1)
    device = jax.devices()[0]
    print(f"# memory-layer benchmark on {device.platform}: {device.device_kind}, jax {jax.__version__}, "
          f"dim {dim}, inputs = 24x24 photo sub-images")
    rows = []

    baseline = {}
    if not args.no_baselines:
        from soinn_cpp_baseline import soinn_cpp_rate
        cpp = soinn_cpp_rate(pool_np, repeats=3)
        if cpp is not None:
            baseline["C++ SOINN"] = cpp["inputs_per_s"]
            rows.append(dict(impl="C++ SOINN 0.2.1 (soinn.learn)", capacity="unbounded", memories=1,
                             inputs_per_s=cpp["inputs_per_s"], compile_s=0.0, nodes=cpp["nodes"]))
        from soiam_reference import ReferenceSOIAM
        ref = ReferenceSOIAM(256, dim)
        n_ref = 300
        start = time.perf_counter()
        for x in pool_np[:n_ref]:
            ref.step(x)
        baseline["NumPy reference"] = n_ref / (time.perf_counter() - start)
        rows.append(dict(impl="NumPy reference (tests/)", capacity=256, memories=1,
                         inputs_per_s=baseline["NumPy reference"], compile_s=0.0, nodes=len(ref.nodes())))

    for capacity in args.capacities:
        xs = pool[jnp.asarray(rng.integers(0, len(pool_np), args.steps))]
        rate, compile_s, nodes = time_single_fit(params, capacity, xs)
        rows.append(dict(impl="soiam_jax sj.fit", capacity=capacity, memories=1,
                         inputs_per_s=rate, compile_s=compile_s, nodes=nodes))
    for batch in args.batches:
        steps = max(args.min_steps, args.batch_inputs // batch)
        streams = jnp.asarray(rng.integers(0, len(pool_np), (batch, steps)), jnp.int32)
        rate, compile_s, nodes = time_fit(params, 256, pool, streams)
        rows.append(dict(impl="soiam_jax vmap(step) in scan", capacity=256, memories=batch,
                         inputs_per_s=rate, compile_s=compile_s, nodes=nodes))

    header = "| implementation | capacity | memories | inputs/s | compile s | mean nodes |"
    header += "".join(f" x {name} |" for name in baseline) + " % of 1-pass bound |"
    print(header)
    print("|" + "---|" * (header.count("|") - 1))
    for row in rows:
        line = (f"| {row['impl']} | {row['capacity']} | {row['memories']} | {row['inputs_per_s']:,.0f} | "
                f"{row['compile_s']:.1f} | {row['nodes']:.0f} |")
        line += "".join(f" {row['inputs_per_s'] / rate:.2f} |" for rate in baseline.values())
        if isinstance(row["capacity"], int) and row["impl"].startswith("soiam_jax"):
            weight_bytes = row["capacity"] * dim * 4
            bw = copy_bandwidth(weight_bytes * row["memories"])
            bound = bw / weight_bytes
            row["bound_inputs_per_s"], row["copy_GBps"] = bound, bw / 1e9
            line += f" {100 * row['inputs_per_s'] / bound:.1f}% of {bound:,.0f} ({bw / 1e9:.0f} GB/s) |"
        else:
            line += " |"
        print(line)
    if args.json:
        args.json.write_text(json.dumps(dict(device=str(device.device_kind), platform=device.platform,
                                             jax=jax.__version__, rows=rows), indent=1))


if __name__ == "__main__":
    main()
