"""Views that tolerate a turn: a test window matched against whole stored views over
horizontal shifts, the best shift giving the heading offset (RatSLAM's view templates).

The paper localizes by the raw 24 × 24 centre window (Sec. 5.2), which decorrelates within a
few hundredths of a radian of yaw: the same place seen a little turned is another place. A
*strip* keeps the stored image's centre rows over its whole width; comparing the test
window with the strip's window `shift` pixels off the centre finds the view of the same
place at a slightly different heading, and `heading_offset(shift)` says by how much
(one pixel is `RAD_PER_PX` at the image centre: 45° over 40 pixels).
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp

Array = jax.Array
WINDOW = 24  # the paper's test window (Sec. 5.2)
RAD_PER_PX = math.atan(math.tan(math.radians(45.0) / 2) / 20)  # the e-puck eye: fovy 45°, 40 pixels wide


def strip(image: Array, size: int = WINDOW) -> Array:
    """The `size` centre rows of an image over its whole width [size, W]: a stored view."""
    h = image.shape[0]
    return jax.lax.dynamic_slice_in_dim(image, (h - size) // 2, size, axis=0)


def shifts(max_shift: int) -> Array:
    """The shifts tried, -max_shift .. max_shift pixels."""
    return jnp.arange(-max_shift, max_shift + 1)


def shifted_distances(window: Array, strips: Array, max_shift: int = 8, remove_mean: bool = False) -> Array:
    """[N, 2 max_shift + 1] Euclidean distance of the test `window` [size, size] (or its
    flat form) to the window of each stored strip [N, size, W] centred `s` pixels off the
    strip's centre, for s = -max_shift .. max_shift. With `remove_mean`, each window's own
    mean gray level is subtracted first: a uniform lighting change no longer moves a view."""
    size = strips.shape[1]
    window = window.reshape(size, size)
    c0 = (strips.shape[2] - size) // 2
    if c0 - max_shift < 0 or c0 + max_shift + size > strips.shape[2]:
        raise ValueError(f"shifts up to {max_shift} px need strips at least {size + 2 * max_shift} wide")

    columns = jnp.sum(strips, axis=1) if remove_mean else None  # [N, W]: a window's sum is a run of column sums
    total = jnp.sum(window)

    def at(s):
        part = jax.lax.dynamic_slice_in_dim(strips, c0 + s, size, axis=2)
        squared = jnp.sum(jnp.square(part - window[None]), axis=(1, 2))
        if remove_mean:  # |d - mean(d)|^2 = |d|^2 - (sum d)^2 / n
            summed = jnp.sum(jax.lax.dynamic_slice_in_dim(columns, c0 + s, size, axis=1), axis=1) - total
            squared = jnp.maximum(squared - jnp.square(summed) / (size * size), 0.0)
        return jnp.sqrt(squared)

    return jax.vmap(at, out_axes=1)(shifts(max_shift))


def best_match(window: Array, strips: Array, valid: Array | None = None, max_shift: int = 8
               ) -> tuple[Array, Array, Array]:
    """(view index, shift in pixels, distance) of the stored view nearest to `window` over
    every shift; `valid` [N] bool restricts the search (e.g. to filled slots)."""
    d = shifted_distances(window, strips, max_shift)
    best_shift = jnp.argmin(d, axis=1)
    best = jnp.min(d, axis=1)
    if valid is not None:
        best = jnp.where(valid, best, jnp.inf)
    index = jnp.argmin(best)
    return index, best_shift[index] - max_shift, best[index]


def heading_offset(shift: Array) -> Array:
    """The test view's heading minus the stored view's (rad, counter-clockwise positive) when
    it matches at `shift` pixels: the eye's image runs from the robot's left to its right,
    so a view turned left shows the scene further right, matched at a negative shift."""
    return -shift * RAD_PER_PX
