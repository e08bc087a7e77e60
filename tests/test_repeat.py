"""The repeat navigator's pieces on known data: the view map's edges and loop-closure links
against a hand-built exploration, its components, the goal views, and the on-the-spot turn
against the simulator's ground truth."""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np

from soiam_jax import graph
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


def _spot_exploration():
    """Leg 1: turns on the spot (views 0-3), drives (4), turns (5), drives (6); leg 2 (7-8)
    turns. Returns (move_from, actions)."""
    move_from = np.array([0, 1, 2, 3, 4, 5, 7])
    actions = np.array([[-0.1, 0.1], [-0.1, 0.1], [-0.1, 0.1], [1.0, 1.0], [0.2, -0.2], [0.9, 1.0], [-0.3, 0.3]],
                       np.float32)
    return move_from, actions


def _spot_reference(move_from, actions, n):
    """Plain NumPy: the spot of every view (first view of its run of on-the-spot moves) and
    its heading there, summed from the recorded turns."""
    spot, heading = np.arange(n), np.zeros(n)
    for m, (left, right) in zip(move_from, actions):
        if abs(left + right) < 1e-3:
            spot[m + 1] = spot[m]
            heading[m + 1] = heading[m] + viewmap.TURN_RAD_PER_UNIT * (right - left) / 2
    return spot, heading


def test_spot_headings_and_home_against_a_numpy_reference():
    move_from, actions = _spot_exploration()
    reached = jnp.zeros(9, bool).at[move_from + 1].set(True)
    spot, heading = viewmap.spot_headings(jnp.asarray(move_from), jnp.asarray(actions), reached)
    want_spot, want_heading = _spot_reference(move_from, actions, 9)
    np.testing.assert_array_equal(np.asarray(spot), want_spot)
    np.testing.assert_allclose(np.asarray(heading), want_heading, atol=1e-6)
    strips = np.random.default_rng(0).random((9, 24, 40), dtype=np.float32)
    vm = viewmap.build(jnp.asarray(strips), jnp.asarray(move_from), jnp.asarray(actions))
    np.testing.assert_array_equal(np.asarray(vm.home), [1, 1, 1, 1, 0, 0, 0, 1, 1])  # where each leg began


def test_spots_join_every_two_views_of_a_spot_by_one_turn_of_their_heading_difference():
    move_from, actions = _spot_exploration()
    strips = np.random.default_rng(1).random((9, 24, 40), dtype=np.float32)
    vm = viewmap.build(jnp.asarray(strips), jnp.asarray(move_from), jnp.asarray(actions), spots=True)
    cost, action = np.asarray(vm.the_map.cost), np.asarray(vm.the_map.action)
    spot, heading = _spot_reference(move_from, actions, 9)
    for i in range(9):
        for j in range(9):
            recorded = any(m == i and m + 1 == j for m in move_from)
            if recorded:
                assert cost[i, j] == 1.0
            elif i != j and spot[i] == spot[j]:  # a turn on the spot: (-u, u) with u = angle / 2.361
                u = (heading[j] - heading[i]) / viewmap.TURN_RAD_PER_UNIT
                assert cost[i, j] == 1.0 and np.asarray(vm.the_map.support)[i, j] == 1
                np.testing.assert_allclose(action[i, j], [-u, u], atol=1e-6)
            else:
                assert not np.isfinite(cost[i, j]), (i, j)


def test_a_view_that_matches_its_spot_at_another_heading_is_ambiguous():
    """View 3 shows what view 0 shows, though the recorded turns put it 0.71 rad away: both
    are twins (a look-alike at another heading), the other views are not."""
    move_from, actions = _spot_exploration()
    strips = np.random.default_rng(2).random((9, 24, 40), dtype=np.float32)
    strips[3] = strips[0]
    vm = viewmap.build(jnp.asarray(strips), jnp.asarray(move_from), jnp.asarray(actions))
    np.testing.assert_array_equal(np.asarray(vm.ambiguous), [1, 0, 0, 1, 0, 0, 0, 0, 0])


