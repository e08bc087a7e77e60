"""Exploration: the random walk's triples chain up, and the guide reaches a block's place."""

import jax
import jax.numpy as jnp
import numpy as np

from soiam_jax.world import env, policies


def test_random_walk_triples_and_guide():
    world = env.load_world("exp1_blocks", action_seconds=0.5)
    target = jnp.asarray(world.places["camera"][:2], jnp.float32)

    @jax.jit
    def both(key):  # the two policies as one batch of two robots: one physics program
        state = env.reset(world, key)

        def run(guides):
            policy = lambda k, pose: jnp.where(guides, policies.guide_action(pose, target, jnp.array(True)),
                                               policies.random_action(k, pose))
            return policies.explore(world, state, key, 30, policy)[1]
        return jax.vmap(run)(jnp.array([False, True]))

    runs = jax.tree.map(np.asarray, both(jax.random.key(3)))
    walk = {k: v[0, :8] for k, v in runs.items()}
    guided = {k: v[1] for k, v in runs.items()}
    assert walk["before"].shape == (8, 40, 40) and walk["action"].shape == (8, 2)
    assert (np.abs(walk["action"]) <= 1).all() and walk["action"].std() > 0.2
    np.testing.assert_array_equal(walk["before"][1:], walk["after"][:-1])  # moves chain up
    np.testing.assert_array_equal(walk["pose_before"][1:], walk["pose_after"][:-1])
    final = np.asarray(guided["pose_after"][-1])
    assert np.linalg.norm(final[:2] - np.asarray(target)) < 0.1  # the guide got there


def test_guide_to_each_numbered_box_turns_the_paper_way():
    """Experiment 4's guide in the Experiment 3/4 arena: from the centre, facing a random
    way, it turns on the spot clockwise for boxes 1 and 3 and anticlockwise for 2 and 4, by
    the turn that direction needs, then drives to the box's place without turning again.
    One jit, vmapped over the four boxes; no camera (poses only), to keep it quick."""
    world = env.load_world("exp3_symbols", action_seconds=0.5)
    words = ["one", "two", "three", "four"]
    targets = jnp.asarray([world.places[w][:2] for w in words], jnp.float32)
    clockwise = np.array([True, False, True, False])  # odd boxes clockwise
    moves = 8  # measured: every box reached in 4-6 moves

    @jax.jit
    @jax.vmap
    def guide(key, target, cw):
        def move(state, _):
            pose = env.pose(world, state)
            action = policies.guide_action(pose, target, cw)
            state = env.step(world, state, action)
            return state, (pose, action, env.pose(world, state))

        return jax.lax.scan(move, env.reset(world, key), None, length=moves)[1]  # centre, random yaw

    before, actions, after = map(np.asarray, guide(jax.random.split(jax.random.key(7), 4), targets,
                                                   jnp.asarray(clockwise)))
    for i, word in enumerate(words):
        start, target, sign = before[i, 0], np.asarray(targets[i]), -1.0 if clockwise[i] else 1.0
        bearing = np.arctan2(target[1] - start[1], target[0] - start[0])
        wanted = np.mod(sign * (bearing - start[2]), 2 * np.pi)  # the turn in the guide's direction
        assert 0.3 < wanted < 2 * np.pi - 0.3, f"box {word}: the start yaw needs no clear turn; change the key"
        spinning = np.abs(actions[i, :, 0] + actions[i, :, 1]) < 1e-6  # L = -R
        n_spin = int(np.argmin(spinning))
        assert n_spin >= 1 and not spinning.all(), f"box {word}: no initial spin ({actions[i].round(2).tolist()})"
        dyaw = np.angle(np.exp(1j * (after[i, :, 2] - before[i, :, 2])))  # per move, |.| < 2.5 < pi
        assert np.all(sign * dyaw[:n_spin] > -0.05), f"box {word}: spun the wrong way: {dyaw[:n_spin].round(2)}"
        assert abs(sign * dyaw[:n_spin].sum() - wanted) < 0.35, (
            f"box {word}: spun {dyaw[:n_spin].sum():+.2f} rad, wanted {sign * wanted:+.2f}")
        moving = np.abs(actions[i]).sum(-1) > 0
        assert not (spinning & moving)[n_spin:].any() and np.abs(dyaw[n_spin:]).sum() < 0.5, (
            f"box {word}: turned again after the spin: yaw steps {dyaw.round(2)}")
        final = after[i, -1, :2]
        assert np.linalg.norm(final - target) < 0.1, f"box {word}: ended at {final}, place at {target}"


