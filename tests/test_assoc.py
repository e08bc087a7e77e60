"""The associative layer (Sec. 4.2): ages, both conflict readings, overflow, pruning at
map-build time, and associations that survive node deletions in the memory layer."""

import jax
import jax.numpy as jnp
import numpy as np

import soiam_jax as sj
from soiam_jax import assoc, graph


def labels(n):
    """Every slot its own cluster."""
    return jnp.arange(n, dtype=jnp.int32)


def test_new_association_starts_at_one_and_repeats_add_one():
    table = assoc.init(8)
    p = assoc.AssocParams()
    for expected in (1, 2, 3):
        table, info = assoc.learn(p, table, 0, 1, 2, labels(4), labels(4))
        assert int(table.age[0]) == expected and int(info.index) == 0
    assert bool(info.created) is False and int(table.valid.sum()) == 1


def test_same_clusters_are_the_same_association():
    """Slots 0 and 1 in one cluster: (1, a, 2) reinforces (0, a, 2) instead of adding a row."""
    table = assoc.init(8)
    place_labels = jnp.array([0, 0, 2, 3], jnp.int32)
    table, _ = assoc.learn(assoc.AssocParams(), table, 0, 0, 2, place_labels, labels(4))
    table, info = assoc.learn(assoc.AssocParams(), table, 1, 0, 2, place_labels, labels(4))
    assert int(table.valid.sum()) == 1 and int(table.age[0]) == 2 and not bool(info.created)


def test_literal_conflict_same_places_other_action():
    p = assoc.AssocParams()
    table = assoc.init(8)
    for _ in range(3):
        table, _ = assoc.learn(p, table, 0, 1, 2, labels(4), labels(4))  # q ∧ a1 -> f, age 3
    table, info = assoc.learn(p, table, 0, 3, 2, labels(4), labels(4))  # q ∧ a3 -> f conflicts
    assert int(info.conflicts) == 1 and int(table.age[0]) == 2 and int(table.age[1]) == 1
    table, info = assoc.learn(p, table, 0, 1, 3, labels(4), labels(4))  # other to-place: no conflict
    assert int(info.conflicts) == 0


def test_other_reading_same_place_and_action_other_destination():
    p = assoc.AssocParams(conflict_same_action=True)
    table = assoc.init(8)
    table, _ = assoc.learn(p, table, 0, 1, 2, labels(4), labels(4))
    table, _ = assoc.learn(p, table, 0, 1, 2, labels(4), labels(4))
    table, info = assoc.learn(p, table, 0, 1, 3, labels(4), labels(4))  # same q, a; new f
    assert int(info.conflicts) == 1 and int(table.age[0]) == 1
    table, info = assoc.learn(p, table, 0, 2, 2, labels(4), labels(4))  # other action: no conflict
    assert int(info.conflicts) == 0


def test_full_table_counts_overflow_and_writes_nothing():
    table = assoc.init(2)
    p = assoc.AssocParams()
    table, _ = assoc.learn(p, table, 0, 0, 1, labels(4), labels(4))
    table, _ = assoc.learn(p, table, 1, 0, 2, labels(4), labels(4))
    full = table
    table, info = assoc.learn(p, table, 2, 0, 3, labels(4), labels(4))
    assert bool(info.overflow) and int(info.index) == -1
    for a, b in zip(jax.tree.leaves(full), jax.tree.leaves(table)):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
    table, info = assoc.learn(p, table, 0, 0, 1, labels(4), labels(4))  # known ones still learn
    assert not bool(info.overflow) and int(table.age[0]) == 2


def line_world():
    """Three well-separated places with several nodes each, and one action node."""
    rng = np.random.default_rng(0)
    centres = np.array([[0.0, 0.0], [10.0, 0.0], [20.0, 0.0]])
    xs = np.concatenate([c + 0.3 * rng.standard_normal((60, 2)) for c in centres for _ in range(2)])
    rng.shuffle(xs)
    places, _ = sj.fit(sj.Params(et_max=10_000), sj.init(64, 2), jnp.asarray(xs, jnp.float32))
    actions, _ = sj.fit(sj.Params(), sj.init(8, 2), jnp.asarray([[1.0, 1.0], [1.0, 1.01], [1.01, 1.0]]))
    return places, actions, centres