def test_home_search_drives_back_to_where_the_leg_began_and_turns_there():
    """The goal (leg 2's last view) is on the map but no path reaches it from leg 1: with
    `home_search` the robot at view 5 takes the recorded move back to view 4, and at the
    leg's start it turns on the spot to look (the search turn); without it, it searches at
    once."""
    move_from, actions = _spot_exploration()
    strips = np.random.default_rng(3).random((9, 24, 40), dtype=np.float32)
    vm = viewmap.build(jnp.asarray(strips), jnp.asarray(move_from), jnp.asarray(actions), reverse=True)
    goal = jnp.zeros(9, bool).at[8].set(True)
    search = np.asarray(repeat.turn_action(jnp.float32(0.48)))
    for home_search, at, want in ((True, 5, -actions[4]), (True, 0, search), (False, 5, search)):
        nav = repeat.RepeatNavigator(view_map=vm, goal=goal, max_moves=10, home_search=home_search,
                                     min_correction=float("inf"))
        _, decision = nav.decide(nav.init(jax.random.key(0)), jnp.asarray(strips[at]))
        np.testing.assert_allclose(np.asarray(decision.action), want, atol=1e-6)


def test_sure_arrival_does_not_arrive_while_a_look_alike_outside_the_goal_explains_the_image():
    """Views 2 and 6 look alike; the goal is view 6. Without tracking, the image of either
    could be the robot at the goal: the default arrives at once, `sure_arrival` first acts
    from view 2 (its recorded move to view 3)."""
    move_from, actions = _spot_exploration()
    strips = np.random.default_rng(4).random((9, 24, 40), dtype=np.float32)
    strips[6] = strips[2]
    vm = viewmap.build(jnp.asarray(strips), jnp.asarray(move_from), jnp.asarray(actions), reverse=True)
    goal = jnp.zeros(9, bool).at[6].set(True)
    for sure, outcome, want in ((False, repeat.REACHED, np.zeros(2)), (True, repeat.RUNNING, actions[2])):
        nav = repeat.RepeatNavigator(view_map=vm, goal=goal, max_moves=10, sure_arrival=sure,
                                     min_correction=float("inf"))
        carry, decision = nav.decide(nav.init(jax.random.key(0)), jnp.asarray(strips[2]))
        assert int(carry.outcome) == outcome
        np.testing.assert_allclose(np.asarray(decision.action), want, atol=1e-6)


def test_sequence_keeps_to_the_look_alike_one_move_from_where_the_robot_was():
    """Views 1 and 6 look alike. A robot last placed at view 0 (say, before a move it lost
    track of) that sees them takes both as candidates by default; with `sequence` only view
    1, one recorded move from view 0. With no candidate one edge away it takes them all."""
    move_from, actions = _spot_exploration()
    strips = np.random.default_rng(5).random((9, 24, 40), dtype=np.float32)
    strips[6] = strips[1]
    vm = viewmap.build(jnp.asarray(strips), jnp.asarray(move_from), jnp.asarray(actions))
    goal = jnp.zeros(9, bool).at[8].set(True)
    for sequence, last_at, want in ((False, 0, {1, 6}), (True, 0, {1, 6} & {0, 1}), (True, 8, {1, 6})):
        nav = repeat.RepeatNavigator(view_map=vm, goal=goal, max_moves=10, sequence=sequence)
        carry = nav.init(jax.random.key(0))
        carry = dataclasses.replace(carry, candidates=jnp.arange(9) == last_at)
        carry, _ = nav.decide(carry, jnp.asarray(strips[1]))
        assert set(np.flatnonzero(np.asarray(carry.candidates))) == want, (sequence, last_at)


def test_leg_headings_sum_each_legs_recorded_turns_against_a_numpy_reference():
    """Every view's heading from its leg's first view: the turns of the moves before it in
    its leg (on the spot or while driving), leg 2 starting again at zero."""
    move_from, actions = _spot_exploration()
    reached = jnp.zeros(9, bool).at[move_from + 1].set(True)
    got = np.asarray(viewmap.leg_headings(jnp.asarray(move_from), jnp.asarray(actions), reached))
    want = np.zeros(9)
    for m, (left, right) in zip(move_from, actions):
        want[m + 1] = want[m] + viewmap.TURN_RAD_PER_UNIT * (right - left) / 2
    np.testing.assert_allclose(got, want, atol=1e-6)
    assert want[7] == 0.0 and want[8] != 0.0  # leg 2 starts its own frame


