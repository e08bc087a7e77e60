"""What the navigator sees: the camera, or perfect place recognition (an ablation).

`oracle_view` replaces the camera's centre window by that of the exploration image taken
nearest to the robot's true pose, i.e. perfect place recognition while navigating, so that
failures of recognition and failures of the learned map and its actions can be told apart
(the map is still the one learned from the camera). Not the paper; off by default.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

Array = jax.Array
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
