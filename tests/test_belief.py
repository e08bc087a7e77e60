"""The belief filter over views (`navigators.belief`) against a plain NumPy reference, and
the repeat navigator with it on a hand-built exploration with a look-alike."""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from soiam_jax import views
from soiam_jax.navigators import belief, repeat, viewmap


def _exploration():
    """Leg 1: turns on the spot (views 0-3), drives (4), turns (5), drives (6); leg 2 (7-8)
    turns; view 8 stood still after 7 (a link)."""
    move_from = np.array([0, 1, 2, 3, 4, 5, 7])
    actions = np.array([[-0.1, 0.1], [-0.1, 0.1], [-0.1, 0.1], [1.0, 1.0], [0.2, -0.2], [0.9, 1.0], [0.0, 0.0]],
                       np.float32)
    return move_from, actions


def _reference_predict(model, cost, driven, recorded, prior, action):
    """Plain NumPy, loop by loop: share over links (each view the largest share of a view
    linked to it, twice), then follow every recorded move by its resemblance (a row's
    weights summing to at most 1), plus staying put."""
    n = len(prior)

    def resemble(b):
        fwd = (b[0] + b[1]) / 2 - (action[0] + action[1]) / 2
        turn = viewmap.TURN_RAD_PER_UNIT * ((b[1] - b[0]) - (action[1] - action[0])) / 2
        turn = (turn + np.pi) % (2 * np.pi) - np.pi
        return np.exp(-0.5 * ((fwd / model.drive_sigma) ** 2 + (turn / model.turn_sigma) ** 2))

    spread = prior.copy()
    for _ in range(2):
        new = spread.copy()
        for i in range(n):
            for j in range(n):
                if i != j and np.isfinite(cost[i, j]) and not driven[i, j]:
                    new[j] = max(new[j], spread[i])
        spread = new
    out = (resemble(np.zeros(2)) + model.unmodelled) * spread
    for i in range(n):
        w = np.array([resemble(recorded[i, j]) if driven[i, j] else 0.0 for j in range(n)])
        w = w / max(1.0, w.sum())
        out = out + spread[i] * w
    return out


def test_predict_and_observe_against_a_numpy_reference():
    move_from, actions = _exploration()
    strips = np.random.default_rng(0).random((9, 24, 40), dtype=np.float32)
    vm = viewmap.build(jnp.asarray(strips), jnp.asarray(move_from), jnp.asarray(actions), reverse=True)
    model = belief.BeliefModel()
    rng = np.random.default_rng(1)
    cost, driven = np.asarray(vm.the_map.cost), np.asarray(vm.the_map.assoc_index) >= 0
    recorded = np.asarray(vm.the_map.action)
    for action in (actions[3], actions[4], np.array([0.05, -0.05], np.float32), rng.uniform(-1, 1, 2)):
        prior = rng.random(9).astype(np.float32)
        got = np.asarray(belief.predict(model, vm, jnp.asarray(prior), jnp.asarray(action, jnp.float32)))
        np.testing.assert_allclose(got, _reference_predict(model, cost, driven, recorded, prior, action),
                                   rtol=1e-5, atol=1e-6)
    distance = rng.uniform(0.5, 3.0, 9).astype(np.float32)
    prior = rng.random(9).astype(np.float32)
    got = np.asarray(belief.observe(model, jnp.asarray(prior), jnp.asarray(distance), jnp.float32(2.0)))
    mixed = (1 - model.floor) * prior / prior.sum() + model.floor / 9
    want = mixed * np.exp(-(distance - distance.min()) / (model.temperature * 2.0))
    np.testing.assert_allclose(got, want / want.sum(), rtol=1e-5)
    robust = belief.BeliefModel(random=0.1)  # the uniform part of the likelihood
    got = np.asarray(belief.observe(robust, jnp.asarray(prior), jnp.asarray(distance), jnp.float32(2.0)))
    want = mixed * (np.exp(-(distance - distance.min()) / (robust.temperature * 2.0)) + 0.1)
    np.testing.assert_allclose(got, want / want.sum(), rtol=1e-5)


def test_a_robust_belief_keeps_a_likely_view_through_an_image_that_matches_another_better():
    """All but 1e-4 of the belief at view 0; each image fits view 5 far better (2 × scale
    closer). Without the uniform part one image moves the belief to 5; with `random` = 0.05
    an image weighs at most 21 times against view 0, so the belief holds it through three
    such images in a row and moves to 5 at the fourth."""
    prior = jnp.full(9, 1e-4).at[0].set(1.0)
    distance = jnp.full(9, 3.0).at[5].set(1.0)
    plain = belief.observe(belief.BeliefModel(floor=0.0), prior, distance, jnp.float32(1.0))
    assert int(jnp.argmax(plain)) == 5
    robust = belief.BeliefModel(floor=0.0, random=0.05)
    seen = prior
    for k in range(1, 5):
        seen = belief.observe(robust, seen, distance, jnp.float32(1.0))
        ratio = 1e-4 * ((1.0 + 0.05) / (np.exp(-20.0) + 0.05)) ** k
        assert float(seen[5] / seen[0]) == pytest.approx(ratio, rel=1e-3)
        assert int(jnp.argmax(seen)) == (0 if k < 4 else 5)


