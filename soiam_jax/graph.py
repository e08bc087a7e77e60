"""Topological map, shortest paths and action planning (paper Sec. 4.3.1-4.3.2).

The map is a directed graph over image clusters, dense over the memory's capacity C (a
cluster's id is its smallest slot, so ids lie in [0, C)). Edge q → f exists when some
association q ∧ a → f with age ≥ `age_threshold` links the two clusters. The edge carries
the dominant association, the oldest one, and its action: the prototype (Eq. 13) of that
association's action cluster, an (L, R) wheel command. Shortest paths use Dijkstra on the
dense cost matrix; with the default unit costs this reduces to breadth-first search.
`plan_multi` / `shortest_path_multi` plan from a set of possible current places to a set of
goal places (all sources at distance 0), for multi-hypothesis localization.
"""

from __future__ import annotations

from typing import Any

import jax
import jax.numpy as jnp

from soiam_jax import assoc as assoc_lib
from soiam_jax import memory
from soiam_jax.memory import _pytree_dataclass

Array = jax.Array


@_pytree_dataclass
class Map:
    """The topological map: costs and dominant association per cluster pair."""

    cost: Array  # [C, C] float32, +inf where there is no edge
    assoc_index: Array  # [C, C] int32, dominant association of the edge, -1 if none
    support: Array  # [C, C] int32, age of the dominant association
    action: Array  # [C, C, A] float32, the dominant action's prototype, e.g. (L, R)
    places: Array  # [C] bool, cluster ids that exist in the image memory


@_pytree_dataclass
class Plan:
    """A path through the map and the action for each fragment (Sec. 4.3.2)."""

    nodes: Array  # [C] int32 cluster ids from start to goal, padded with -1
    num_nodes: Array  # number of valid entries of `nodes` (0 when there is no path)
    actions: Array  # [C, A] action of fragment k (nodes[k] -> nodes[k+1]), 0-padded
    assoc_index: Array  # [C] int32 association used for fragment k, -1 padded
    reachable: Array  # bool: False means "no path" and every array above is padding

    @property
    def num_fragments(self) -> Array:
        return jnp.maximum(self.num_nodes - 1, 0)


def build_map(params: assoc_lib.AssocParams, table: assoc_lib.AssocState,
              places: memory.MemoryState, actions: memory.MemoryState,
              cost_of_support: Any = None, place_labels: Array | None = None) -> Map:
    """Sec. 4.3.1: an edge from the from-place to the to-place of every association with
    age ≥ age_threshold, labelled by its action. Costs are 1 per edge unless
    `cost_of_support` (a function of the edge's support, e.g. `lambda s: 1 / s`) is given.
    `place_labels` [C] replaces the image memory's cluster labels (e.g. `memory.node_labels`
    for a map over nodes); a label must be the slot of one of its members."""
    c = places.capacity
    place_labels = memory.clusters(places) if place_labels is None else place_labels
    action_labels = memory.clusters(actions)

    q = assoc_lib.labels_of(place_labels, table.from_slot)
    f = assoc_lib.labels_of(place_labels, table.to_slot)
    a = assoc_lib.labels_of(action_labels, table.action_slot)
    keep = table.valid & (table.age >= params.age_threshold) & (q >= 0) & (f >= 0) & (a >= 0) & (q != f)
    row = jnp.where(keep, q, c)  # out of range -> dropped
    support = jnp.full((c, c), -1, jnp.int32).at[row, f].max(jnp.where(keep, table.age, -1), mode="drop")
    dominant = keep & (table.age == support[jnp.minimum(row, c - 1), jnp.maximum(f, 0)])
    index = jnp.arange(table.capacity, dtype=jnp.int32)
    big = jnp.int32(table.capacity)
    assoc_index = jnp.full((c, c), big).at[row, f].min(jnp.where(dominant, index, big), mode="drop")
    has_edge = assoc_index < big
    assoc_index = jnp.where(has_edge, assoc_index, -1)

    protos = memory.prototypes(actions)  # [C_action] prototype slot per action label
    edge_action_label = jnp.where(has_edge, a[jnp.maximum(assoc_index, 0)], 0)
    action = actions.weights[jnp.maximum(protos[edge_action_label], 0)]
    action = jnp.where(has_edge[..., None], action, 0.0)
    if cost_of_support is None:
        cost = jnp.where(has_edge, 1.0, jnp.inf)
    else:
        cost = jnp.where(has_edge, cost_of_support(jnp.maximum(support, 1).astype(jnp.float32)), jnp.inf)
    slots = jnp.arange(c, dtype=jnp.int32)
    return Map(cost=cost.astype(jnp.float32), assoc_index=assoc_index, support=jnp.where(has_edge, support, 0),
               action=action, places=place_labels == slots)


