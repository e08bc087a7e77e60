"""The repeat navigator's pieces on known data: the view map's edges and loop-closure links
against a hand-built exploration, its components, the goal views, and the on-the-spot turn
against the simulator's ground truth."""

import jax
import jax.numpy as jnp
import numpy as np

from soiam_jax.navigators import repeat, viewmap
from soiam_jax.world import env


def _two_legs(rng, shift=3):
    """Two legs of 5 views; leg 2 sees leg 1's places, turned by `shift` pixels."""
    scenes = rng.random((5, 24, 60), dtype=np.float32)
    leg1 = scenes[:, :, 10:50]
    leg2 = scenes[:, :, 10 + shift:50 + shift]
    strips = np.concatenate([leg1, leg2])
    move_from = np.array([0, 1, 2, 3, 5, 6, 7, 8])
    actions = rng.uniform(-1, 1, (8, 2)).astype(np.float32)
    return strips, move_from, actions


def test_view_map_has_the_recorded_moves_and_links_the_legs_where_they_match():
    strips, move_from, actions = _two_legs(np.random.default_rng(0))
    plain = viewmap.build(jnp.asarray(strips), jnp.asarray(move_from), jnp.asarray(actions))
    cost = np.asarray(plain.the_map.cost)
    want = np.full((10, 10), np.inf)
    want[move_from, move_from + 1] = 1.0
    np.testing.assert_array_equal(cost, want)
    np.testing.assert_array_equal(np.asarray(plain.the_map.action)[move_from, move_from + 1], actions)
    np.testing.assert_array_equal(np.asarray(viewmap.components(plain.the_map.cost)), [0] * 5 + [5] * 5)

    linked = viewmap.build(jnp.asarray(strips), jnp.asarray(move_from), jnp.asarray(actions), links=True)
    cost = np.asarray(linked.the_map.cost)
    for i in range(4):  # views with a successor that matches its twin's successor
        assert cost[i, i + 5] == cost[i + 5, i] == 1.0
        # view i + 5's window sits 3 px right in view i's strip: leg 2 is turned right
        assert int(linked.shift[i, i + 5]) == 3 and int(linked.shift[i + 5, i]) == -3
    off_twin = np.isfinite(cost) & ~np.isin(np.abs(np.subtract.outer(np.arange(10), np.arange(10))), (1, 5))
    assert not off_twin.any()
    np.testing.assert_array_equal(np.asarray(viewmap.components(linked.the_map.cost)), [0] * 10)


def test_reverse_edges_drive_every_recorded_move_back_with_opposite_wheel_speeds():
    """Every move that moved is an edge back by the negated action; one that stood still is a
    link both ways (no action, nearly free)."""
    strips, move_from, actions = _two_legs(np.random.default_rng(3))
    actions[2] = 0.0  # a move that stands still (the guide waiting) has no way back
    vm = viewmap.build(jnp.asarray(strips), jnp.asarray(move_from), jnp.asarray(actions), reverse=True,
                       reverse_cost=1.5)
    cost, action = np.asarray(vm.the_map.cost), np.asarray(vm.the_map.action)
    want = np.full((10, 10), np.inf)
    moving = np.any(actions != 0, axis=1)
    want[move_from[moving], move_from[moving] + 1] = 1.0
    want[move_from[moving] + 1, move_from[moving]] = 1.5
    want[2, 3] = want[3, 2] = np.float32(viewmap.STILL_COST)  # standing still joins two views of one pose, both ways
    np.testing.assert_array_equal(cost, want)
    np.testing.assert_array_equal(np.asarray(vm.the_map.support)[2, 3], 0)  # a link, not a move
    np.testing.assert_array_equal(action[move_from, move_from + 1], actions)
    np.testing.assert_array_equal(action[move_from[moving] + 1, move_from[moving]], -actions[moving])


