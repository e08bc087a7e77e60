"""The logic of Experiment 2 (Sec. 5.4) without a simulator: a ring of 12 places, learned
in two phases, each on one half. Start and goal lie in different halves, so a path exists
only after phase 2, and it must be the true shortest one around the ring."""

import jax
import jax.numpy as jnp
import numpy as np

import soiam_jax as sj
from soiam_jax import graph, learner
from soiam_jax.localize import localize

from soiam_jax.toydata import RING_CCW, ring_places, ring_walk

PLACES = 12


def walk(rng, protos, arc, moves):
    return [jnp.asarray(v) for v in ring_walk(rng, protos, arc, moves)]


def test_path_exists_only_after_the_second_phase():
    rng = np.random.default_rng(0)
    protos = ring_places()
    params = learner.LearnerParams(places=sj.Params.soinn())
    state = learner.init(protos.shape[1], 2, place_capacity=512, action_capacity=32, assoc_capacity=512)
    learn = jax.jit(learner.observe_trajectory)
    start, goal = 2, 9  # counter-clockwise 2 -> 1 -> 0 -> 11 -> 10 -> 9: five moves

    state, _ = learn(params, state, *walk(rng, protos, [0, 1, 2, 3, 4, 5, 6], 400))
    start_c, _, start_ok = localize(state.places, jnp.asarray(protos[start], jnp.float32))
    goal_c, _, goal_ok = localize(state.places, jnp.asarray(protos[goal], jnp.float32))
    assert bool(start_ok) and not bool(goal_ok)  # the goal is not on the phase-1 map
    assert not bool(graph.plan(learner.build_map(params, state), start_c, goal_c).reachable)

    state, _ = learn(params, state, *walk(rng, protos, [6, 7, 8, 9, 10, 11, 0], 400))
    the_map = learner.build_map(params, state)
    cluster = [int(localize(state.places, jnp.asarray(p, jnp.float32))[0]) for p in protos]
    assert min(cluster) >= 0 and len(set(cluster)) == PLACES  # every place on the map, distinct
    plan = graph.plan(the_map, cluster[start], cluster[goal])
    assert bool(plan.reachable)
    n = int(plan.num_nodes)
    np.testing.assert_array_equal(np.asarray(plan.nodes)[:n], [cluster[p] for p in (2, 1, 0, 11, 10, 9)])
    np.testing.assert_allclose(np.asarray(plan.actions)[: n - 1], np.tile(RING_CCW, (n - 1, 1)), atol=0.05)
    # The plan's associations lead from each place to the next (Sec. 4.3.2).
    labels = np.asarray(sj.clusters(state.places))
    idx = np.asarray(plan.assoc_index)[: n - 1]
    np.testing.assert_array_equal(labels[np.asarray(state.assoc.from_slot)[idx]], np.asarray(plan.nodes)[: n - 1])
    np.testing.assert_array_equal(labels[np.asarray(state.assoc.to_slot)[idx]], np.asarray(plan.nodes)[1:n])


def test_learner_vmaps_over_seeds_like_single_runs():
    """observe_trajectory vmapped over seeds (different walks) equals per-seed runs."""
    protos = ring_places()
    params = learner.LearnerParams(places=sj.Params.soinn())
    walks = [ring_walk(np.random.default_rng(s), protos, list(range(7)), 60, windows=4) for s in (1, 2)]
    batch = [jnp.asarray(np.stack(parts)) for parts in zip(*walks)]
    init = learner.init(protos.shape[1], 2, place_capacity=128, action_capacity=16, assoc_capacity=128)
    states = jax.tree.map(lambda a: jnp.broadcast_to(a, (2,) + a.shape), init)
    out, infos = jax.jit(jax.vmap(learner.observe_trajectory, in_axes=(None, 0, 0, 0, 0)))(params, states, *batch)
    for i, walk_i in enumerate(walks):
        single, _ = jax.jit(learner.observe_trajectory)(params, init, *map(jnp.asarray, walk_i))
        for name in ("from_slot", "action_slot", "to_slot", "age", "valid"):
            np.testing.assert_array_equal(np.asarray(getattr(single.assoc, name)),
                                          np.asarray(getattr(out.assoc, name))[i], err_msg=name)
        np.testing.assert_array_equal(np.asarray(single.places.edge_age), np.asarray(out.places.edge_age)[i])
    assert int(out.assoc.valid.sum()) > 10