def test_a_dock_joins_the_legs_first_spots_by_turns_never_by_free_links():
    """Docked, leg 2's views at the dock (7, 8) join leg 1's (0-3) by one turn of their
    heading difference where it is within SPIN_MAX, and no link between the legs is free,
    even between identical views."""
    move_from, actions = _spot_exploration()
    strips = np.random.default_rng(6).random((9, 24, 40), dtype=np.float32)
    strips[7] = strips[0]  # the same view of the dock
    reached = jnp.zeros(9, bool).at[move_from + 1].set(True)
    heading = np.asarray(viewmap.leg_headings(jnp.asarray(move_from), jnp.asarray(actions), reached))
    apart = viewmap.build(jnp.asarray(strips), jnp.asarray(move_from), jnp.asarray(actions), spots=True)
    docked = viewmap.build(jnp.asarray(strips), jnp.asarray(move_from), jnp.asarray(actions), spots=True, docked=True)
    assert not np.isfinite(np.asarray(apart.the_map.cost)[:4, 7:]).any()
    cost, action = np.asarray(docked.the_map.cost), np.asarray(docked.the_map.action)
    for i in range(4):
        for j in (7, 8):
            turn = heading[j] - heading[i]
            if abs(turn) <= viewmap.SPIN_MAX:
                assert cost[i, j] == 1.0 and cost[j, i] == 1.0, (i, j)
                np.testing.assert_allclose(action[i, j], np.array([-1, 1]) * turn / viewmap.TURN_RAD_PER_UNIT, atol=1e-6)
            else:
                assert not np.isfinite(cost[i, j]), (i, j)


def _gate_navigator(**options):
    """Views 0 and 8 look alike: view 0 faces the dock's heading, view 8 0.71 rad from it (leg
    2's recorded turn); a docked map puts both in one frame."""
    move_from, actions = _spot_exploration()
    strips = np.random.default_rng(7).random((9, 24, 40), dtype=np.float32)
    strips[8] = strips[0]
    vm = viewmap.build(jnp.asarray(strips), jnp.asarray(move_from), jnp.asarray(actions), reverse=True, docked=True)
    goal = jnp.zeros(9, bool).at[6].set(True)
    return vm, strips, repeat.RepeatNavigator(view_map=vm, goal=goal, max_moves=10, **options)


def test_the_heading_gate_keeps_the_look_alike_that_faces_the_dead_reckoned_heading():
    vm, strips, nav = _gate_navigator(heading_gate=0.3)
    facing = np.asarray(vm.heading)
    assert abs(facing[8] - facing[0]) > 0.6
    for robot_heading, want in ((facing[0], {0}), (facing[8], {8}), (np.nan, {0, 8})):
        carry = nav.init(jax.random.key(0))
        carry = dataclasses.replace(carry, heading=jnp.float32(robot_heading))
        carry, _ = nav.decide(carry, jnp.asarray(strips[0]))
        assert set(np.flatnonzero(np.asarray(carry.candidates))) == want, robot_heading


def test_a_start_believed_at_the_goal_backs_off_before_it_can_arrive():
    """The robot sees the goal view 6: by default it arrives at once; with `confirm_start` it
    drives view 6's recorded move backwards (to view 5) and is still running."""
    move_from, actions = _spot_exploration()
    strips = np.random.default_rng(8).random((9, 24, 40), dtype=np.float32)
    vm = viewmap.build(jnp.asarray(strips), jnp.asarray(move_from), jnp.asarray(actions), reverse=True)
    goal = jnp.zeros(9, bool).at[6].set(True)
    for confirm, outcome, want in ((False, repeat.REACHED, np.zeros(2)), (True, repeat.RUNNING, -actions[5])):
        nav = repeat.RepeatNavigator(view_map=vm, goal=goal, max_moves=10, confirm_start=confirm,
                                     min_correction=float("inf"))
        carry, decision = nav.decide(nav.init(jax.random.key(0)), jnp.asarray(strips[6]))
        assert int(carry.outcome) == outcome
        np.testing.assert_allclose(np.asarray(decision.action), want, atol=1e-6)


def test_arrive_tracked_accepts_another_goal_view_after_a_move_the_plan_expected_in_the_goal():
    """Goal views 5 and 6. The robot's move was expected to show view 5 and it sees view 6:
    it arrives (the plan led into the goal). Expecting view 3 instead, the same image is a
    jump onto the goal: it looks around (a search turn), not arrives."""
    move_from, actions = _spot_exploration()
    strips = np.random.default_rng(8).random((9, 24, 40), dtype=np.float32)
    vm = viewmap.build(jnp.asarray(strips), jnp.asarray(move_from), jnp.asarray(actions))
    goal = jnp.zeros(9, bool).at[5].set(True).at[6].set(True)
    nav = repeat.RepeatNavigator(view_map=vm, goal=goal, max_moves=10, arrive_tracked=True, min_correction=float("inf"))
    start = nav.init(jax.random.key(0))
    for expected, outcome in ((5, repeat.REACHED), (3, repeat.RUNNING)):
        carry = dataclasses.replace(start, expected=jnp.int32(expected), acted_at=jnp.int32(expected - 1),
                                    moves=jnp.int32(1))
        carry, decision = nav.decide(carry, jnp.asarray(strips[6]))
        assert int(carry.outcome) == outcome, expected
    np.testing.assert_allclose(np.asarray(decision.action), np.asarray(repeat.turn_action(jnp.float32(nav.search_turn))),
                               atol=1e-6)