def test_the_belief_follows_the_recorded_drive_the_robot_made():
    """All the belief at view 3, whose recorded move drives to 4: after that drive nearly all
    of it is at 4; after a turn on the spot instead, view 3 keeps only the unmodelled share."""
    move_from, actions = _exploration()
    strips = np.random.default_rng(2).random((9, 24, 40), dtype=np.float32)
    vm = viewmap.build(jnp.asarray(strips), jnp.asarray(move_from), jnp.asarray(actions))
    model = belief.BeliefModel()
    at3 = jnp.zeros(9).at[3].set(1.0)
    drove = np.asarray(belief.predict(model, vm, at3, jnp.asarray(actions[3])))
    assert drove[4] > 0.99 and drove[3] < 0.06 and np.sum(drove) < 1.06
    turned = np.asarray(belief.predict(model, vm, at3, jnp.asarray([-0.5, 0.5])))
    assert np.max(turned) <= model.unmodelled + 1e-6


def test_a_look_alike_seen_once_does_not_take_the_belief_off_the_route():
    """Views 2 and 6 look alike; the goal is view 6. A robot whose belief is at view 1 makes
    the recorded move to view 2 and sees that image: without the filter it may be at either
    and arrives at once; with it, view 6 (no recorded move there resembles the turn made)
    stays unlikely, so it keeps to its route and replays view 2's recorded move."""
    move_from, actions = _exploration()
    strips = np.random.default_rng(4).random((9, 24, 40), dtype=np.float32)
    strips[6] = strips[2]
    vm = viewmap.build(jnp.asarray(strips), jnp.asarray(move_from), jnp.asarray(actions), reverse=True)
    goal = jnp.zeros(9, bool).at[6].set(True)
    for model, outcome, want in ((None, repeat.REACHED, np.zeros(2)),
                                 (belief.BeliefModel(), repeat.RUNNING, actions[2])):
        nav = repeat.RepeatNavigator(view_map=vm, goal=goal, max_moves=10, belief=model,
                                     min_correction=float("inf"))
        carry = dataclasses.replace(nav.init(jax.random.key(0)), belief=jnp.zeros(9).at[1].set(1.0),
                                    action=jnp.asarray(actions[1]), moves=jnp.int32(1))
        carry, decision = nav.decide(carry, jnp.asarray(strips[2]))
        assert int(carry.outcome) == outcome, model
        np.testing.assert_allclose(np.asarray(decision.action), want, atol=1e-6)
        if model is not None:
            assert int(decision.believed) == 2 and float(carry.belief[2]) > 0.9


def test_arrival_needs_the_belief_on_the_goal_else_the_robot_looks_around():
    """Views 2 and 6 look alike and the goal is view 6. With the belief split evenly between
    them, the robot that sees that image arrives only where half the belief suffices
    (`belief_arrive` 0.4); at 0.6 it turns on the spot (a search turn) to look again."""
    move_from, actions = _exploration()
    strips = np.random.default_rng(4).random((9, 24, 40), dtype=np.float32)
    strips[6] = strips[2]
    vm = viewmap.build(jnp.asarray(strips), jnp.asarray(move_from), jnp.asarray(actions), reverse=True)
    goal = jnp.zeros(9, bool).at[6].set(True)
    split = jnp.zeros(9).at[2].set(0.5).at[6].set(0.5)
    for arrive, outcome in ((0.4, repeat.REACHED), (0.6, repeat.RUNNING)):
        nav = repeat.RepeatNavigator(view_map=vm, goal=goal, max_moves=10, belief=belief.BeliefModel(),
                                     belief_arrive=arrive, min_correction=float("inf"))
        carry = dataclasses.replace(nav.init(jax.random.key(0)), belief=split, moves=jnp.int32(1))
        carry, decision = nav.decide(carry, jnp.asarray(strips[2]))
        assert int(carry.outcome) == outcome, arrive
        if outcome == repeat.RUNNING:
            np.testing.assert_allclose(np.asarray(decision.action),
                                       np.asarray(repeat.turn_action(jnp.float32(nav.search_turn))), atol=1e-6)


