"""Localization on the learned map (Sec. 4.3.2): the nearest image node, or "off the map".

The paper stops when the distance to the nearest node exceeds σ_r. σ_r is relative here:
a multiple of that node's similarity threshold T (Eq. 12), so one setting works whatever
the scale of the features.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from soiam_jax import memory

Array = jax.Array


def node_threshold(state: memory.MemoryState, node: Array) -> Array:
    """Eq. 12 for one node: max distance to its neighbours, else to the nearest other node."""
    w = state.weights
    dist = jnp.sqrt(jnp.maximum(jnp.sum(jnp.square(w - w[node]), axis=1), 0.0))
    neighbours = state.edge_age[node] >= 0
    others = state.alive & (jnp.arange(state.capacity) != node)
    return jnp.where(jnp.any(neighbours), jnp.max(jnp.where(neighbours, dist, -jnp.inf)),
                     jnp.min(jnp.where(others, dist, jnp.inf)))


def localize(state: memory.MemoryState, x: Array, sigma: float | Array = 2.0, labels: Array | None = None):
    """(cluster, node, ok) for feature x [D]: ok is False (cluster -1) when the nearest
    node is farther than sigma * T_node, i.e. the place is not on the map. `labels` [C]
    replaces the cluster labels (e.g. `memory.node_labels` to localize to nodes)."""
    node, cluster, dist = memory.predict(state, x)
    cluster = cluster if labels is None else labels[node]
    ok = state.alive[node] & (dist <= sigma * node_threshold(state, node))
    return jnp.where(ok, cluster, -1), node, ok