def test_goal_sweep_turns_about_the_spot_until_it_sees_the_goal_view():
    """The move was expected to show the goal view 6 and the image is view 2's. With
    `goal_sweep` the robot turns to +a, then -a of where it stood (turns +a, -2a), still
    expecting view 6, and arrives when it sees it; without, it re-localizes at view 2 and
    replays view 2's recorded move."""
    move_from, actions = _spot_exploration()
    strips = np.random.default_rng(9).random((9, 24, 40), dtype=np.float32)
    vm = viewmap.build(jnp.asarray(strips), jnp.asarray(move_from), jnp.asarray(actions))
    goal = jnp.zeros(9, bool).at[6].set(True)
    a = repeat.SWEEP_RAD
    plain = repeat.RepeatNavigator(view_map=vm, goal=goal, max_moves=10, min_correction=float("inf"))
    start = dataclasses.replace(plain.init(jax.random.key(0)), expected=jnp.int32(6), acted_at=jnp.int32(5),
                                moves=jnp.int32(1))
    _, decision = plain.decide(start, jnp.asarray(strips[2]))
    np.testing.assert_allclose(np.asarray(decision.action), actions[2], atol=1e-6)
    nav = dataclasses.replace(plain, goal_sweep=4)
    carry = start
    for k, turn in ((1, a), (2, -2 * a)):
        carry, decision = nav.decide(carry, jnp.asarray(strips[2]))
        np.testing.assert_allclose(np.asarray(decision.action), np.asarray(repeat.turn_action(jnp.float32(turn))),
                                   atol=1e-6)
        assert (int(carry.swept), int(carry.expected), int(carry.outcome)) == (k, 6, repeat.RUNNING)
    carry, _ = nav.decide(carry, jnp.asarray(strips[6]))
    assert int(carry.outcome) == repeat.REACHED


def test_goal_spot_is_the_views_that_recorded_turns_on_the_spot_lead_to_the_goal_from():
    """On the hand-built exploration (turns 0-1-2-3, drive, turn 4-5, drive, leg 2 turns
    7-8): a goal's spot holds the views its recorded turns on the spot lead from, not
    those a drive leads from."""
    move_from, actions = _spot_exploration()
    strips = np.random.default_rng(10).random((9, 24, 40), dtype=np.float32)
    vm = viewmap.build(jnp.asarray(strips), jnp.asarray(move_from), jnp.asarray(actions))
    for goal, want in ((3, {0, 1, 2, 3}), (5, {4, 5}), (6, {6}), (8, {7, 8})):
        spot = repeat.goal_spot(vm, jnp.arange(9) == goal)
        assert set(np.flatnonzero(np.asarray(spot))) == want, goal


def test_leg_end_spots_facing_keep_the_views_facing_the_way_the_leg_ended():
    """On the hand-built exploration leg 1 ends at view 6 (alone on its spot) and leg 2 at
    view 8, turned from view 7 by 0.3 units: within less than that turn only the last views
    face the way their legs ended; within more, view 7 too."""
    move_from, actions = _spot_exploration()
    turn = viewmap.TURN_RAD_PER_UNIT * 0.3
    for tolerance, want in ((0.5 * turn, {6, 8}), (1.5 * turn, {6, 7, 8})):
        facing = viewmap.leg_end_spots(jnp.asarray(move_from), jnp.asarray(actions), 9, tolerance)
        assert set(np.flatnonzero(np.asarray(facing))) == want, tolerance
    ends = viewmap.leg_end_spots(jnp.asarray(move_from), jnp.asarray(actions), 9)
    assert set(np.flatnonzero(np.asarray(ends))) == {6, 7, 8}


