"""Ground-truth scores of an evaluation: never the robot's belief, always the simulator's poses.

- `success`: the navigator declares arrival (outcome REACHED) and the robot stands within
  `success_radius` of the goal place's site. 0.1 m is a quarter of the spacing of
  neighbouring places in the arenas (≥ 0.4 m), so a success can never be standing at
  another place, and it is wider than the 0.02 m start jitter. A run that ends inside the
  radius without declaring arrival is no success: it is counted as `stopped_near`.
- `false_arrival`: the navigator declared arrival outside the radius: a confident wrong
  answer, which a user would rather see as `no_path`.
- `toward_goal`: the run ended on the goal's way (our reading of Table 2's "the times that a
  robot goes in the correct path", Sec. 5.6); looser than `success`.
- `start_heading_error` / `start_position_error`: where the exploration image nearest (in
  feature space) to the start view was taken, against the true start pose: place
  recognition where every task begins.
- `spl`: success × ℓ / max(p, ℓ) (Anderson et al. 2018); ℓ the straight-line distance from
  the start to the goal (the arenas are open rooms: a lower bound of the geodesic), p the
  path driven, summed per move as chords.
- `goal_coverage` / `goal_visited`: the exploration's closest approach to the task's goal
  site (m, over the true poses of every exploration image) and whether it came within
  `success_radius`: how much of what the tasks ask the exploration covered (a navigator that
  replays the exploration can only reach where it went).
- `recall_at_1`: views of each place whose localized place holds the nearest node of an
  exploration image taken at that place (`at_place`).
- `map_precision` / `map_recall`: map edges against the one-move transitions exploration
  really made between places (each move's images resolved in the final memory).

`Labels` holds what several scores share (each exploration image's place, the images taken
at each place), computed once per evaluation.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from soiam_jax import graph, localize, memory

Array = jax.Array


@memory._pytree_dataclass
class Labels:
    """Per-evaluation ground truth shared by the scores."""

    place_of_node: Array  # [C] int32 the map place of every memory node (`memory.place_labels`)
    place_of_image: Array  # [N] int32 the map place of every exploration image (its nearest node's)
    at_place: Array  # [P, N] bool: exploration image n was taken at place p (`at_place`)


def at_place(sites: Array, poses: Array, radius: float) -> Array:
    """[P, N] bool: the image with true pose `poses[n]` was taken at place p -- within `radius`
    of its site `sites[p]` (x, y, yaw), facing its block (±0.5 rad)."""
    near = jnp.linalg.norm(poses[None, :, :2] - sites[:, None, :2], axis=-1) <= radius
    facing = jnp.abs(jnp.angle(jnp.exp(1j * (poses[None, :, 2] - sites[:, None, 2])))) <= 0.5
    return near & facing


def labels(places: memory.MemoryState, unit: str, centre: Array, poses: Array, sites: Array,
           radius: float) -> Labels:
    """The shared labels of an evaluation: `centre` [N, D] and `poses` [N, 3] are the
    exploration images' features and true poses, `sites` [P, 3] the places' sites."""
    of_node = memory.place_labels(places, unit)
    return Labels(place_of_node=of_node, place_of_image=of_node[memory.predict(places, centre)[0]],
                  at_place=at_place(sites, poses, radius))


def recall_at_1(places: memory.MemoryState, sigma: float, lab: Labels, queries: Array, query_place: Array) -> Array:
    """Fraction of the place views `queries` [P, Q, D] (of places `query_place` [P, Q]) that
    localize to a place holding an exploration image taken at their place."""
    c = places.capacity
    p = lab.at_place.shape[0]
    contains = jnp.zeros((p, c + 1), bool).at[
        jnp.arange(p)[:, None], jnp.where(lab.at_place, lab.place_of_image[None, :], c)].set(True)[:, :c]
    cluster, _, ok = jax.vmap(lambda x: localize.localize(places, x, sigma, lab.place_of_node))(
        queries.reshape(-1, places.dim))
    hits = ok & contains[query_place.reshape(-1), jnp.maximum(cluster, 0)]
    return jnp.mean(hits.astype(jnp.float32))


def map_quality(the_map: graph.Map, lab: Labels, move_from: Array) -> tuple[Array, Array]:
    """(precision, recall) of the map's edges against exploration's one-move transitions
    (`move_from` [T]: each move's first image); NaN where either set is empty."""
    src, dst = lab.place_of_image[move_from], lab.place_of_image[move_from + 1]
    c = lab.place_of_node.shape[0]
    truth = jnp.zeros((c, c), bool).at[jnp.where(src != dst, src, c), dst].set(True, mode="drop")
    edges = jnp.isfinite(the_map.cost)
    both = jnp.sum(edges & truth)
    precision = jnp.where(jnp.any(edges), both / jnp.maximum(jnp.sum(edges), 1), jnp.nan)
    recall = jnp.where(jnp.any(truth), both / jnp.maximum(jnp.sum(truth), 1), jnp.nan)
    return precision.astype(jnp.float32), recall.astype(jnp.float32)


def toward_goal(final: Array, start: Array, target: Array, sites: Array, radius: float | Array) -> Array:
    """Whether a run ended on the goal's way, from ground truth: the final position (x, y)
    is within `radius` of the goal `target` (a success), or at most half the start's
    distance from it and nearer to it than to any other place's site of `sites` [P, 2]
    (sites within 1 mm of the goal, its own and its other words', do not count as others).
    NaN positions (no baseline) give False."""
    d_goal = jnp.linalg.norm(final - target)
    others = jnp.linalg.norm(sites - final[None, :], axis=-1)
    same_site = jnp.linalg.norm(sites - target[None, :], axis=-1) < 1e-3
    nearest_other = jnp.min(jnp.where(same_site, jnp.inf, others))
    return (d_goal <= radius) | ((d_goal <= 0.5 * jnp.linalg.norm(start - target)) & (d_goal < nearest_other))


def arrival_scores(declared: Array, poses: Array, target: Array, radius: float) -> dict:
    """`success`, `stopped_near` and `false_arrival` of one run: whether it `declared`
    arrival, against whether its last true pose (of [M + 1, 3]) lies within `radius` of the goal."""
    inside = jnp.linalg.norm(poses[-1, :2] - target) <= radius
    return dict(success=declared & inside, stopped_near=~declared & inside, false_arrival=declared & ~inside)


def path_scores(poses: Array, target: Array, radius: float, declared: Array | None = None) -> tuple[Array, Array, Array]:
    """(success, spl, path length) of one run's true poses [M + 1, 3] against its goal (x, y):
    success needs the run to end within `radius` and, given `declared`, to have declared arrival."""
    success = jnp.linalg.norm(poses[-1, :2] - target) <= radius
    if declared is not None:
        success = success & declared
    driven = jnp.sum(jnp.linalg.norm(jnp.diff(poses[:, :2], axis=0), axis=-1))
    shortest = jnp.linalg.norm(poses[0, :2] - target)
    spl = jnp.where(success, shortest / jnp.maximum(jnp.maximum(driven, shortest), 1e-6), 0.0)
    return success, spl, driven


def coverage(shot_poses: Array, target: Array, radius: float) -> tuple[Array, Array]:
    """(closest distance m, within `radius`) of the exploration's true poses `shot_poses`
    [N, 3] to the goal site `target` [2]."""
    closest = jnp.min(jnp.linalg.norm(shot_poses[:, :2] - target, axis=-1))
    return closest, closest <= radius


def start_recognition(start_feature: Array, start_pose: Array, centre: Array, poses: Array) -> tuple[Array, Array]:
    """(|Δyaw| rad, distance m) between the true start pose and the pose of the exploration
    image nearest to the start view in feature space (`centre` [N, D], `poses` [N, 3])."""
    nearest = jnp.argmin(jnp.sum(jnp.square(centre - start_feature), axis=-1))
    heading_error = jnp.abs(jnp.angle(jnp.exp(1j * (poses[nearest, 2] - start_pose[2]))))
    return heading_error, jnp.linalg.norm(poses[nearest, :2] - start_pose[:2])
