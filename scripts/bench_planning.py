"""Benchmark of map building and planning (Sec. 4.3.1-4.3.2) at 64, 256 and 1024 places.

A synthetic learned state per seed: an image memory holding N place clusters of two nodes
each (capacity 2N), an action memory of four (L, R) commands, and 4N associations (a ring
of places plus random chords). Timed: `graph.build_map`, which labels clusters, prunes and
picks the dominant action per edge, and one `graph.plan`, which runs Dijkstra and looks up
the actions. Both are timed on one state and vmapped over 64 seeds, after compilation.
Baselines from the same run: scipy's C Dijkstra (`scipy.sparse.csgraph.dijkstra`, one
source) on the same cost matrix, and the paper's figures (map about 16 s, path under 2 min).

    python scripts/bench_planning.py [--sizes 64 256 1024] [--seeds 64]
"""

from __future__ import annotations

import argparse
import time

import jax
import jax.numpy as jnp
import numpy as np

from soiam_jax import assoc, graph, memory


def synthetic_state(seed: int, places: int):
    """(image memory, action memory, association table) with `places` clusters."""
    rng = np.random.default_rng(seed)
    c = 2 * places
    weights = rng.normal(0, 1, (c, 8)).astype(np.float32)
    edge_age = np.full((c, c), -1, np.int32)
    edge_age[np.arange(0, c, 2), np.arange(1, c, 2)] = 1
    edge_age[np.arange(1, c, 2), np.arange(0, c, 2)] = 1
    image = memory.refresh_caches(memory.MemoryState(
        weights=jnp.asarray(weights), alive=jnp.ones(c, bool), wins=jnp.ones(c, jnp.int32),
        et=jnp.zeros(c, jnp.int32), edge_age=jnp.asarray(edge_age), sq_norm=jnp.zeros(c),
        degree=jnp.zeros(c, jnp.int32), neighbour_sum=jnp.zeros(c, jnp.int32), steps=jnp.zeros((), jnp.int32),
        origin=jnp.zeros(8)))
    commands = np.array([[1, 1], [-1, 1], [1, -1], [-1, -1]], np.float32)
    action = memory.refresh_caches(memory.MemoryState(
        weights=jnp.asarray(np.pad(commands, ((0, 4), (0, 0)))), alive=jnp.arange(8) < 4,
        wins=jnp.ones(8, jnp.int32), et=jnp.zeros(8, jnp.int32), edge_age=jnp.full((8, 8), -1, jnp.int32),
        sq_norm=jnp.zeros(8), degree=jnp.zeros(8, jnp.int32), neighbour_sum=jnp.zeros(8, jnp.int32),
        steps=jnp.zeros((), jnp.int32), origin=jnp.zeros(2)))
    p = np.arange(places)
    q = np.concatenate([p, (p + 1) % places, rng.integers(0, places, 2 * places)])
    f = np.concatenate([(p + 1) % places, p, rng.integers(0, places, 2 * places)])
    n = len(q)
    table = assoc.AssocState(
        from_slot=jnp.asarray(2 * q + rng.integers(0, 2, n), jnp.int32),
        action_slot=jnp.asarray(rng.integers(0, 4, n), jnp.int32),
        to_slot=jnp.asarray(2 * f + rng.integers(0, 2, n), jnp.int32),
        age=jnp.asarray(rng.integers(1, 5, n), jnp.int32), valid=jnp.ones(n, bool))
    return image, action, table


def best_time(fn, *args, repeats=5):
    jax.block_until_ready(fn(*args))
    best = np.inf
    for _ in range(repeats):
        start = time.perf_counter()
        jax.block_until_ready(fn(*args))
        best = min(best, time.perf_counter() - start)
    return best


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--sizes", type=int, nargs="+", default=[64, 256, 1024])
    parser.add_argument("--seeds", type=int, default=64)
    args = parser.parse_args()
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import dijkstra

    params = assoc.AssocParams()
    build = jax.jit(lambda i, a, t: graph.build_map(params, t, i, a))
    plan = jax.jit(graph.plan)
    build_many = jax.jit(jax.vmap(lambda i, a, t: graph.build_map(params, t, i, a)))
    plan_many = jax.jit(jax.vmap(graph.plan, in_axes=(0, None, None)))
    device = jax.devices()[0]
    print(f"# planning benchmark on {device.platform} ({device.device_kind}), jax {jax.__version__}; "
          f"paper: map ≈ 16 s, path < 120 s")
    print("| places | map build (1) | plan (1) | scipy Dijkstra (1) | plan ÷ scipy | "
          f"map build ({args.seeds} seeds) | plan ({args.seeds} seeds) | per seed: build + plan | paper ÷ ours |")
    print("|---|---|---|---|---|---|---|---|---|")
    for n in args.sizes:
        image, action, table = synthetic_state(0, n)
        start = time.perf_counter()
        the_map = build(image, action, table)
        jax.block_until_ready(plan(the_map, 0, n))
        compile_s = time.perf_counter() - start
        t_build = best_time(build, image, action, table)
        src, dst = 0, 2 * (n // 2)  # cluster ids are even slots: the opposite side of the ring
        t_plan = best_time(plan, the_map, src, dst)
        result = plan(the_map, src, dst)
        cost = np.asarray(the_map.cost)
        sparse = csr_matrix(np.where(np.isfinite(cost), cost, 0.0))
        t_scipy = best_time(lambda: dijkstra(sparse, indices=src))
        assert np.isclose(dijkstra(sparse, indices=src)[dst], float(result.num_nodes) - 1)

        batch = [synthetic_state(s, n) for s in range(args.seeds)]
        stacked = jax.tree.map(lambda *v: jnp.stack(v), *batch)
        maps = build_many(*stacked)
        t_build_b = best_time(build_many, *stacked, repeats=3)
        t_plan_b = best_time(plan_many, maps, src, dst, repeats=3)
        per_seed = (t_build_b + t_plan_b) / args.seeds
        print(f"| {n} | {t_build * 1e3:.2f} ms | {t_plan * 1e3:.2f} ms | {t_scipy * 1e3:.3f} ms | "
              f"{t_plan / t_scipy:.1f} | {t_build_b * 1e3:.1f} ms | {t_plan_b * 1e3:.1f} ms | "
              f"{per_seed * 1e3:.2f} ms | {(16 + 120) / (t_build + t_plan):,.0f}× |  (compile {compile_s:.1f} s)")


if __name__ == "__main__":
    main()
