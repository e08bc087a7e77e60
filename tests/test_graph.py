"""Shortest paths and plans against networkx on random graphs, connected or not."""

import dataclasses

import jax
import jax.numpy as jnp
import networkx as nx
import numpy as np
import pytest

from soiam_jax import graph


def random_costs(rng, n, p, unit):
    cost = np.where(rng.random((n, n)) < p, 1.0 if unit else rng.uniform(0.1, 5.0, (n, n)), np.inf)
    np.fill_diagonal(cost, np.inf)
    return cost.astype(np.float32)


def to_networkx(cost):
    g = nx.DiGraph()
    g.add_nodes_from(range(len(cost)))
    for i, j in zip(*np.nonzero(np.isfinite(cost))):
        g.add_edge(int(i), int(j), weight=float(cost[i, j]))
    return g


@pytest.mark.parametrize("unit", [True, False])
@pytest.mark.parametrize("n,p", [(12, 0.08), (40, 0.05), (64, 0.02)])  # sparse: many unreachable pairs
def test_shortest_path_matches_networkx(n, p, unit):
    rng = np.random.default_rng(n * 7 + unit)
    sp = jax.jit(graph.shortest_path)
    unreachable = reachable = 0
    for _ in range(4):
        cost = random_costs(rng, n, p, unit)
        g = to_networkx(cost)
        lengths = dict(nx.all_pairs_dijkstra_path_length(g))
        for src, dst in rng.integers(0, n, (25, 2)):
            nodes, num, ok, total = sp(jnp.asarray(cost), src, dst)
            nodes, num = np.asarray(nodes), int(num)
            if dst in lengths[src]:
                reachable += 1
                assert bool(ok)
                np.testing.assert_allclose(float(total), lengths[src][dst], rtol=1e-5)
                path = nodes[:num]
                assert path[0] == src and path[-1] == dst and (nodes[num:] == -1).all()
                np.testing.assert_allclose(cost[path[:-1], path[1:]].sum(), lengths[src][dst], rtol=1e-5)
            else:
                unreachable += 1
                assert not bool(ok) and num == 0 and (nodes == -1).all() and np.isinf(float(total))
    assert reachable > 10 and unreachable > 10


def test_shortest_path_vmaps_over_graphs():
    rng = np.random.default_rng(0)
    costs = np.stack([random_costs(rng, 20, 0.15, True) for _ in range(8)])
    out = jax.jit(jax.vmap(graph.shortest_path, in_axes=(0, None, None)))(jnp.asarray(costs), 0, 5)
    for i in range(8):
        single = graph.shortest_path(jnp.asarray(costs[i]), 0, 5)
        for a, b in zip(out, single):
            np.testing.assert_array_equal(np.asarray(a)[i], np.asarray(b))


@pytest.mark.parametrize("unit", [True, False])
def test_multi_source_multi_target_matches_networkx(unit):
    """Multi-hypothesis planning: the shortest path from any source to any target equals
    networkx's with a super-source (0-cost edges to every source) and super-sink."""
    rng = np.random.default_rng(11 + unit)
    n = 40
    sp = jax.jit(graph.shortest_path_multi)
    reachable = unreachable = 0
    for _ in range(40):
        cost = random_costs(rng, n, 0.03, unit)
        sources, targets = rng.random(n) < 0.05, rng.random(n) < 0.05
        g = to_networkx(cost)
        g.add_edges_from((("S", int(i)) for i in np.nonzero(sources)[0]), weight=0.0)
        g.add_edges_from(((int(j), "T") for j in np.nonzero(targets)[0]), weight=0.0)
        nodes, num, ok, total = sp(jnp.asarray(cost), jnp.asarray(sources), jnp.asarray(targets))
        nodes, num = np.asarray(nodes), int(num)
        if g.has_node("S") and g.has_node("T") and nx.has_path(g, "S", "T"):
            reachable += 1
            best = nx.shortest_path_length(g, "S", "T", weight="weight")
            assert bool(ok)
            np.testing.assert_allclose(float(total), best, rtol=1e-5, atol=1e-6)
            path = nodes[:num]
            assert sources[path[0]] and targets[path[-1]] and (nodes[num:] == -1).all()
            np.testing.assert_allclose(cost[path[:-1], path[1:]].sum(), best, rtol=1e-5, atol=1e-6)
        else:
            unreachable += 1
            assert not bool(ok) and num == 0 and (nodes == -1).all() and np.isinf(float(total))
    assert reachable > 5 and unreachable > 5


def test_plan_multi_with_one_source_and_target_is_plan():
    rng = np.random.default_rng(3)
    c = 16
    cost = random_costs(rng, c, 0.2, True)
    edges = np.isfinite(cost)
    the_map = graph.Map(cost=jnp.asarray(cost), assoc_index=jnp.asarray(np.where(edges, 1, -1), jnp.int32),
                        support=jnp.asarray(edges, jnp.int32),
                        action=jnp.asarray(rng.normal(size=(c, c, 2)) * edges[..., None], jnp.float32),
                        places=jnp.asarray(rng.random(c) < 0.9))
    slots = np.arange(c)
    plan, plan_multi = jax.jit(graph.plan), jax.jit(graph.plan_multi)  # compiled once: eager, it took 28 s
    for src, dst in rng.integers(0, c, (30, 2)):
        one = plan(the_map, src, dst)
        multi = plan_multi(the_map, jnp.asarray(slots == src), jnp.asarray(slots == dst))
        for a, b in zip(jax.tree.leaves(one), jax.tree.leaves(multi)):
            np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
    two = plan_multi(the_map, jnp.asarray((slots == 0) | (slots == 1)), jnp.asarray(slots == 5))
    best = min((plan(the_map, s, 5) for s in (0, 1)), key=lambda p: (not bool(p.reachable), int(p.num_nodes)))
    assert bool(two.reachable) == bool(best.reachable)
    if bool(two.reachable):
        assert int(two.num_nodes) == int(best.num_nodes) and int(two.nodes[0]) in (0, 1)


def test_a_distrusted_fragment_is_avoided_unless_it_is_the_only_way():
    """The navigator's replanning after a failed fragment (`navigators.paper.distrusted`): on a
    known graph, 0->1->3 is shortest; with 0->1 penalised the plan goes 0->2->4->3; with
    the detour removed it takes 0->1 again (penalised, not deleted)."""
    from soiam_jax.navigators import paper
    inf = np.inf
    cost = np.full((5, 5), inf, np.float32)
    for i, j in [(0, 1), (1, 3), (0, 2), (2, 4), (4, 3)]:
        cost[i, j] = 1.0
    the_map = graph.Map(cost=jnp.asarray(cost), assoc_index=jnp.zeros((5, 5), jnp.int32),
                        support=jnp.ones((5, 5), jnp.int32), action=jnp.zeros((5, 5, 2)), places=jnp.ones(5, bool))
    none = jnp.full((paper.FAILED_EDGES, 2), 5, jnp.int32)
    failed = none.at[0].set(jnp.array([0, 1]))
    path = lambda m: [int(n) for n in np.asarray(graph.plan(m, 0, 3).nodes) if n >= 0]
    assert path(paper.distrusted(the_map, none, 10.0)) == [0, 1, 3]
    assert path(paper.distrusted(the_map, failed, 10.0)) == [0, 2, 4, 3]
    no_detour = dataclasses.replace(the_map, cost=the_map.cost.at[2, 4].set(inf))
    assert path(paper.distrusted(no_detour, failed, 10.0)) == [0, 1, 3]
    assert path(paper.distrusted(the_map, failed, 0.0)) == [0, 1, 3]  # penalty 0: the paper's replanning