def test_goal_views_are_the_nearest_or_none_when_off_the_map():
    strips, move_from, actions = _two_legs(np.random.default_rng(1))
    vm = viewmap.build(jnp.asarray(strips), jnp.asarray(move_from), jnp.asarray(actions))
    goal = np.asarray(repeat.goal_views(vm, jnp.asarray(strips[2, :, 8:32])))
    assert goal[2] and goal[7] and goal.sum() == 2  # the view itself and its twin on leg 2
    unseen = np.random.default_rng(9).random((24, 24), dtype=np.float32)
    assert not np.asarray(repeat.goal_views(vm, jnp.asarray(unseen))).any()
    assert not np.asarray(repeat.goal_views(vm, jnp.full((24, 24), jnp.nan))).any()


def test_turn_action_turns_the_robot_by_the_angle():
    """From rest at the symbols arena's centre, one move of `turn_action(a)` turns the robot
    by a (ground truth), within 3 % or 4 mrad, and hardly moves it."""
    world = env.load_world("exp3_symbols")

    @jax.jit
    def turned(angle):
        s = env.reset_at(world, jax.random.key(0), jnp.asarray([0.0, 0.0, 0.4]))
        after = env.step(world, s, repeat.turn_action(angle))
        return env.pose(world, after) - env.pose(world, s)

    for angle in (-0.3, -0.05, 0.02, 0.1, 0.35):
        delta = np.asarray(turned(jnp.float32(angle)))
        assert abs(delta[2] - angle) <= max(0.03 * abs(angle), 0.004), (angle, delta)
        assert np.hypot(delta[0], delta[1]) < 0.005


def test_link_turns_keep_only_links_whose_next_views_match_where_the_recorded_turns_say():
    """`link_turns`: leg 2 sees leg 1's places turned by 3 px. When both legs turn alike
    between views, the twins' next views match at the same shift: linked. When leg 2's
    moves turn 0.2 rad more, its next views would match 10 px further: no link."""
    strips, move_from, actions = _two_legs(np.random.default_rng(0))
    actions[4:] = actions[:4]  # leg 2 turns as leg 1 does
    same = viewmap.build(jnp.asarray(strips), jnp.asarray(move_from), jnp.asarray(actions), links=True,
                         link_turns=True)
    cost = np.asarray(same.the_map.cost)
    assert all(cost[i, i + 5] == cost[i + 5, i] == 1.0 for i in range(4))
    turned = actions.copy()
    turned[4:, 1] += 2 * 0.2 / viewmap.TURN_RAD_PER_UNIT  # (R - L) / 2 up by 0.2 / 2.361: 0.2 rad more a move
    other = viewmap.build(jnp.asarray(strips), jnp.asarray(move_from), jnp.asarray(turned), links=True,
                          link_turns=True)
    cost = np.asarray(other.the_map.cost)
    assert not any(np.isfinite(cost[i, i + 5]) or np.isfinite(cost[i + 5, i]) for i in range(4))


def test_link_offset_subtracts_the_turns_of_the_links_passed():
    """`link_offset`: the robot's heading against view 0 (from the image's shift), less view
    5's heading against view 0 (the link's shift), is its heading against view 5."""
    strips, move_from, actions = _two_legs(np.random.default_rng(0))
    vm = viewmap.build(jnp.asarray(strips), jnp.asarray(move_from), jnp.asarray(actions), links=True)
    plan = repeat.graph.Plan(nodes=jnp.asarray([0, 5, 6] + [-1] * 7, jnp.int32), num_nodes=jnp.int32(3),
                             actions=jnp.zeros((10, 2)), assoc_index=jnp.full(10, -1, jnp.int32),
                             reachable=jnp.bool_(True))
    image_shift = jnp.zeros(10, jnp.int32).at[0].set(-2)  # the image matches view 0 at -2 px
    got = float(repeat.link_offset(vm, plan, jnp.int32(1), image_shift))
    want = repeat.views.heading_offset(-2) - repeat.views.heading_offset(3)
    np.testing.assert_allclose(got, float(want), rtol=1e-6)
    np.testing.assert_allclose(float(repeat.link_offset(vm, plan, jnp.int32(0), image_shift)),
                               float(repeat.views.heading_offset(-2)), rtol=1e-6)
