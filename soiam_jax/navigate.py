"""Closed-loop navigation in the simulator (paper Sec. 4.3.2, Fig. 4).

The robot localizes itself (nearest image node; farther than σ_r·T means "off the map"),
plans the shortest place sequence to the goal cluster, and for each fragment retrieves the
association's action, executes it, takes a new image and localizes again. Arriving where
the association said (its to-place) continues the plan; arriving elsewhere replans from
there; failing to localize stops the run. Every run ends with a recorded outcome:

    REACHED      the robot believes it is at the goal (its image localizes to the goal cluster)
    NO_PATH      the map has no path from where it is to the goal
    LOST         localization failed (the image is off the map)
    OUT_OF_MOVES the move budget ran out first

Deviations from the paper, each behind an argument whose default is the paper's rule
(measured on exp1_blocks with the guide; see `soiam_jax.experiment.Config`):
- `among` (`localize.on_map`): localize to the nearest node *of a map place* rather than
  of the whole memory. Raw-pixel nodes far outnumber the places that associations link
  (hundreds of nodes, ~30 edges after 96 moves); the nearest node of the start or goal
  view is then mostly a node with no edge at all, so every run ended NO_PATH.
- `hypotheses` / `goal_mask`: several possible current places (the k nearest nodes that
  pass σ_r) and a goal given as a set of places; planning starts from all of them at once
  (`graph.plan_multi`) and an arrival counts when the expected place is among them.

An ablation, not the paper: `oracle` replaces what the camera shows at the centre by the
exploration view taken nearest to the robot's true pose (`oracle_view`), i.e. perfect place
recognition while navigating, so that failures of recognition and failures of the learned
map and its actions can be told apart (the map itself is still the one learned from the
camera).

Whether it *really* got there is judged by the caller from the simulator's ground truth
(`soiam_jax.experiment`), never from this belief. Pure: one `lax.scan` over a fixed move
budget, vmappable over tasks and seeds (finished runs stop moving).
"""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp

from soiam_jax import encoder as encoder_lib
from soiam_jax import features, graph, localize, memory
from soiam_jax.memory import _pytree_dataclass
from soiam_jax.world import env, policies

Array = jax.Array

RUNNING, REACHED, NO_PATH, LOST, OUT_OF_MOVES = 0, 1, 2, 3, 4
OUTCOMES = ("running", "reached", "no_path", "lost", "out_of_moves")


@_pytree_dataclass
class Episode:
    """What one navigation run did. Arrays over moves have length max_moves + 1."""

    outcome: Array  # int32, one of REACHED, NO_PATH, LOST, OUT_OF_MOVES
    moves: Array  # int32, actions executed
    replans: Array  # int32, plans made after the first (arrival mismatches)
    first_plan: graph.Plan  # the plan made at the start
    poses: Array  # [M + 1, 3] true (x, y, yaw) before each move (frozen once finished)
    images: Array  # [M + 1, H, W] camera image before each move
    believed: Array  # [M + 1] int32 localized cluster (-1 off the map)
    expected: Array  # [M + 1] int32 the cluster the plan expected there (-1 none)
    actions: Array  # [M + 1, 2] the action executed after each image (0 when none)
    baseline_poses: Array  # [M + 1, 3] the random-walk baseline's true pose before each move (NaN: none ran)


def _select(pred, new, old):
    return jax.tree.map(lambda a, b: jnp.where(pred, a, b), new, old)


def _empty_plan(c: int, action_dim: int) -> graph.Plan:
    return graph.Plan(nodes=jnp.full((c,), -1, jnp.int32), num_nodes=jnp.int32(0),
                      actions=jnp.zeros((c, action_dim), jnp.float32),
                      assoc_index=jnp.full((c,), -1, jnp.int32), reachable=jnp.bool_(False))


ORACLE_YAW_M = 0.5  # oracle pose distance: metres + this × |Δyaw| (rad), so 0.1 rad of heading counts as 5 cm


def nearest_shot(pose: Array, shot_poses: Array, yaw_m: float = ORACLE_YAW_M) -> Array:
    """Index of the exploration image whose true pose (x, y, yaw) [N, 3] is nearest to
    `pose`: distance in metres plus `yaw_m` × the wrapped heading difference."""
    dxy = jnp.linalg.norm(shot_poses[:, :2] - pose[None, :2], axis=-1)
    dyaw = jnp.abs(jnp.angle(jnp.exp(1j * (shot_poses[:, 2] - pose[2]))))
    return jnp.argmin(dxy + yaw_m * dyaw)


