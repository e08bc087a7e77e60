"""Exploration: the random walk's triples chain up, and the guide reaches a block's place."""

import jax
import jax.numpy as jnp
import numpy as np

from soiam_jax.world import env, policies


def test_random_walk_triples_and_guide():
    world = env.load_world("exp1_blocks", action_seconds=0.5)
    target = jnp.asarray(world.places["camera"][:2], jnp.float32)

    @jax.jit
    def both(key):
        state = env.reset(world, key)
        _, walk = policies.explore(world, state, key, 8, policies.random_action)
        guide = lambda k, pose: policies.guide_action(pose, target, jnp.array(True))
        _, guided = policies.explore(world, state, key, 30, guide)
        return walk, guided

    walk, guided = both(jax.random.key(3))
    walk = jax.tree.map(np.asarray, walk)
    assert walk["before"].shape == (8, 40, 40) and walk["action"].shape == (8, 2)
    assert (np.abs(walk["action"]) <= 1).all() and walk["action"].std() > 0.2
    np.testing.assert_array_equal(walk["before"][1:], walk["after"][:-1])  # moves chain up
    np.testing.assert_array_equal(walk["pose_before"][1:], walk["pose_after"][:-1])
    final = np.asarray(guided["pose_after"][-1])
    assert np.linalg.norm(final[:2] - np.asarray(target)) < 0.1  # the guide got there