def test_arrive_entered_arrives_only_on_a_goal_spot_entered_by_an_expected_move():
    """Goal view 5, its spot {4, 5} (a turn on the spot). Driving from view 3 as planned into
    view 4, then turning to view 5: arrival. Jumping into the spot instead (expecting view 2,
    seeing view 4), then turning to view 5 as planned: a look-alike spot may look like this,
    so with `arrive_entered` the robot looks around (a search turn) instead of arriving;
    without it, it arrives."""
    move_from, actions = _spot_exploration()
    strips = np.random.default_rng(11).random((9, 24, 40), dtype=np.float32)
    vm = viewmap.build(jnp.asarray(strips), jnp.asarray(move_from), jnp.asarray(actions))
    goal = jnp.zeros(9, bool).at[5].set(True)
    for entered_rule, (acted_at, expected), outcome in ((True, (3, 4), repeat.REACHED), (True, (1, 2), repeat.RUNNING),
                                                        (False, (1, 2), repeat.REACHED)):
        nav = repeat.RepeatNavigator(view_map=vm, goal=goal, max_moves=10, arrive_entered=entered_rule,
                                     min_correction=float("inf"))
        carry = dataclasses.replace(nav.init(jax.random.key(0)), expected=jnp.int32(expected),
                                    acted_at=jnp.int32(acted_at), moves=jnp.int32(3))
        carry, decision = nav.decide(carry, jnp.asarray(strips[4]))  # on the spot: turn to view 5
        np.testing.assert_allclose(np.asarray(decision.action), actions[4], atol=1e-6)
        assert (int(carry.expected), bool(carry.entered)) == (5, entered_rule and acted_at == 3)
        carry, decision = nav.decide(carry, jnp.asarray(strips[5]))
        assert int(carry.outcome) == outcome, (entered_rule, acted_at)
        search = repeat.turn_action(jnp.float32(nav.search_turn)) if outcome == repeat.RUNNING else jnp.zeros(2)
        np.testing.assert_allclose(np.asarray(decision.action), np.asarray(search), atol=1e-6)


def test_with_a_belief_a_spot_is_entered_one_recorded_move_early_and_a_turn_does_not_leave_it():
    """Goal view 5, its spot {4, 5}. A drive that slips ends a view further than recorded: the
    robot expected view 3 (the move before the spot) and its image after a correction turn
    is view 4's. With a belief that takes the spot it has entered, and it arrives on turning
    to view 5. Expecting view 1 (two moves before the spot), the same image is a jump, and
    it looks around. Once entered, a look-around turn keeps it entered wherever the belief
    went; a drive does not."""
    from soiam_jax.navigators import belief

    move_from, actions = _spot_exploration()
    strips = np.random.default_rng(11).random((9, 24, 40), dtype=np.float32)
    vm = viewmap.build(jnp.asarray(strips), jnp.asarray(move_from), jnp.asarray(actions))
    goal = jnp.zeros(9, bool).at[5].set(True)
    nav = repeat.RepeatNavigator(view_map=vm, goal=goal, max_moves=10, arrive_entered=True,
                                 belief=belief.BeliefModel(), min_correction=float("inf"))
    turn = jnp.asarray([-0.05, 0.05])
    for expected, outcome in ((3, repeat.REACHED), (1, repeat.RUNNING)):
        carry = dataclasses.replace(nav.init(jax.random.key(0)), expected=jnp.int32(expected),
                                    acted_at=jnp.int32(expected), moves=jnp.int32(3), action=turn)
        carry, decision = nav.decide(carry, jnp.asarray(strips[4]))
        np.testing.assert_allclose(np.asarray(decision.action), actions[4], atol=1e-6)
        assert bool(carry.entered) == (expected == 3)
        carry, _ = nav.decide(carry, jnp.asarray(strips[5]))
        assert int(carry.outcome) == outcome, expected
    for last, kept in ((turn, True), (jnp.asarray([1.0, 1.0]), False)):
        carry = dataclasses.replace(nav.init(jax.random.key(0)), entered=jnp.bool_(True), moves=jnp.int32(3),
                                    action=last, belief=jnp.zeros(9).at[4].set(1.0))
        carry, _ = nav.decide(carry, jnp.asarray(strips[0]))  # the belief leaves the spot for view 0
        assert bool(carry.entered) == kept


def test_recorded_leg_moves_and_the_task_budget_against_a_numpy_reference():
    """Legs of 5 moves whose guide stood still after its place: the longest leg's record ends
    at its last move that drove or turned. A task's budget is a quarter more than that leg
    with a tenth and 2 to spare, at most the scan's moves; without `moves_fit`, the scan's."""
    from soiam_jax.navigators import base

    rng = np.random.default_rng(12)
    legs, moves = 3, 5
    last_moving = np.array([2, 5, 4])  # moves each leg made before the guide stopped it
    actions = rng.uniform(-1, 1, (legs, moves, 2)).astype(np.float32)
    actions[np.arange(moves)[None, :] >= last_moving[:, None]] = 0.0
    move_from = (np.arange(legs)[:, None] * (moves + 1) + np.arange(moves)[None, :]).reshape(-1)
    got = base.recorded_leg_moves(jnp.asarray(move_from), jnp.asarray(actions.reshape(-1, 2)), legs * (moves + 1))
    assert int(got) == last_moving.max()
    vm = viewmap.build(jnp.asarray(rng.random((legs * (moves + 1), 24, 40), dtype=np.float32)), jnp.asarray(move_from),
                       jnp.asarray(actions.reshape(-1, 2)))
    assert int(vm.leg_moves) == last_moving.max()
    cases = ((5, 40, int(np.ceil(1.25 * (np.ceil(1.1 * 5) + 2)))), (30, 40, 40), (30, 47, 44),
             (30, 90, 44))  # the cap (the protocol's, from the arena) decides nothing below it
    for leg, limit, want in cases:
        assert int(base.task_budget(limit, True, jnp.int32(leg))) == want, (leg, limit)
    assert int(base.task_budget(40, False, jnp.int32(5))) == 40


