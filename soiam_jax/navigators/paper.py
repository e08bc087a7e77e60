"""The paper's navigator (Sec. 4.3.2, Fig. 4): localize, plan, replay the association's action.

The robot localizes itself (nearest image node; farther than σ_r·T means "off the map"),
plans the shortest place sequence to the goal, and for each fragment retrieves the
association's action, executes it, takes a new image and localizes again. Arriving where
the association said (its to-place) continues the plan; arriving elsewhere replans from
there; failing to localize stops the run (LOST); no route is NO_PATH; the goal place
reached (by belief) is REACHED; the budget spent is OUT_OF_MOVES.

Options, each off at the paper's value (docs/findings.md has their measurements):
- `hypotheses` > 1: the robot's possible places are the k nearest nodes that pass σ_r
  (`localize.candidates`); arrival is confirmed when the expected place is among them and a
  replan starts from all of them at once (`graph.plan_multi`). The goal is a set of places
  (`goal_mask`); the run ends REACHED when the nearest node's place is in it.
- `penalty` (not None): a fragment seen to fail costs that much more when replanning (the
  last `FAILED_EDGES` failures), so a failing action is not retried back and forth.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp

from soiam_jax import encoder as encoder_lib
from soiam_jax import features, graph, localize
from soiam_jax.navigators.base import (
    LOST,
    NO_PATH,
    OUT_OF_MOVES,
    REACHED,
    RUNNING,
    Decision,
    Knowledge,
    pytree_dataclass,
)

Array = jax.Array
FAILED_EDGES = 8  # the most recent arrival mismatches the navigator remembers


def _select(pred, new, old):
    return jax.tree.map(lambda a, b: jnp.where(pred, a, b), new, old)


def empty_plan(c: int, action_dim: int) -> graph.Plan:
    """A plan of no fragments (nothing reachable)."""
    return graph.Plan(nodes=jnp.full((c,), -1, jnp.int32), num_nodes=jnp.int32(0),
                      actions=jnp.zeros((c, action_dim), jnp.float32),
                      assoc_index=jnp.full((c,), -1, jnp.int32), reachable=jnp.bool_(False))


def distrusted(the_map: graph.Map, failed: Array, penalty: float | Array) -> graph.Map:
    """The map with `penalty` added to the cost of every remembered failed fragment
    `failed` [K, 2] (from, to; capacity = none): a route the robot just saw fail is taken
    again only if no other route is `penalty` fragments shorter."""
    cost = the_map.cost.at[failed[:, 0], failed[:, 1]].add(penalty, mode="drop")
    return graph.Map(cost=cost, assoc_index=the_map.assoc_index, support=the_map.support, action=the_map.action,
                     places=the_map.places)


def as_penalty(failure_penalty):
    """None for a literal 0 (the paper's replanning, compiled without the failure memory),
    else the penalty as a float32 array (it may be traced, e.g. vmapped over a sweep)."""
    if isinstance(failure_penalty, (int, float)) and failure_penalty == 0:
        return None
    return jnp.asarray(failure_penalty, jnp.float32)


@pytree_dataclass()
class PaperCarry:
    """What the paper's navigator carries from one image to the next."""

    outcome: Array  # int32 RUNNING until the run ends, then its outcome
    plan: graph.Plan  # the plan being followed
    fragment: Array  # int32 index in `plan.nodes` of the next fragment to replay
    moves: Array  # int32 moves made
    replans: Array  # int32 plans made after the first (arrival mismatches)
    first_plan: graph.Plan  # the plan made at the start
    failed: Array  # [FAILED_EDGES, 2] int32 recent failed fragments (from, to; capacity: none)


@pytree_dataclass(static=("max_moves", "hypotheses"))
class PaperNavigator:
    """The paper's rule over `knowledge`, to the goal places `goal_mask` [C] bool."""

    knowledge: Knowledge
    goal_mask: Array
    sigma: float | Array  # σ_r as a multiple of the nearest node's threshold T
    penalty: Array | None  # `as_penalty(failure_penalty)`
    max_moves: int
    hypotheses: int = 1
    budget: Array | None = None  # int32 moves this task may take (`base.task_budget`), at most max_moves; None: max_moves

    def init(self, key: Array) -> PaperCarry:
        """Running, no plan yet, no failures remembered."""
        del key  # the paper's rule is deterministic
        k = self.knowledge
        plan0 = empty_plan(k.places.capacity, k.the_map.action.shape[-1])
        no_failures = jnp.full((FAILED_EDGES, 2), k.places.capacity, jnp.int32)
        return PaperCarry(outcome=jnp.int32(RUNNING), plan=plan0, fragment=jnp.int32(0), moves=jnp.int32(0),
                          replans=jnp.int32(0), first_plan=plan0, failed=no_failures)

    def decide(self, carry: PaperCarry, image: Array):
        """Localize the image, check the arrival, replan if needed, pick the next action."""
        outcome, plan, fragment, moves = carry.outcome, carry.plan, carry.fragment, carry.moves
        replans, first, failed = carry.replans, carry.first_plan, carry.failed
        k = self.knowledge
        c = k.places.capacity
        running = outcome == RUNNING
        x = encoder_lib.place_features(k.encoder, features.centre_window(image))
        here, _, _ = localize.localize(k.places, x, self.sigma, k.labels, k.among)
        possible = localize.candidates(k.places, x, self.sigma, k.labels, self.hypotheses, k.among)
        ok = jnp.any(possible)
        at_goal = (here >= 0) & self.goal_mask[jnp.maximum(here, 0)]
        expected = jnp.where(fragment < plan.num_nodes, plan.nodes[jnp.clip(fragment, 0, c - 1)], -1)
        on_plan = ok & (expected >= 0) & possible[jnp.maximum(expected, 0)] & (moves > 0)
        if self.penalty is None:  # the paper's replanning: no memory of failures
            fresh = graph.plan_multi(k.the_map, possible, self.goal_mask)
        else:
            mismatch = running & ~on_plan & (moves > 0) & (fragment > 0) & (expected >= 0)
            came_from = plan.nodes[jnp.clip(fragment - 1, 0, c - 1)]
            slot = jnp.where(mismatch, replans % failed.shape[0], failed.shape[0])
            failed = failed.at[slot].set(jnp.stack([came_from, expected]), mode="drop")
            fresh = graph.plan_multi(distrusted(k.the_map, failed, self.penalty), possible, self.goal_mask)
        plan = _select(running & ~on_plan, fresh, plan)
        fragment = jnp.where(running & ~on_plan, 0, fragment)
        replans = replans + (running & ok & ~at_goal & ~on_plan & (moves > 0)).astype(jnp.int32)
        first = _select(running & (moves == 0), fresh, first)
        outcome = jnp.where(running & ~ok, LOST,
                  jnp.where(running & at_goal, REACHED,
                  jnp.where(running & ~plan.reachable, NO_PATH, outcome)))
        go = outcome == RUNNING
        budget_left = moves < (self.max_moves if self.budget is None else self.budget)
        outcome = jnp.where(go & ~budget_left, OUT_OF_MOVES, outcome)
        go = go & budget_left
        action = jnp.where(go, plan.actions[jnp.clip(fragment, 0, c - 1)], 0.0)
        step = go.astype(jnp.int32)
        carry = dataclasses.replace(carry, outcome=outcome, plan=plan, fragment=fragment + step, moves=moves + step,
                                    replans=replans, first_plan=first, failed=failed)
        return carry, Decision(action=action, go=go, believed=here, expected=expected)

    def summary(self, carry: PaperCarry) -> dict:
        return dict(outcome=carry.outcome, moves=carry.moves, replans=carry.replans, first_plan=carry.first_plan)