def shortest_path(cost: Array, src: Array, dst: Array):
    """Dijkstra on a dense [N, N] cost matrix (+inf = no edge, costs ≥ 0).

    Returns (nodes [N] int32 from src to dst padded with -1, num_nodes, reachable, total
    cost). An unreachable dst gives reachable=False, num_nodes=0 and an all -1 path.
    """
    n = cost.shape[0]
    src = jnp.asarray(src, jnp.int32)
    dst = jnp.asarray(dst, jnp.int32)
    slots = jnp.arange(n)
    return shortest_path_multi(cost, slots == src, slots == dst)


def shortest_path_multi(cost: Array, sources: Array, targets: Array, start_cost: Array | None = None):
    """Multi-source, multi-target Dijkstra on a dense [N, N] cost matrix: the shortest path
    from any node with `sources` [N] bool to any node with `targets` [N] bool (all sources
    start at distance 0, or at `start_cost` [N]; the nearest target wins, ties to the
    smallest id). Same returns as `shortest_path`; no source or no reachable target gives
    reachable=False."""
    n = cost.shape[0]
    sources = jnp.asarray(sources, bool)
    targets = jnp.asarray(targets, bool)
    dist0 = jnp.where(sources, 0.0 if start_cost is None else start_cost, jnp.inf).astype(cost.dtype)

    def relax(_, carry):
        dist, done, prev = carry
        u = jnp.argmin(jnp.where(done, jnp.inf, dist))
        active = ~done[u] & jnp.isfinite(dist[u])
        through = dist[u] + cost[u]
        better = active & (through < dist) & ~done
        return (jnp.where(better, through, dist), done.at[u].set(done[u] | active),
                jnp.where(better, u, prev).astype(jnp.int32))

    dist, _, prev = jax.lax.fori_loop(0, n, relax, (dist0, jnp.zeros((n,), bool), jnp.full((n,), -1, jnp.int32)))
    to_target = jnp.where(targets, dist, jnp.inf)
    dst = jnp.argmin(to_target).astype(jnp.int32)
    reachable = jnp.isfinite(to_target[dst])

    # Walk back from dst along prev (a source has no prev), writing the path reversed, then flip it.
    def back(carry):
        k, node, rev = carry
        return k + 1, prev[node], rev.at[k].set(node)

    num, _, rev = jax.lax.while_loop(lambda c: (c[1] >= 0) & (c[0] < n), back,
                                     (jnp.int32(0), jnp.where(reachable, dst, -1), jnp.full((n,), -1, jnp.int32)))
    k = jnp.arange(n)
    nodes = jnp.where(k < num, rev[jnp.clip(num - 1 - k, 0, n - 1)], -1)
    return nodes, num, reachable, jnp.where(reachable, to_target[dst], jnp.inf)


def plan(the_map: Map, src: Array, dst: Array) -> Plan:
    """Sec. 4.3.2: the shortest place sequence from cluster src to cluster dst and, for each
    fragment, the association (and action) linking it to the next place; the last
    fragment's association has the goal as its to-place."""
    c = the_map.cost.shape[0]
    slots = jnp.arange(c)
    src, dst = jnp.asarray(src, jnp.int32), jnp.asarray(dst, jnp.int32)
    return plan_multi(the_map, slots == src, slots == dst)


def plan_multi(the_map: Map, sources: Array, targets: Array, start_cost: Array | None = None) -> Plan:
    """`plan` from any of several possible current places `sources` [C] bool to any of
    several goal places `targets` [C] bool (multi-hypothesis localization; a deviation from
    the paper's single nearest node, see `soiam_jax.navigate`). With one source and one
    target it is `plan`. `start_cost` [C] adds a cost to starting at each source (an
    unlikely place costs more: `navigators.belief`)."""
    sources = jnp.asarray(sources, bool) & the_map.places
    targets = jnp.asarray(targets, bool) & the_map.places
    nodes, num, reachable, _ = shortest_path_multi(the_map.cost, sources, targets, start_cost)
    num = jnp.where(reachable, num, 0)
    nodes = jnp.where(reachable, nodes, -1)
    k = jnp.arange(nodes.shape[0])
    fragment = k < num - 1
    nxt = jnp.roll(nodes, -1)
    here, there = jnp.maximum(nodes, 0), jnp.maximum(nxt, 0)
    assoc_index = jnp.where(fragment, the_map.assoc_index[here, there], -1)
    actions = jnp.where(fragment[:, None], the_map.action[here, there], 0.0)
    return Plan(nodes=nodes, num_nodes=num, actions=actions, assoc_index=assoc_index, reachable=reachable)