def test_guide_turns_the_robot_once_around_before_leaving_the_centre():
    """Sec. 5.6: "letting the robot in the center of the place, turning the robot around;
    then guiding the robot to a box". With `guide_turn_around` the simulator's yaw turns a
    full circle in the guide's direction (clockwise for box one) at `guide_spin` before the
    robot leaves the centre, and the leg still ends at the box's place."""
    from soiam_jax import experiment
    config = experiment.Config().replace({"world.scene": "exp3_symbols", "explore.policy": "guide",
                                          "explore.guide_targets": ("one",), "explore.moves": 32,
                                          "explore.guide_leg_moves": 32, "explore.guide_turn_around": True,
                                          "explore.guide_spin": 0.2})
    world = experiment.load_world(config)
    seen = jax.jit(lambda k: experiment.rollout(world, config, k))(jax.random.key(3))
    poses, actions = np.asarray(seen.poses[0]), np.asarray(seen.actions[0])
    moved = np.linalg.norm(poses[:, :2] - poses[0, :2], axis=-1)
    leaves = int(np.argmax(moved > 0.01))  # first image away from the centre
    turn = -np.diff(np.unwrap(poses[:leaves, 2]))  # clockwise = negative yaw
    assert turn.sum() >= 2 * np.pi, turn.sum()
    assert (turn > -1e-3).all()  # one direction only
    assert np.all(np.abs(actions[:12]) == np.float32(0.2))  # spinning at guide_spin first
    assert np.linalg.norm(poses[-1, :2] - np.asarray(world.places["one"][:2])) < 0.05


def _wander_rule_holds(before, actions, after, steer):
    """Every wander move is a full-speed forward arc (one wheel at 1, the other at least
    1 - steer) unless the previous move was blocked in the simulator, then a spin (L = -R)."""
    moved = np.linalg.norm(after[:, :2] - before[:, :2], axis=-1)
    blocked = (actions.mean(-1) > 0.5) & (moved < 0.01)
    spin = np.concatenate([[False], blocked[:-1]])
    arcs = actions[~spin]
    assert np.allclose(arcs.max(-1), 1.0) and (arcs.min(-1) >= 1.0 - steer - 1e-6).all()
    turns = actions[spin]
    np.testing.assert_allclose(turns[:, 0], -turns[:, 1])
    assert (np.abs(turns[:, 0]) >= 0.5).all()
    return blocked


def test_wander_drives_ahead_turns_away_when_blocked_and_covers_the_arena():
    """The paper's walk "in a random direction" (Sec. 5.2, example action (1.00, 0.998)):
    `wander_action` drives ahead on gentle arcs and turns on the spot after a move that the
    simulator shows was blocked. Against the uniform random walk of the same length (its
    mean forward speed is 0), it gets much farther from the start: 4 seeds x 100 moves,
    poses only."""
    world = env.load_world("exp1_blocks", action_seconds=0.5)

    @jax.jit
    @jax.vmap
    def walks(key):
        def move(carry, k):
            s, blocked, u = carry
            pose, upose = env.pose(world, s), env.pose(world, u)
            action = policies.wander_action(k, blocked, 0.3)
            both = jax.tree.map(lambda a, b: jnp.stack([a, b]), s, u)  # one physics batch for the two robots
            moved = jax.vmap(env.step, in_axes=(None, 0, 0))(world, both,
                                                           jnp.stack([action, policies.random_action(k, upose)]))
            s, u = (jax.tree.map(lambda a, i=i: a[i], moved) for i in range(2))
            after = env.pose(world, s)
            return (s, policies.bumped(pose, after, action), u), (pose, action, after, env.pose(world, u))

        start = env.reset(world, key)
        return jax.lax.scan(move, (start, jnp.bool_(False), start), jax.random.split(key, 100))[1]

    before, actions, after, uniform = map(np.asarray, walks(jax.random.split(jax.random.key(5), 4)))
    blocked = [_wander_rule_holds(before[i], actions[i], after[i], 0.3) for i in range(4)]
    assert sum(b.sum() for b in blocked) > 0  # it met walls or blocks, and turned away
    assert max(b.mean() for b in blocked) < 0.3  # ... without getting stuck there
    reach = np.linalg.norm(after[..., :2] - before[:, :1, :2], axis=-1).max(-1)
    reach_uniform = np.linalg.norm(uniform[..., :2] - before[:, :1, :2], axis=-1).max(-1)
    assert reach.min() > 0.45 and reach.mean() > 2 * reach_uniform.mean(), (reach, reach_uniform)