def test_map_prunes_young_associations_at_build_time():
    places, actions, centres = line_world()
    pl = np.asarray(sj.clusters(places))
    node = [int(sj.predict(places, jnp.asarray(c, jnp.float32))[0]) for c in centres]
    act = int(sj.predict(actions, jnp.array([1.0, 1.0]))[0])
    al = sj.clusters(actions)
    table = assoc.init(16)
    for _ in range(3):
        table, _ = assoc.learn(assoc.AssocParams(), table, node[0], act, node[1], jnp.asarray(pl), al)
    table, _ = assoc.learn(assoc.AssocParams(), table, node[1], act, node[2], jnp.asarray(pl), al)
    strict = graph.build_map(assoc.AssocParams(age_threshold=2), table, places, actions)
    loose = graph.build_map(assoc.AssocParams(age_threshold=1), table, places, actions)
    c = [pl[n] for n in node]
    assert np.isfinite(float(strict.cost[c[0], c[1]])) and not np.isfinite(float(strict.cost[c[1], c[2]]))
    assert np.isfinite(float(loose.cost[c[1], c[2]])) and int(loose.support[c[0], c[1]]) == 3
    np.testing.assert_allclose(np.asarray(loose.action[c[0], c[1]]), [1.0, 1.0], atol=0.02)
    assert int(table.valid.sum()) == 2  # pruning did not touch the table


def test_associations_survive_node_deletions():
    """Learn a chain of places, delete the very nodes the associations point at, re-point,
    and the map still plans 0 -> 1 -> 2 through the surviving nodes of each place."""
    places, actions, centres = line_world()
    pl = sj.clusters(places)
    node = [int(sj.predict(places, jnp.asarray(c, jnp.float32))[0]) for c in centres]
    act = int(sj.predict(actions, jnp.array([1.0, 1.0]))[0])
    table = assoc.init(16)
    for q, f in ((0, 1), (1, 2)):
        table, _ = assoc.learn(assoc.AssocParams(), table, node[q], act, node[f], pl, sj.clusters(actions))
    before_plan = graph.plan(graph.build_map(assoc.AssocParams(), table, places, actions), pl[node[0]], pl[node[2]])
    assert bool(before_plan.reachable) and int(before_plan.num_nodes) == 3

    # Force deletions: kill the nodes the associations use (keeping each place's cluster).
    killed = places.alive.at[jnp.array(node)].set(False)
    edge_age = jnp.where(killed[:, None] & killed[None, :], places.edge_age, -1)
    after = sj.memory.refresh_caches(places.__class__(**{**places.__dict__, "alive": killed, "edge_age": edge_age}))
    moved = assoc.repoint_map(places, after)
    table = assoc.repoint_places(table, moved)
    assert int(table.valid.sum()) == 2
    w = np.asarray(places.weights)
    for k in node:
        target = int(moved[k])
        same = np.flatnonzero(np.asarray(killed) & (np.asarray(pl) == int(pl[k])))
        assert target in same and target == same[np.argmin(np.linalg.norm(w[same] - w[k], axis=1))]
    the_map = graph.build_map(assoc.AssocParams(), table, after, actions)
    new_labels = sj.clusters(after)
    start, goal = (int(sj.predict(after, jnp.asarray(c, jnp.float32))[1]) for c in (centres[0], centres[2]))
    plan = graph.plan(the_map, start, goal)
    assert bool(plan.reachable) and int(plan.num_nodes) == 3
    assert int(np.asarray(new_labels)[int(moved[node[1]])]) == int(plan.nodes[1])

    # A place with no survivor drops its associations.
    gone = after.alive & (sj.clusters(after) != new_labels[moved[node[2]]])
    edge_age = jnp.where(gone[:, None] & gone[None, :], after.edge_age, -1)
    emptied = sj.memory.refresh_caches(after.__class__(**{**after.__dict__, "alive": gone, "edge_age": edge_age}))
    table = assoc.repoint_places(table, assoc.repoint_map(after, emptied))
    assert int(table.valid.sum()) == 1
