"""Navigators found by name (`navigators.registry`): a toy navigator registered in a few lines
runs through `experiment.evaluate` as the built-in ones do; an unknown name is refused."""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from soiam_jax import experiment, navigate, navigators, sweep
from soiam_jax.navigators import registry
from soiam_jax.navigators.base import pytree_dataclass
from soiam_jax.navigators.paper import empty_plan

LONGEST = 3  # the toy's goal masks ask for 1..LONGEST moves


@pytree_dataclass()
class _Count:
    outcome: jax.Array
    moves: jax.Array


@pytree_dataclass(static=("max_moves",))
class _Straight:
    """Drives straight at full speed and declares arrival after `after` moves."""

    after: jax.Array
    max_moves: int

    def init(self, key):
        return _Count(outcome=jnp.int32(navigate.RUNNING), moves=jnp.int32(0))

    def decide(self, carry, image):
        arrived = carry.moves >= self.after
        go = ~arrived & (carry.moves < self.max_moves)
        outcome = jnp.where(arrived, navigate.REACHED, jnp.where(go, navigate.RUNNING, navigate.OUT_OF_MOVES))
        carry = dataclasses.replace(carry, outcome=outcome.astype(jnp.int32), moves=carry.moves + go)
        action = jnp.where(go, jnp.ones(2), 0.0)
        return carry, navigators.Decision(action=action, go=go, believed=jnp.int32(-1), expected=jnp.int32(-1))

    def summary(self, carry):
        return dict(outcome=carry.outcome, moves=carry.moves, replans=jnp.int32(0), first_plan=empty_plan(4, 2))


STRAIGHT = registry.NavigatorSpec(
    setup=lambda config, learned: jnp.int32(1),  # "knowledge": one move more than the goal asks
    goals=lambda config, knowledge, learned, goals: (
        jnp.arange(LONGEST)[None, :] <= (jnp.arange(goals.index.shape[0]) % LONGEST)[:, None]),
    make=lambda config, knowledge, goal_mask: _Straight(after=jnp.sum(goal_mask) + knowledge,
                                                         max_moves=config.nav.moves),
    finish=lambda config, episode, goal_cluster: dataclasses.replace(episode, replans=jnp.int32(7)))


def test_a_registered_navigator_runs_through_evaluate(monkeypatch):
    """Task t's goal mask asks for t % 3 + 1 moves, the setup adds one: each episode drives
    straight that many moves at full speed (the same heading throughout) and arrives; the
    spec's `finish` marks every episode."""
    monkeypatch.setattr(registry, "_SPECS", dict(registry._SPECS))
    registry.register("straight", STRAIGHT)
    assert registry.names()[-1] == "straight" and registry.get("straight") is STRAIGHT
    config = experiment.Config().replace({"nav.navigator": "straight", "explore.moves": 4, "nav.moves": 6,
                                          "eval.baseline": False, "eval.queries_per_place": 1,
                                          "memory.place_capacity": 32, "memory.windows": 2})
    world = experiment.load_world(config)
    experiment.check(config, world)
    key = sweep.seed_keys(0, np.arange(1))[0]

    @jax.jit
    def run(key):
        state, trace = experiment.explore_seed(world, config, key)
        out = experiment.evaluate(world, config, jax.random.split(key)[1], state, trace)
        return out["metrics"], out["episodes"]

    scores, episodes = run(key)
    tasks = len(world.words)
    want = np.arange(tasks) % LONGEST + 2
    np.testing.assert_array_equal(np.asarray(scores["outcome"]), navigate.REACHED)
    np.testing.assert_array_equal(np.asarray(scores["moves"]), want)
    np.testing.assert_array_equal(np.asarray(scores["replans"]), 7)
    actions = np.asarray(episodes.actions)
    driven = np.arange(config.nav.moves + 1)[None, :] < want[:, None]
    np.testing.assert_array_equal(actions, np.where(driven[..., None], np.ones(2), 0.0))
    poses = np.asarray(episodes.poses)
    for t in range(tasks):  # straight: the heading kept, the robot moved along it
        step = poses[t, want[t], :2] - poses[t, 0, :2]
        heading = np.array([np.cos(poses[t, 0, 2]), np.sin(poses[t, 0, 2])])
        assert np.abs(np.angle(np.exp(1j * (poses[t, want[t], 2] - poses[t, 0, 2])))) < 0.05, t
        assert step @ heading > 0.02, t
        np.testing.assert_array_equal(poses[t, want[t]:], np.broadcast_to(poses[t, want[t]], poses[t, want[t]:].shape))


def test_an_unknown_navigator_is_a_clear_error():
    with pytest.raises(ValueError, match="unknown navigator 'teleport'; navigators: paper, repeat"):
        registry.get("teleport")
    with pytest.raises(ValueError, match=r"nav.navigator must be a registered navigator \(paper, repeat\), got 'teleport'"):
        experiment.Config().with_overrides(["nav.navigator=teleport"])
    with pytest.raises(TypeError, match="expected a NavigatorSpec"):
        registry.register("teleport", object())
    with pytest.raises(ValueError, match="its settings must be the config group 'teleport'"):
        registry.register("teleport", dataclasses.replace(STRAIGHT, group="teleport", settings=dict))


def test_the_old_names_of_the_repeat_navigators_settings_land_in_its_group():
    """`nav.max_shift=3` by the override parser and in an earlier config.json (dotted or
    nested) is `repeat.max_shift`; the paper's navigator's options are `paper.*`."""
    base = experiment.Config()
    assert base.with_overrides(["nav.max_shift=3"]).repeat.max_shift == 3
    assert experiment.Config.from_dict({"nav.max_shift": 3}).repeat.max_shift == 3
    assert experiment.Config.from_dict({"nav": {"max_shift": 3}}).repeat.max_shift == 3
    assert experiment.Config.from_dict({"hypotheses": 4}).paper.hypotheses == 4
    assert registry.get("repeat").group == "repeat" and registry.get("repeat").settings is type(base.repeat)
    assert registry.get("paper").group == "paper" and registry.get("paper").settings is type(base.paper)
