"""CPU baseline: the C++ SOINN from PyPI ``soinn==0.2.1`` (github uestc-lfs/soinn).

The package is a pybind11 extension with a single function

    soinn.learn(data, dead_age=100, lambda=100, noise=0.5, num_layer=1)
        -> float32 ndarray [n_nodes, dim]   (the node weights of the last layer)

  data       [T, dim] array; cast to C-contiguous float32 (copied if it isn't already)
  dead_age   edges older than this are removed (SOINN "age_max")
  lambda     every lambda inputs: insert a node between the max-error node and
             its max-error neighbour, then remove noise nodes
  noise      a node with one neighbour is removed if its signal count is
             below noise * (mean signal count); nodes with no neighbour are always removed
  num_layer  1 = one SOINN layer; 2 = the second layer learns from the first
             layer's nodes (the old two-layer SOINN)

Only node weights come back: no edges, no labels, no per-node counts.

What is timed: one call to ``soinn.learn``, i.e. ONE online pass over the T
inputs in the given order (the first two inputs become the first two nodes), plus
the binding's copy of every row into its own C++ vector and the copy of the nodes
back out. The float32 cast is done before the clock starts. Best of ``repeats``
runs; each run starts from an empty network (no state is kept between calls).

Parameters used: dead_age=50, lambda=100, noise=0.5, num_layer=1 (SOINN-style
age_max=50 and lambda=100; the binding's own default is dead_age=100).

Caveats:
  * Single-threaded; scalar Euclidean distance with a float64 accumulator; nodes in
    std::map. Every input costs a linear scan over all nodes (two nearest nodes, and
    again for the similarity threshold of a winner that has no neighbours) and a
    scan over all edges (removing old ones), so the rate depends on the node count,
    i.e. on the data and on lambda / dead_age / noise, not only on dim.
  * The library writes one progress line per input to stdout; it goes to /dev/null
    at the file-descriptor level here (the formatting cost is still timed).
  * This is the 2006 (two-layer) SOINN, not ESOINN: every lambda inputs a node
    is inserted (kept only if no error radius grows), then noise nodes go.
    Quirk: neighbours move by (x - w_winner) / (100 M) using the winner's
    already-updated weight.
"""
import os
import sys
import time

import numpy as np

PARAMS = {"dead_age": 50, "lambda": 100, "noise": 0.5, "num_layer": 1}


def _learn_quiet(soinn, x, params):
    """soinn.learn with the C++ progress output (fd 1) sent to /dev/null."""
    sys.stdout.flush()
    saved, devnull = os.dup(1), os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 1)
    try:
        t0 = time.perf_counter()
        nodes = soinn.learn(x, **params)
        return time.perf_counter() - t0, nodes
    finally:
        os.dup2(saved, 1)
        os.close(saved)
        os.close(devnull)


def soinn_cpp_rate(xs: np.ndarray, repeats: int = 3, **params) -> dict | None:
    """Inputs/s of the C++ SOINN over xs [T, dim] (best of `repeats` one-pass runs)."""
    try:
        import soinn
    except ImportError as e:
        print(f"soinn C++ baseline skipped: import soinn failed ({e})")
        return None
    p = {**PARAMS, **params}
    x = np.ascontiguousarray(xs, dtype=np.float32)
    best, nodes = float("inf"), None
    for _ in range(repeats):
        dt, nodes = _learn_quiet(soinn, x, p)
        best = min(best, dt)
    return {"inputs_per_s": x.shape[0] / best, "seconds": best,
            "nodes": int(nodes.shape[0]), "params": p}


def gaussian_blobs(T, dim, k=10, sigma=0.05, seed=0):
    """T points from k Gaussian blobs with centres uniform in [0,1]^dim."""
    rng = np.random.default_rng(seed)
    centres = rng.uniform(0.0, 1.0, (k, dim))
    return centres[rng.integers(0, k, T)] + sigma * rng.standard_normal((T, dim))


if __name__ == "__main__":
    for dim in (2, 576):
        r = soinn_cpp_rate(gaussian_blobs(5000, dim))
        if r is not None:
            print(f"dim={dim:4d} T=5000: {r['inputs_per_s']:10.0f} inputs/s, "
                  f"{r['nodes']} nodes, params={r['params']}")