def test_approach_replays_the_last_drive_and_turns_unseen_after_drives_met_in_a_row():
    """Goal view 6, reached from view 4 by a turn (to 5) and a drive. A robot whose last two
    recorded drives (the second from 3 to 4) showed the views they should has one drive left:
    with `approach=2` it replays the turn and the drive while its camera shows nothing it
    knows (view 7's image, of the other leg), and arrives. After one such drive only, or
    without `approach`, it re-localizes at view 7 instead, from where no recorded move leads
    to the goal."""
    move_from, actions = _spot_exploration()
    strips = np.random.default_rng(13).random((9, 24, 40), dtype=np.float32)
    vm = viewmap.build(jnp.asarray(strips), jnp.asarray(move_from), jnp.asarray(actions))
    goal = jnp.zeros(9, bool).at[6].set(True)
    assert int(repeat.drives_left(vm, graph.plan_multi(vm.the_map, jnp.arange(9) == 4, goal), jnp.int32(0))) == 1
    assert int(repeat.drives_left(vm, graph.plan_multi(vm.the_map, jnp.arange(9) == 2, goal), jnp.int32(0))) == 2
    for approach, streak, arrives in ((2, 1, True), (2, 0, False), (0, 1, False)):
        nav = repeat.RepeatNavigator(view_map=vm, goal=goal, max_moves=10, approach=approach, arrive_tracked=True,
                                     arrive_entered=True, min_correction=float("inf"))
        carry = dataclasses.replace(nav.init(jax.random.key(0)), expected=jnp.int32(4), acted_at=jnp.int32(3),
                                    moves=jnp.int32(3), streak=jnp.int32(streak))
        carry, decision = nav.decide(carry, jnp.asarray(strips[4]))  # the drive showed view 4: turn to view 5
        np.testing.assert_allclose(np.asarray(decision.action), actions[4], atol=1e-6)
        counted = streak + 1 if approach else streak  # drives are counted only for the replay
        assert (int(carry.streak), bool(carry.approaching)) == (counted, arrives), (approach, streak)
        carry, decision = nav.decide(carry, jnp.asarray(strips[7]))  # view 5 not recognised
        if arrives:
            np.testing.assert_allclose(np.asarray(decision.action), actions[5], atol=1e-6)
            assert int(carry.expected) == 6
        carry, _ = nav.decide(carry, jnp.asarray(strips[7]))  # nor view 6
        assert (int(carry.outcome) == repeat.REACHED) == arrives, (approach, streak)


def _spin_views(coeffs, start_heading, turns=13, step=0.48):
    """A spin on the spot: the strips [turns + 1, 24, 40] an eye sees turning by `step` rad a
    move from `start_heading`, in a room whose panorama is a smooth periodic signal of the
    bearing (`coeffs` [24, K, 2]: each row's cosine and sine weights)."""
    k = np.arange(1, coeffs.shape[1] + 1)
    cols = (40 / 2 - 0.5 - np.arange(40)) * viewmap.views.RAD_PER_PX  # bearing of each column off the axis
    headings = start_heading + step * np.arange(turns + 1)
    bearing = headings[:, None] + cols[None, :]  # [views, 40]
    phase = k[None, None, :] * bearing[:, :, None]
    rows = np.einsum("vck,rk->vrc", np.cos(phase), coeffs[..., 0]) + np.einsum("vck,rk->vrc", np.sin(phase), coeffs[..., 1])
    return rows.astype(np.float32)