def test_belief_arrive_spot_counts_the_belief_on_the_goals_spot_at_any_heading():
    """Goal view 5; view 4 is its spot's other heading (the recorded turn 4 -> 5). Views 4 and
    5 look alike, and the belief is split between them: on the goal's views alone it holds
    half, short of `belief_arrive` 0.6, so the robot looks around; on the goal's spot
    (`belief_arrive_spot`) it holds all and the robot arrives. Split instead with view 0, a
    look-alike on another spot, the belief on the goal's spot is half and it looks around."""
    from test_repeat import _spot_exploration

    move_from, actions = _spot_exploration()
    goal = jnp.zeros(9, bool).at[5].set(True)
    for other, on_spot, outcome in ((4, False, repeat.RUNNING), (4, True, repeat.REACHED), (0, True, repeat.RUNNING)):
        strips = np.random.default_rng(4).random((9, 24, 40), dtype=np.float32)
        strips[other] = strips[5]
        vm = viewmap.build(jnp.asarray(strips), jnp.asarray(move_from), jnp.asarray(actions), spots=True)
        assert set(np.flatnonzero(np.asarray(repeat.goal_spot(vm, goal)))) == {4, 5}
        nav = repeat.RepeatNavigator(view_map=vm, goal=goal, max_moves=10, belief=belief.BeliefModel(),
                                     belief_arrive=0.6, belief_arrive_spot=on_spot, min_correction=float("inf"))
        split = jnp.zeros(9).at[other].set(0.5).at[5].set(0.5)
        carry = dataclasses.replace(nav.init(jax.random.key(0)), belief=split, moves=jnp.int32(1))
        carry, _ = nav.decide(carry, jnp.asarray(strips[5]))
        assert int(carry.outcome) == outcome, (other, on_spot)


def test_leg_end_spots_and_goals_that_prefer_them():
    """Leg 1 (views 0-6) ends after its last drive at view 6; leg 2 (7-8) ends on its spot,
    turned at from view 7. A goal image a little nearer view 3 than view 6 (a leg's end)
    names view 3 by default and when view 6 is farther than `prefer_factor` × view 3's
    distance, view 6 when it is within."""
    move_from, actions = _exploration()
    ends = np.asarray(viewmap.leg_end_spots(jnp.asarray(move_from), jnp.asarray(actions), 9))
    assert set(np.flatnonzero(ends)) == {6, 7, 8}  # view 6 drove in; 7 and 8 are one spot (8 stood still)
    rng = np.random.default_rng(6)
    strips = rng.random((9, 24, 40), dtype=np.float32)
    strips[6] = strips[3] + 0.1 * rng.standard_normal((24, 40)).astype(np.float32)
    vm = viewmap.build(jnp.asarray(strips), jnp.asarray(move_from), jnp.asarray(actions))
    window = jnp.asarray(strips[3][:, 8:32] + 0.05 * rng.standard_normal((24, 24)).astype(np.float32)).reshape(-1)
    d = np.asarray(jnp.min(views.shifted_distances(window.reshape(24, 24), vm.strips, 8, vm.remove_mean), axis=1))
    assert np.argmin(d) == 3 and d[6] < 3 * d[3] < np.min(np.delete(d, [3, 6]))
    ratio = d[6] / d[3]
    for factor, want in ((0.0, {3}), (0.99 * ratio, {3}), (1.01 * ratio, {6})):
        got = repeat.goal_views(vm, window, accept=10.0, prefer=jnp.asarray(ends), prefer_factor=factor)
        assert set(np.flatnonzero(np.asarray(got))) == want, factor


def test_a_goal_image_names_the_nearest_legs_end_only_when_no_other_legs_end_matches_nearly_as_well():
    """Leg 1 ends at view 6, leg 2 at its spot 7-8. A goal image near view 3 (not a leg's end)
    names view 6, the nearest end, when leg 2's end lies farther than `unique` × its distance;
    none when within (the two ends look alike); none when the nearest end is beyond `accept`.
    Distances from a plain NumPy reference of the aligned match."""
    move_from, actions = _exploration()
    rng = np.random.default_rng(9)
    strips = rng.random((9, 24, 40), dtype=np.float32)
    strips[6] = strips[3] + 0.1 * rng.standard_normal((24, 40)).astype(np.float32)
    strips[7] = strips[3] + 0.13 * rng.standard_normal((24, 40)).astype(np.float32)
    vm = viewmap.build(jnp.asarray(strips), jnp.asarray(move_from), jnp.asarray(actions))
    window = strips[3][:, 8:32] + 0.05 * rng.standard_normal((24, 24)).astype(np.float32)

    def reference(v):  # best over shifts of the window against strip v's columns
        return min(np.linalg.norm(window - strips[v][:, 8 + s:32 + s]) for s in range(-8, 9))

    d6, d7, d8 = reference(6), reference(7), reference(8)
    assert min(d7, d8) > d6
    ratio = min(d7, d8) / d6
    leg = viewmap.legs(jnp.asarray(move_from), 9)
    np.testing.assert_array_equal(np.asarray(leg), [0, 0, 0, 0, 0, 0, 0, 1, 1])
    ends = viewmap.leg_end_spots(jnp.asarray(move_from), jnp.asarray(actions), 9)

    def goal(unique, accept=10.0):
        got = repeat.unique_goal_views(vm, jnp.asarray(window).reshape(-1), leg, ends, unique, accept=accept)
        return set(np.flatnonzero(np.asarray(got)))

    assert goal(0.99 * ratio) == {6}
    assert goal(1.01 * ratio) == set()
    assert goal(0.99 * ratio, accept=0.99 * d6 / float(vm.scale)) == set()


