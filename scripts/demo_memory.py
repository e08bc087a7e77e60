"""Memory-layer demo on data with known clusters: the 2-D SOINN set and sklearn's digits.

Prints nodes, clusters and agreement with the truth for the paper's literal rules and for
the SOINN-family options, and writes a picture of both 2-D memories.
    python scripts/demo_memory.py [--out runs/demo_memory] [--quick]
"""

import argparse
import pathlib
import time

import jax
import jax.numpy as jnp
import numpy as np

import soiam_jax as sj
from soiam_jax.evaluation import nearest_node_recognition, summary
from soiam_jax.toydata import soinn_2d

SETTINGS = {"literal (paper)": sj.Params(), "SOINN options": sj.Params.soinn()}


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", default="runs/demo_memory", help="folder for the figure")
    parser.add_argument("--quick", action="store_true", help="smaller data, for a smoke test")
    args = parser.parse_args()
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = 1500 if args.quick else 6000
    xs, labels = soinn_2d(0, n, noise=0.05)
    stream = jnp.asarray(np.tile(xs, (2, 1)))
    fig, axes = plt.subplots(1, 2, figsize=(10, 5))
    print(f"2-D SOINN set: {n} points (5 shapes + 5% noise), two passes, capacity 512")
    print(f"{'rules':<18}{'nodes':>7}{'clusters':>10}{'>=3 nodes':>11}{'ARI':>7}{'s':>7}")
    for ax, (name, params) in zip(axes, SETTINGS.items()):
        start = time.perf_counter()
        state, _ = sj.fit(params, sj.init(512, 2), stream)
        jax.block_until_ready(state)
        s = summary(state, jnp.asarray(xs), labels)
        print(f"{name:<18}{s['nodes']:>7}{s['clusters']:>10}{s['clusters_3plus']:>11}{s['ari']:>7.3f}"
              f"{time.perf_counter() - start:>7.1f}")
        sj.plot.draw_memory_2d(state, ax, xs, f"{name}: {s['nodes']} nodes, {s['clusters']} clusters "
                               f"({s['clusters_3plus']} with >= 3 nodes), ARI {s['ari']:.2f}")
    fig.tight_layout()
    fig.savefig(out / "soinn_2d.png", dpi=120)
    print(f"figure: {out / 'soinn_2d.png'}")

    from sklearn.datasets import load_digits
    x, y = load_digits(return_X_y=True)
    x = (x / 16.0).astype(np.float32)
    rng = np.random.default_rng(0)
    order = rng.permutation(len(x))
    train, test = order[: len(x) // 2], order[len(x) // 2:]
    passes = 1 if args.quick else 3
    stream = jnp.asarray(np.concatenate([x[train][rng.permutation(len(train))] for _ in range(passes)]))
    print(f"\ndigits (8x8, 64-D): {len(train)} train / {len(test)} test, {passes} shuffled passes, capacity 512")
    print(f"{'rules':<18}{'nodes':>7}{'clusters':>10}{'>=3 nodes':>11}{'recognition':>13}")
    for name, params in SETTINGS.items():
        state, _ = sj.fit(params, sj.init(512, 64), stream)
        sizes = sj.evaluation.cluster_sizes(state)
        acc = nearest_node_recognition(state, x[train], y[train], x[test], y[test])
        print(f"{name:<18}{int(state.alive.sum()):>7}{len(sizes):>10}{int((sizes >= 3).sum()):>11}{acc:>13.3f}")


if __name__ == "__main__":
    main()
