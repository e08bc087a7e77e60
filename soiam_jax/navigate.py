"""Closed-loop navigation in the simulator: any navigator, one `lax.scan` (paper Sec. 4.3.2, Fig. 4).

`run` drives a navigator (`soiam_jax.navigators`: the paper's rule is `PaperNavigator`)
from a start state: before each move it takes a camera image, lets the navigator decide,
and executes the action. Every run ends with a recorded outcome:

    REACHED      the robot believes it is at the goal
    NO_PATH      the map has no path from where it is to the goal
    LOST         localization failed (the image is off the map)
    OUT_OF_MOVES the move budget ran out first

Whether it *really* got there is judged from the simulator's ground truth
(`soiam_jax.metrics`), never from this belief. The random-walk baseline
(`navigators.RandomWalkBaseline`) runs from the same start in the same scan, the two robots
stepped as one physics batch (one physics step per move for both, which halves compiling).
Pure, vmappable over tasks and seeds (finished runs stop moving).
"""

from __future__ import annotations

import typing

import jax
import jax.numpy as jnp

from soiam_jax import batching, graph
from soiam_jax.memory import _pytree_dataclass
from soiam_jax.navigators.base import (LOST, NO_PATH, OUT_OF_MOVES, OUTCOMES, REACHED, RUNNING,  # noqa: F401
                                       Navigator)
from soiam_jax.navigators.perception import nearest_shot, oracle_view  # noqa: F401
from soiam_jax.navigators.random_walk import RandomWalkBaseline
from soiam_jax.world import env

Array = jax.Array
Perceive = typing.Callable[[Array, Array], Array]  # (camera image, true pose) -> the image the navigator sees


@_pytree_dataclass
class Episode:
    """What one navigation run did. Arrays over moves have length max_moves + 1."""

    outcome: Array  # int32, one of REACHED, NO_PATH, LOST, OUT_OF_MOVES
    moves: Array  # int32, actions executed
    replans: Array  # int32, plans made after the first (arrival mismatches)
    first_plan: graph.Plan  # the plan made at the start
    poses: Array  # [M + 1, 3] true (x, y, yaw) before each move (frozen once finished)
    images: Array  # [M + 1, H, W] the image the navigator saw before each move
    believed: Array  # [M + 1] int32 localized place (-1 off the map)
    expected: Array  # [M + 1] int32 the place the plan expected there (-1 none)
    actions: Array  # [M + 1, 2] the action executed after each image (0 when none)
    baseline_poses: Array  # [M + 1, 3] the random-walk baseline's true pose before each move (NaN: none ran)
    baseline_success: Array  # bool: the baseline came within its radius of the goal (False: none ran)


def _select(pred, new, old):
    return jax.tree.map(lambda a, b: jnp.where(pred, a, b), new, old)


def run(world: env.World, navigator: Navigator, state: env.EnvState, key: Array,
        baseline: RandomWalkBaseline | None = None, perceive: Perceive | None = None) -> Episode:
    """Navigate from `state` for at most `navigator.max_moves` moves. `baseline` also runs
    the random walk from the same state; `perceive` (an ablation such as
    `navigators.perception.oracle_view`) changes what the navigator sees."""
    max_moves = navigator.max_moves

    def body(carry, inputs):
        s, nav, base, base_carry = carry
        k, index = inputs
        k_obs, k_base = jax.random.split(k)
        pose = env.pose(world, s)
        image = env.observe(world, s, k_obs)
        if perceive is not None:
            image = perceive(image, pose)
        nav, decision = navigator.decide(nav, image)
        if baseline is not None:
            base_pose = env.pose(world, base)
            base_carry, base_action, stop = baseline.act(base_carry, base_pose, k_base, index)
            both = jax.tree.map(lambda a, b: jnp.stack([a, b]), s, base)
            moved = jax.vmap(env.step, in_axes=(None, 0, 0))(world, both, jnp.stack([decision.action, base_action]))
            s = _select(decision.go, jax.tree.map(lambda a: a[0], moved), s)
            base = _select(stop, base, jax.tree.map(lambda a: a[1], moved))
            base_carry = baseline.moved(base_carry, base_pose, env.pose(world, base), base_action)
        else:
            s = _select(decision.go, env.step(world, s, decision.action), s)
            base_pose = jnp.full(3, jnp.nan)
        record = dict(image=image, believed=decision.believed, expected=decision.expected, action=decision.action,
                      pose=pose, baseline_pose=base_pose)
        return (s, nav, base, base_carry), record

    base0 = baseline.init() if baseline is not None else ()
    nav0 = navigator.init(jax.random.fold_in(key, 1))
    (_, nav, base, base_carry), rec = jax.lax.scan(body, batching.like_key((state, nav0, state, base0), key),
                                                   (jax.random.split(key, max_moves + 1), jnp.arange(max_moves + 1)))
    base_success = (baseline.success(base_carry, env.pose(world, base)) if baseline is not None
                    else jnp.bool_(False))
    return Episode(**navigator.summary(nav), poses=rec["pose"], images=rec["image"], believed=rec["believed"],
                   expected=rec["expected"], actions=rec["action"], baseline_poses=rec["baseline_pose"],
                   baseline_success=base_success)