def test_legs_that_start_at_one_place_facing_anywhere_join_at_the_heading_their_images_align():
    """Three legs turn once round on the spot: leg 1 where leg 0 did, started 1.0 rad further
    left; leg 2 in another room. With `join_starts`, leg 1's spin joins leg 0's by turns of
    the true heading difference; leg 2 aligns with nothing and stays apart."""
    rng = np.random.default_rng(3)
    room, other = rng.normal(size=(24, 12, 2)), rng.normal(size=(24, 12, 2))
    step, turns = 0.48, 13
    strips = np.concatenate([_spin_views(room, 0.0), _spin_views(room, 1.0), _spin_views(other, 0.3)])
    move_from = np.concatenate([np.arange(turns) + leg * (turns + 1) for leg in range(3)])
    u = step / viewmap.TURN_RAD_PER_UNIT
    actions = np.tile(np.array([[-u, u]], np.float32), (len(move_from), 1))
    vm = viewmap.build(jnp.asarray(strips), jnp.asarray(move_from), jnp.asarray(actions), spots=True,
                       join_starts=True)
    apart = viewmap.build(jnp.asarray(strips), jnp.asarray(move_from), jnp.asarray(actions), spots=True)
    leg = np.repeat(np.arange(3), turns + 1)
    true_heading = np.concatenate([step * np.arange(turns + 1), 1.0 + step * np.arange(turns + 1),
                                   0.3 + step * np.arange(turns + 1)])
    cost, action = np.asarray(vm.the_map.cost), np.asarray(vm.the_map.action)
    assert not np.isfinite(np.asarray(apart.the_map.cost)[leg == 0][:, leg == 1]).any()
    for i in np.where(leg == 0)[0]:
        assert np.isfinite(cost[i, leg == 1]).any(), i  # every view of leg 0 meets leg 1's within SPIN_MAX
        for j in np.where(leg == 1)[0]:
            turn = np.angle(np.exp(1j * (true_heading[j] - true_heading[i])))
            if np.isfinite(cost[i, j]):
                got = viewmap.action_turn(jnp.asarray(action[i, j]))
                assert abs(float(got) - turn) < 0.05, (i, j, float(got), turn)
    assert not np.isfinite(cost[leg == 2][:, leg != 2]).any() and not np.isfinite(cost[leg != 2][:, leg == 2]).any()


def test_the_turns_between_legs_start_spins_are_taken_only_before_the_first_drive():
    """Two legs turn once round at one place (leg 1 started 1.0 rad further left), then each
    drives to its own place. A robot at leg 0's start view 3 plans to leg 1's place across
    the start spins' join; one that has driven already (`departed`) has no path there: a
    robot lost elsewhere that believes it is at the start is not kept turning on it."""
    rng = np.random.default_rng(4)
    room = rng.normal(size=(24, 12, 2))
    step, turns = 0.48, 13
    places = rng.normal(size=(2, 24, 40)).astype(np.float32)
    strips = np.concatenate([_spin_views(room, 0.0), places[:1], _spin_views(room, 1.0), places[1:]])
    n = strips.shape[0]
    per_leg = turns + 2
    move_from = np.concatenate([np.arange(turns + 1) + leg * per_leg for leg in range(2)])
    u = step / viewmap.TURN_RAD_PER_UNIT
    actions = np.tile(np.array([[-u, u]], np.float32), (len(move_from), 1))
    actions[[turns, 2 * turns + 1]] = [1.0, 1.0]  # each leg's last move drives to its place
    vm = viewmap.build(jnp.asarray(strips), jnp.asarray(move_from), jnp.asarray(actions), spots=True,
                       join_starts=True)
    goal = jnp.zeros(n, bool).at[n - 1].set(True)
    nav = repeat.RepeatNavigator(view_map=vm, goal=goal, max_moves=20)
    for departed, reachable in ((False, True), (True, False)):
        carry = dataclasses.replace(nav.init(jax.random.key(0)), departed=jnp.bool_(departed))
        carry, decision = nav.decide(carry, jnp.asarray(strips[3]))
        plan = carry.first_plan
        assert bool(plan.reachable) == reachable, departed
        if reachable:  # from view 3 across the join into leg 1, and down its drive
            nodes = np.asarray(plan.nodes)[:int(plan.num_nodes)]
            assert nodes[0] == 3 and nodes[-1] == n - 1 and (nodes[1:-1] >= per_leg).all()
            assert not bool(repeat.is_drive(decision.action)) and not bool(carry.departed)  # a turn departs nowhere
    to_place_0 = repeat.RepeatNavigator(view_map=vm, goal=jnp.zeros(n, bool).at[turns + 1].set(True), max_moves=20)
    carry = to_place_0.init(jax.random.key(0))
    carry, decision = to_place_0.decide(carry, jnp.asarray(strips[turns]))  # its recorded move drives there
    assert bool(repeat.is_drive(decision.action)) and bool(carry.departed)


