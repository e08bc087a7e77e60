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


def localize(state: memory.MemoryState, x: Array, sigma: float | Array = 2.0, labels: Array | None = None,
             among: Array | None = None):
    """(cluster, node, ok) for feature x [D]: ok is False (cluster -1) when the nearest
    node is farther than sigma * T_node, i.e. the place is not on the map. `labels` [C]
    replaces the cluster labels (e.g. `memory.node_labels` to localize to nodes). `among`
    [C] bool restricts the search to those nodes (e.g. `on_map`: nodes of places that the
    map has an edge at)."""
    if among is None:
        node, cluster, dist = memory.predict(state, x)
    else:
        sq = jnp.where(state.alive & among, jnp.sum(jnp.square(state.weights - jnp.asarray(x, state.weights.dtype)),
                                                     axis=1), jnp.inf)
        node = jnp.argmin(sq).astype(jnp.int32)
        cluster, dist = memory.clusters(state)[node], jnp.sqrt(sq[node])
    cluster = cluster if labels is None else labels[node]
    ok = state.alive[node] & jnp.isfinite(dist) & (dist <= sigma * node_threshold(state, node))
    return jnp.where(ok, cluster, -1), node, ok


def candidates(state: memory.MemoryState, x: Array, sigma: float | Array = 2.0, labels: Array | None = None,
               k: int = 1, among: Array | None = None) -> Array:
    """Multi-hypothesis localization: the places [C] bool of the `k` nearest live nodes to
    x [D] that each pass their own σ_r check (distance ≤ sigma · T_node). With k = 1 it is
    `localize`'s one place (or none when off the map). `among` as in `localize`.

    A deviation from the paper, which keeps only the nearest node: views along a route are
    averaged into few, broad nodes, and the single nearest one is often a node that has no
    association towards the goal while the second or third nearest has. Treating the k
    nearest as the robot's possible places lets the planner start from any of them."""
    labels = memory.clusters(state) if labels is None else labels
    c = state.capacity
    live = state.alive if among is None else state.alive & among
    sq = jnp.where(live, jnp.sum(jnp.square(state.weights - jnp.asarray(x, state.weights.dtype)), axis=1), jnp.inf)
    k = min(int(k), c)
    neg, nodes = jax.lax.top_k(-sq, k)
    dist = jnp.sqrt(jnp.maximum(-neg, 0.0))
    thresholds = jax.vmap(lambda n: node_threshold(state, n))(nodes)
    ok = jnp.isfinite(dist) & state.alive[nodes] & (dist <= sigma * thresholds)
    place = jnp.where(ok, labels[nodes], c)
    return jnp.zeros((c,), bool).at[place].set(True, mode="drop")


def on_map(cost: Array, labels: Array) -> Array:
    """[C] bool: the nodes whose place (`labels`) has at least one edge in the map `cost`
    [C, C]. Localizing among these only (a deviation from the paper's nearest node of the
    whole memory) keeps the robot and its goal on places the planner can use: with raw
    pixel features the nearest node of a view is often a node that no association
    reaches, e.g. the goal image at the exact site against the slightly offset views that
    the guide's legs ended with."""
    has_edge = jnp.any(jnp.isfinite(cost), axis=0) | jnp.any(jnp.isfinite(cost), axis=1)
    return (labels >= 0) & has_edge[jnp.maximum(labels, 0)]
