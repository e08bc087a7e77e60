"""Pictures of a memory layer (matplotlib is imported only when drawing)."""

from __future__ import annotations

import numpy as np

from soiam_jax import memory


def draw_memory_2d(state: memory.MemoryState, ax, xs=None, title: str | None = None):
    """Nodes and edges of a 2-D memory on a matplotlib axis, nodes coloured by cluster;
    `xs` (the inputs) are drawn faintly underneath."""
    import matplotlib.pyplot as plt

    w = np.asarray(state.weights)
    alive = np.asarray(state.alive)
    labels = np.asarray(memory.clusters(state))
    age = np.asarray(state.edge_age)
    if xs is not None:
        ax.scatter(np.asarray(xs)[:, 0], np.asarray(xs)[:, 1], s=1, c="0.85", zorder=0)
    i, j = np.nonzero(np.triu(age >= 0))
    for a, b in zip(i, j):
        ax.plot(w[[a, b], 0], w[[a, b], 1], c="0.4", lw=0.6, zorder=1)
    roots, colour_index = np.unique(labels[alive], return_inverse=True)
    cmap = plt.get_cmap("tab20")
    ax.scatter(w[alive, 0], w[alive, 1], s=10, c=[cmap(k % 20) for k in colour_index], zorder=2)
    ax.set_aspect("equal")
    ax.set_title(title or f"{alive.sum()} nodes, {len(roots)} clusters", fontsize=9)
    return ax