def test_verify_arrival_checks_a_doubtful_arrival_from_another_view_of_the_goals_spot():
    """Goal view 5, its spot {4, 5} (the recorded turn 4 -> 5, 0.47 rad). An image that is view
    5 itself is no doubt: arrival at once. An image that matches view 5 only roughly (a blend
    with view 8) first turns the robot by the recorded turn back to view 4: if view 4 is then
    seen, the robot turns back to view 5 and arrives; if it sees something else (a look-alike
    place), it does not arrive."""
    move_from, actions = _spot_exploration()
    strips = np.random.default_rng(11).random((9, 24, 40), dtype=np.float32)
    vm = viewmap.build(jnp.asarray(strips), jnp.asarray(move_from), jnp.asarray(actions), spots=True)
    goal = jnp.zeros(9, bool).at[5].set(True)
    nav = repeat.RepeatNavigator(view_map=vm, goal=goal, max_moves=10, verify_arrival=0.2,
                                 min_correction=float("inf"))
    rough = 0.7 * strips[5] + 0.3 * strips[8]
    d = np.asarray(repeat.goal_distances(vm, jnp.asarray(rough[:, 8:32]), blur=0.0)) / float(vm.scale)
    assert np.argmin(d) == 5 and d[5] > 0.2, d  # the nearest view is the goal's, but not closely
    start = dataclasses.replace(nav.init(jax.random.key(0)), expected=jnp.int32(5), acted_at=jnp.int32(4),
                                moves=jnp.int32(3))
    carry, _ = nav.decide(start, jnp.asarray(strips[5]))
    assert int(carry.outcome) == repeat.REACHED
    carry, decision = nav.decide(start, jnp.asarray(rough))
    assert (int(carry.outcome), int(carry.expected), int(carry.verified)) == (repeat.RUNNING, 4, 1)
    np.testing.assert_allclose(np.asarray(decision.action), np.asarray(vm.the_map.action[5, 4]), atol=1e-6)
    assert abs(float(viewmap.action_turn(decision.action)) - 0.472) < 0.01
    seen, decision = nav.decide(carry, jnp.asarray(strips[4]))  # the check view is there
    assert (int(seen.outcome), int(seen.verified), int(seen.expected)) == (repeat.RUNNING, 2, 5)
    np.testing.assert_allclose(np.asarray(decision.action), actions[4], atol=1e-6)  # the recorded turn back
    seen, _ = nav.decide(seen, jnp.asarray(rough))
    assert int(seen.outcome) == repeat.REACHED
    elsewhere, _ = nav.decide(carry, jnp.asarray(strips[0]))  # something else: no arrival on the next rough image
    assert int(elsewhere.verified) == 0
    elsewhere, _ = nav.decide(elsewhere, jnp.asarray(rough))
    assert int(elsewhere.outcome) == repeat.RUNNING


def test_verify_once_does_not_check_again_where_a_check_failed_before_a_drive():
    """The check of `test_verify_arrival_...` fails (the check view is not seen). By default
    the next rough image of the goal is checked again, the same turn to the same view; with
    `verify_once` it is not: the robot has looked once from this spot, and arrives."""
    move_from, actions = _spot_exploration()
    strips = np.random.default_rng(11).random((9, 24, 40), dtype=np.float32)
    vm = viewmap.build(jnp.asarray(strips), jnp.asarray(move_from), jnp.asarray(actions), spots=True)
    goal = jnp.zeros(9, bool).at[5].set(True)
    rough = jnp.asarray(0.7 * strips[5] + 0.3 * strips[8])
    for once, checks_again in ((False, True), (True, False)):
        nav = repeat.RepeatNavigator(view_map=vm, goal=goal, max_moves=10, verify_arrival=0.2,
                                     min_correction=float("inf"), verify_once=once)
        start = dataclasses.replace(nav.init(jax.random.key(0)), expected=jnp.int32(5), acted_at=jnp.int32(4),
                                    moves=jnp.int32(3))
        checking, _ = nav.decide(start, rough)
        assert int(checking.verified) == 1
        failed, decision = nav.decide(checking, jnp.asarray(strips[0]))  # something else at the check view
        assert int(failed.verified) == (3 if once else 0) and int(failed.outcome) == repeat.RUNNING
        assert not bool(repeat.is_drive(decision.action))
        again, decision = nav.decide(failed, rough)
        if checks_again:
            assert (int(again.outcome), int(again.verified), int(again.expected)) == (repeat.RUNNING, 1, 4)
        else:
            assert int(again.outcome) == repeat.REACHED