def test_experiment_rollout_uses_the_configured_walk():
    """`explore.walk="wander"` explores with `wander_action` (checked on the rollout's own
    true poses); the default stays the uniform walk, whose actions are not the wander's
    full-speed arcs (both rollouts in one program)."""
    from soiam_jax import experiment
    assert experiment.Config().explore.walk == "uniform"
    default = experiment.Config().replace({"explore.moves": 24})
    config = default.replace({"explore.walk": "wander"})
    world = experiment.load_world(config)
    seen, uniform = jax.jit(lambda k: (experiment.rollout(world, config, k), experiment.rollout(world, default, k)))(
        jax.random.key(2))
    poses, actions = np.asarray(seen.poses[0]), np.asarray(seen.actions[0])
    _wander_rule_holds(poses[:-1], actions, poses[1:], config.explore.wander_steer)
    walked = np.asarray(uniform.actions)
    assert (walked.max(-1) < 0.999).any() and walked.mean() < 0.5 and np.abs(walked).max() <= 1


def test_a_docked_guide_starts_every_leg_at_the_spawn_and_odometry_follows_the_simulators_yaw():
    """With `guide_dock` every leg starts at the spawn site facing its heading; its first
    spin move is a random part of one (the legs' rings interleave) and its turn around ends
    back on the dock's heading. The recorded turns (`viewmap.leg_headings`) then give every
    view's yaw from the dock within 0.3 rad (the simulator's)."""
    from soiam_jax import experiment
    from soiam_jax.navigators import viewmap
    config = experiment.Config().replace({"world.scene": "exp2_phase2", "explore.policy": "guide",
                                          "explore.guide_targets": ("two", "one"), "explore.moves": 64,
                                          "explore.guide_leg_moves": 32, "explore.guide_turn_around": True,
                                          "explore.guide_spin": 0.2, "explore.guide_dock": True})
    world = experiment.load_world(config)
    seen = jax.jit(lambda k: experiment.rollout(world, config, k))(jax.random.key(5))
    poses, actions = np.asarray(seen.poses), np.asarray(seen.actions)
    spawn = np.asarray(world.spawns[0], np.float32)
    np.testing.assert_allclose(poses[:, 0], np.stack([spawn, spawn]), atol=1e-5)  # the dock, both legs
    assert np.all(np.abs(actions[:, 0, 0]) < 0.2) and actions[0, 0, 0] != actions[1, 0, 0]  # a random part of a spin
    yaw = np.unwrap(poses[..., 2], axis=1) - spawn[2]
    leaves = int(np.argmax(np.linalg.norm(poses[0, :, :2] - spawn[:2], axis=-1) > 0.01))  # leg 1 drives east at once
    assert abs(abs(yaw[0, leaves - 1]) - 2 * np.pi) < 0.15, yaw[0, leaves - 1]  # once around, back on the dock's heading
    reached = jnp.ones(66, bool).at[jnp.asarray([0, 33])].set(False)
    move_from = jnp.asarray(np.concatenate([np.arange(32), 33 + np.arange(32)]))
    heading = np.asarray(viewmap.leg_headings(move_from, jnp.asarray(actions.reshape(-1, 2)), reached))
    error = np.angle(np.exp(1j * (heading - yaw.reshape(-1))))
    assert np.abs(error).max() < 0.3, np.abs(error).max()