def oracle_view(image: Array, pose: Array, shot_poses: Array, shot_windows: Array) -> Array:
    """`image` with its centre window (the test feature, `features.centre_window`) replaced
    by that of the exploration image taken nearest to the true `pose` (`nearest_shot`;
    `shot_windows` [N, 24 * 24]): the view a perfect place recognizer would match."""
    size = int(round(shot_windows.shape[-1] ** 0.5))
    h, w = image.shape
    window = shot_windows[nearest_shot(pose, shot_poses)].reshape(size, size).astype(image.dtype)
    return jax.lax.dynamic_update_slice(image, window, ((h - size) // 2, (w - size) // 2))


FAILED_EDGES = 8  # the most recent arrival mismatches a navigator remembers


def _distrusted(the_map: graph.Map, failed: Array, penalty: float | Array) -> graph.Map:
    """The map with `penalty` added to the cost of every remembered failed fragment
    `failed` [K, 2] (from, to; capacity = none): a route the robot just saw fail is taken
    again only if no other route is `penalty` fragments shorter."""
    cost = the_map.cost.at[failed[:, 0], failed[:, 1]].add(penalty, mode="drop")
    return graph.Map(cost=cost, assoc_index=the_map.assoc_index, support=the_map.support, action=the_map.action,
                     places=the_map.places)


def _penalty(failure_penalty):
    """None for a literal 0 (the paper's replanning, compiled without the failure memory),
    else the penalty as a float32 array (it may be traced, e.g. vmapped over a sweep)."""
    if isinstance(failure_penalty, (int, float)) and failure_penalty == 0:
        return None
    return jnp.asarray(failure_penalty, jnp.float32)


def _decide(places, labels, the_map, goal_mask, max_moves, sigma, hypotheses, among, encoder, penalty, carry,
            image):
    """One navigation decision from the image just taken: localize, check the arrival,
    replan if needed, and pick the next action (zero once the run has ended).

    With `hypotheses` = k > 1 the robot's possible places are the k nearest nodes that pass
    the σ_r check (`localize.candidates`): arrival is confirmed when the expected place is
    among them, and a replan starts from all of them at once (`graph.plan_multi`). The
    goal is a set of places too (`goal_mask`); the run ends REACHED when the nearest node's
    place is in it. k = 1 with a one-place goal is the paper's rule.

    A mismatch also records the fragment that failed (`penalty` > 0, not the paper): the
    replan then avoids it, so that an action that does not lead where its association says
    is not retried back and forth between two places."""
    outcome, plan, fragment, moves, replans, first, failed = carry
    c = places.capacity
    running = outcome == RUNNING
    x = encoder_lib.place_features(encoder, features.centre_window(image))
    here, _, _ = localize.localize(places, x, sigma, labels, among)
    possible = localize.candidates(places, x, sigma, labels, hypotheses, among)
    ok = jnp.any(possible)
    at_goal = (here >= 0) & goal_mask[jnp.maximum(here, 0)]
    expected = jnp.where(fragment < plan.num_nodes, plan.nodes[jnp.clip(fragment, 0, c - 1)], -1)
    on_plan = ok & (expected >= 0) & possible[jnp.maximum(expected, 0)] & (moves > 0)
    if penalty is None:  # the paper's replanning: no memory of failures, nothing added to the hot path
        fresh = graph.plan_multi(the_map, possible, goal_mask)
    else:
        mismatch = running & ~on_plan & (moves > 0) & (fragment > 0) & (expected >= 0)
        came_from = plan.nodes[jnp.clip(fragment - 1, 0, c - 1)]
        slot = jnp.where(mismatch, replans % failed.shape[0], failed.shape[0])
        failed = failed.at[slot].set(jnp.stack([came_from, expected]), mode="drop")
        fresh = graph.plan_multi(_distrusted(the_map, failed, penalty), possible, goal_mask)
    plan = _select(running & ~on_plan, fresh, plan)
    fragment = jnp.where(running & ~on_plan, 0, fragment)
    replans = replans + (running & ok & ~at_goal & ~on_plan & (moves > 0)).astype(jnp.int32)
    first = _select(running & (moves == 0), fresh, first)
    outcome = jnp.where(running & ~ok, LOST,
              jnp.where(running & at_goal, REACHED,
              jnp.where(running & ~plan.reachable, NO_PATH, outcome)))
    go = outcome == RUNNING
    budget_left = moves < max_moves
    outcome = jnp.where(go & ~budget_left, OUT_OF_MOVES, outcome)
    go = go & budget_left
    action = jnp.where(go, plan.actions[jnp.clip(fragment, 0, c - 1)], 0.0)
    step = go.astype(jnp.int32)
    carry = (outcome, plan, fragment + step, moves + step, replans, first, failed)
    return carry, go, action, dict(image=image, believed=here, expected=expected, action=action)


def run(world: env.World, places: memory.MemoryState, the_map: graph.Map, state: env.EnvState,
        goal: Array, key: Array, max_moves: int = 20, sigma: float | Array = 2.0,
        baseline_target: Array | None = None, radius: float = 0.1, labels: Array | None = None,
        goal_mask: Array | None = None, hypotheses: int = 1, among: Array | None = None,
        encoder: dict | None = None, failure_penalty: float | Array = 0.0, walk: str = "uniform",
        wander_steer: float = 0.3, oracle: tuple[Array, Array] | None = None):
    """Navigate from the robot's current state to the goal cluster `goal` (int32) in at
    most `max_moves` moves. `sigma` is σ_r, a multiple of the nearest node's threshold T.
    `labels` [C] are the map's place labels (default: the memory's clusters; pass
    `memory.node_labels(places)` for a map built over nodes).

    With `baseline_target` (x, y), a second robot starting from the same state runs the
    random-walk baseline in the same scan (one physics step per move for both, which halves
    compilation): the exploration's random walk (`walk`: "uniform" random actions or
    "wander", `policies.wander_action`) with the same move budget and an oracle stop the
    moment its true position is within `radius` of the target, generous to the baseline;
    `(episode, baseline_success)` is returned.

    `goal_mask` [C] bool gives the goal as a set of places (default: `goal` alone) and
    `hypotheses` the number of nearest nodes kept as possible places (`_decide`); `among`
    [C] bool restricts localization to those nodes (`localize.on_map`). `encoder`: the
    learned input layer the memory was trained with (`soiam_jax.encoder`), None for raw
    pixel windows. `failure_penalty` > 0 adds that cost to the fragments the robot saw
    fail (the last `FAILED_EDGES`) when it replans; 0 is the paper's replanning. `oracle`
    (poses [N, 3], raw centre windows [N, 576] of the exploration images) makes every view
    the exploration view nearest to the true pose (`oracle_view`; module doc), an ablation;
    the episode then records those views."""
    if walk not in ("uniform", "wander"):
        raise ValueError(f"walk must be 'uniform' or 'wander', got {walk!r}")
    goal = jnp.asarray(goal, jnp.int32)
    plan0 = _empty_plan(places.capacity, the_map.action.shape[-1])
    labels = memory.clusters(places) if labels is None else labels
    if goal_mask is None:
        goal_mask = jnp.arange(places.capacity) == goal
    goal_mask = jnp.asarray(goal_mask, bool)
    decide = functools.partial(_decide, places, labels, the_map, goal_mask, max_moves, sigma, int(hypotheses),
                               among, encoder, _penalty(failure_penalty))
    with_baseline = baseline_target is not None
    target = jnp.zeros(2) if baseline_target is None else jnp.asarray(baseline_target, jnp.float32)

    def body(carry, inputs):
        s, nav, base, done, blocked = carry
        k, index = inputs
        k_obs, k_base = jax.random.split(k)
        pose = env.pose(world, s)
        image = env.observe(world, s, k_obs)
        if oracle is not None:
            image = oracle_view(image, pose, *oracle)
        nav, go, action, record = decide(nav, image)
        if with_baseline:
            base_pose = env.pose(world, base)
            done = done | (jnp.linalg.norm(base_pose[:2] - target) <= radius)
            stop = done | (index >= max_moves)  # the baseline gets the same move budget
            if walk == "wander":
                walked = policies.wander_action(k_base, blocked, wander_steer)
            else:
                walked = jax.random.uniform(k_base, (2,), minval=-1.0, maxval=1.0)
            base_action = jnp.where(stop, 0.0, walked)
            both = jax.tree.map(lambda a, b: jnp.stack([a, b]), s, base)
            moved = jax.vmap(env.step, in_axes=(None, 0, 0))(world, both, jnp.stack([action, base_action]))
            s = _select(go, jax.tree.map(lambda a: a[0], moved), s)
            base = _select(stop, base, jax.tree.map(lambda a: a[1], moved))
            if walk == "wander":
                blocked = policies.bumped(base_pose, env.pose(world, base), base_action, world.action_seconds)
        else:
            s = _select(go, env.step(world, s, action), s)
            base_pose = jnp.full(3, jnp.nan)
        return (s, nav, base, done, blocked), dict(record, pose=pose, baseline_pose=base_pose)

    no_failures = jnp.full((FAILED_EDGES, 2), places.capacity, jnp.int32)
    nav0 = (jnp.int32(RUNNING), plan0, jnp.int32(0), jnp.int32(0), jnp.int32(0), plan0, no_failures)
    (_, nav, base, done, _), rec = jax.lax.scan(body, (state, nav0, state, jnp.bool_(False), jnp.bool_(False)),
                                             (jax.random.split(key, max_moves + 1), jnp.arange(max_moves + 1)))
    outcome, _, _, moves, replans, first, _ = nav
    episode = Episode(outcome=outcome, moves=moves, replans=replans, first_plan=first, poses=rec["pose"],
                      images=rec["image"], believed=rec["believed"], expected=rec["expected"],
                      actions=rec["action"], baseline_poses=rec["baseline_pose"])
    if not with_baseline:
        return episode
    return episode, done | (jnp.linalg.norm(env.pose(world, base)[:2] - target) <= radius)
