"""Shortest paths and plans against networkx on random graphs, connected or not."""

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