def test_goal_images_that_prefer_the_named_views_and_name_their_spot():
    """Through the repeat spec's goals: a goal image nearest view 3 (leg 1's turns 0-3)
    names view 3 by default; with `goal_stops` and `goal_named` it names view 5, where the
    guide named a place, when that lies within the factor (view 6, the leg's end, was not
    named); with `goal_spot` also the views its spot's recorded turns lead from (4)."""
    import types

    from soiam_jax.config import Config
    from soiam_jax.navigators import repeat_spec

    move_from, actions = _exploration()
    rng = np.random.default_rng(6)
    strips = rng.random((9, 24, 40), dtype=np.float32)
    strips[5] = strips[3] + 0.1 * rng.standard_normal((24, 40)).astype(np.float32)
    window = strips[3][:, 8:32] + 0.05 * rng.standard_normal((24, 24)).astype(np.float32)
    named = np.full(9, -1, np.int32)
    named[5] = 0
    trace = types.SimpleNamespace(strips=jnp.asarray(strips), move_from=jnp.asarray(move_from),
                                  actions=jnp.asarray(actions), named=jnp.asarray(named),
                                  windows=jnp.zeros((9, 576), jnp.float32))
    base = Config()
    vm = repeat_spec.view_map(base, trace)
    tasks = types.SimpleNamespace(is_train=jnp.array([False]), index=jnp.array([0]), place=jnp.array([0]),
                                  at_site=jnp.asarray(window.reshape(1, -1)), shown=None, named=None)

    def goal(**repeat):
        config = dataclasses.replace(base, repeat=dataclasses.replace(base.repeat, goal_accept=10.0, **repeat))
        return set(np.flatnonzero(np.asarray(repeat_spec.goals(config, vm, types.SimpleNamespace(trace=trace), tasks)[0])))

    assert goal() == {3}
    assert goal(goal_stops=3.0, goal_named=True) == {5}
    assert goal(goal_stops=3.0, goal_named=True, goal_spot=True) == {4, 5}
    assert goal(goal_stops=1.0, goal_named=True) == {3}  # view 5 is farther than the factor allows
    # `goal_unique` through the spec: one view, at a leg's end (6, 7 or 8), from a trace that holds no pose at all.
    assert len(goal(goal_unique=1e-6)) == 1 and goal(goal_unique=1e-6) <= {6, 7, 8}


def test_an_unlikely_view_starts_a_plan_within_belief_reach():
    """All the belief at view 7, on leg 2, from which no recorded move leads to the goal (view
    6, leg 1); the image is view 7's, so every view of leg 1 is about 20 e-folds less likely.
    With the default reach (within floor^1, 6.9 e-folds) no view may start a plan and the
    robot searches; with `belief_reach` 4 (27.6 e-folds) the plan starts on leg 1."""
    move_from, actions = _exploration()
    strips = np.random.default_rng(8).random((9, 24, 40), dtype=np.float32)
    vm = viewmap.build(jnp.asarray(strips), jnp.asarray(move_from), jnp.asarray(actions))
    goal = jnp.zeros(9, bool).at[6].set(True)
    at7 = jnp.zeros(9).at[7].set(1.0)
    search = np.asarray(repeat.turn_action(jnp.float32(repeat.RepeatNavigator.search_turn)))
    for reach, searching in ((1.0, True), (4.0, False)):
        nav = repeat.RepeatNavigator(view_map=vm, goal=goal, max_moves=10, belief=belief.BeliefModel(),
                                     min_correction=float("inf"), belief_reach=reach)
        carry = dataclasses.replace(nav.init(jax.random.key(0)), belief=at7, moves=jnp.int32(1))
        carry, decision = nav.decide(carry, jnp.asarray(strips[7]))
        assert int(carry.outcome) == repeat.RUNNING
        assert np.allclose(np.asarray(decision.action), search, atol=1e-6) == searching, reach
        if not searching:
            assert int(decision.believed) in range(6) and int(carry.expected) in range(1, 7)
