"""Scoring a memory layer against known labels (the README's "behaviour on known data")."""

from __future__ import annotations

import numpy as np

from soiam_jax import memory


def cluster_sizes(state: memory.MemoryState) -> np.ndarray:
    """Number of nodes in each cluster, largest first."""
    labels = np.asarray(memory.clusters(state))
    _, sizes = np.unique(labels[labels >= 0], return_counts=True)
    return np.sort(sizes)[::-1]


def nearest_node_recognition(state, train_x, train_y, test_x, test_y) -> float:
    """Label every node by the majority label of the training inputs it is nearest to, then
    classify each test input by its nearest node's label (-1 if that node won none)."""
    train_nodes = np.asarray(memory.predict(state, train_x)[0])
    node_label = np.full(state.capacity, -1)
    for node in np.unique(train_nodes):
        node_label[node] = np.bincount(np.asarray(train_y)[train_nodes == node]).argmax()
    test_nodes = np.asarray(memory.predict(state, test_x)[0])
    return float(np.mean(node_label[test_nodes] == np.asarray(test_y)))


def summary(state, xs, labels) -> dict:
    """Nodes, clusters (all, and with >= 3 nodes) and the adjusted Rand index of the
    nearest node's cluster against the true labels of the non-noise inputs (label >= 0)."""
    from sklearn.metrics import adjusted_rand_score

    sizes = cluster_sizes(state)
    predicted = np.asarray(memory.predict(state, xs)[1])
    keep = np.asarray(labels) >= 0
    return dict(nodes=int(np.asarray(state.alive).sum()), clusters=len(sizes),
                clusters_3plus=int((sizes >= 3).sum()),
                ari=float(adjusted_rand_score(np.asarray(labels)[keep], predicted[keep])))
