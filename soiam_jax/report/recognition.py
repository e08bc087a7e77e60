"""How well each place representation recognizes where the robot is, from ground truth.

On the exploration of a protocol (its own images and true poses), views taken at known
poses are matched to the nearest exploration image by a *matcher*, and the pose of that
image (its heading corrected by the matched shift) is compared with the view's:

- start heading: views at the spawn facing anywhere; the heading found within 0.15 rad,
  or a quarter / half turn off (within 0.3 rad of π/2 / π: the look-alike rings of blocks);
- box view: views at each place's site; the image found within 0.1 m;
- other leg's centre view: exploration images at the centre (< 0.05 m) matched among the
  images of the other legs only, heading within 0.15 rad: can the map join the legs?

Matchers: the paper's raw centre window (`views.WINDOW`, no shift), and the same window
against whole stored views over shifts (`views.shifted_distances`).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from soiam_jax import experiment, features, views
from soiam_jax.world import env

MATCHERS = {"raw 24x24 centre window": 0, "best of shifts -8..+8 px, heading corrected": 8}


def _wrap(a):
    return jnp.abs(jnp.angle(jnp.exp(1j * a)))


def _match(window, strips, valid, max_shift):
    """(index, heading offset) of the best exploration image for one window."""
    index, shift, _ = views.best_match(window, strips, valid, max_shift)
    return index, views.heading_offset(shift)


def seed_program(world: env.World, config: experiment.Config, starts: int, per_box: int):
    """jit(vmap over keys) -> per-seed arrays of heading / position errors per matcher."""
    boxes = jnp.asarray([world.places[w] for w in config.guide_plan(world)], jnp.float32)
    spawn = jnp.asarray(world.spawns[0], jnp.float32)

    def one(key):
        k_roll, k_start, k_box, k_obs = jax.random.split(key, 4)
        seen = experiment.rollout(world, config, k_roll)
        legs, n = seen.images.shape[:2]
        strips = jax.vmap(views.strip)(seen.images.reshape((-1,) + seen.images.shape[2:]))
        poses = seen.poses.reshape(-1, 3)
        leg = jnp.repeat(jnp.arange(legs), n)
        yaw = jax.random.uniform(k_start, (starts,), minval=-jnp.pi, maxval=jnp.pi)
        start_poses = jnp.concatenate([jnp.broadcast_to(spawn[:2], (starts, 2)), yaw[:, None]], 1)
        jitter = jax.random.uniform(k_box, (len(boxes) * per_box, 3), minval=-1, maxval=1) * jnp.array([0.02, 0.02, 0.1])
        box_poses = jnp.repeat(boxes, per_box, axis=0) + jitter
        query_poses = jnp.concatenate([start_poses, box_poses])
        states = jax.vmap(lambda k, p: env.reset_at(world, k, p))(jax.random.split(k_obs, len(query_poses)),
                                                                  query_poses)
        images = jax.vmap(lambda s, k: env.observe(world, s, k))(states, jax.random.split(k_obs, len(query_poses)))
        windows = jax.vmap(features.centre_window)(images)
        own = jax.vmap(features.centre_window)(seen.images.reshape((-1,) + seen.images.shape[2:]))
        centre = jnp.linalg.norm(poses[:, :2] - spawn[None, :2], axis=-1) < 0.05
        out = {}
        for name, max_shift in MATCHERS.items():
            everywhere = jnp.ones(poses.shape[0], bool)
            idx, off = jax.vmap(lambda w: _match(w, strips, everywhere, max_shift))(windows)
            est = poses[idx, 2] + off
            out[name] = dict(
                start_heading=_wrap(est[:starts] - query_poses[:starts, 2]),
                box_position=jnp.linalg.norm(poses[idx[starts:], :2] - query_poses[starts:, :2], axis=-1),
            )
            idx_l, off_l = jax.vmap(lambda w, l: _match(w, strips, leg != l, max_shift))(own, leg)
            out[name]["cross_leg_heading"] = jnp.where(centre, _wrap(poses[idx_l, 2] + off_l - poses[:, 2]), jnp.nan)
        return out

    return jax.jit(jax.vmap(one))


def table(errors: dict) -> list[dict]:
    """One row per matcher: the rates of the module doc over every seed's views."""
    rows = []
    for name, e in errors.items():
        start = np.asarray(e["start_heading"]).ravel()
        box = np.asarray(e["box_position"]).ravel()
        cross = np.asarray(e["cross_leg_heading"]).ravel()
        cross = cross[np.isfinite(cross)]
        rows.append(dict(matcher=name, start_views=start.size, start_within=float(np.mean(start <= 0.15)),
                         quarter_alias=float(np.mean(np.abs(start - np.pi / 2) <= 0.3)),
                         half_alias=float(np.mean(np.abs(start - np.pi) <= 0.3)),
                         box_views=box.size, box_within=float(np.mean(box <= 0.1)),
                         centre_views=cross.size, cross_within=float(np.mean(cross <= 0.15))))
    return rows


def markdown(rows: list[dict]) -> str:
    lines = ["| matcher | start heading within 0.15 rad | quarter / half-turn alias | box view -> image within 0.1 m "
             "| other leg's centre view within 0.15 rad |", "|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['matcher']} | {100 * r['start_within']:.1f} % ({r['start_views']}) | "
                     f"{100 * r['quarter_alias']:.1f} % / {100 * r['half_alias']:.1f} % | "
                     f"{100 * r['box_within']:.1f} % ({r['box_views']}) | "
                     f"{100 * r['cross_within']:.1f} % ({r['centre_views']}) |")
    return "\n".join(lines)
