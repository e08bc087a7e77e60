"""Input layer for images (paper Sec. 5.2): raw-pixel sub-image windows as feature vectors.

Training takes 20 random 24x24 windows of each 40x40 camera image, testing the centre
window; each window is flattened to a 576-d vector of gray levels. Pure functions of an
image and a PRNG key; vmap them over images.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

Array = jax.Array


def _check(image: Array, size: int) -> None:
    if jnp.ndim(image) != 2 or min(jnp.shape(image)) < size:
        raise ValueError(f"expected a 2-D image at least {size}x{size}, got shape {jnp.shape(image)}")


def window(image: Array, row: Array, col: Array, size: int = 24) -> Array:
    """The size x size window whose top-left pixel is (row, col), flattened [size*size]."""
    _check(image, size)
    return jax.lax.dynamic_slice(image, (row, col), (size, size)).reshape(-1)


def centre_window(image: Array, size: int = 24) -> Array:
    """The test feature: the window at the centre of the image (Sec. 5.2)."""
    _check(image, size)
    h, w = image.shape
    return window(image, (h - size) // 2, (w - size) // 2, size)


def train_windows(key: Array, image: Array, count: int = 20, size: int = 24, spread: int | None = None,
                  include_centre: bool = False) -> Array:
    """The training features: `count` windows at random positions [count, size*size],
    anywhere in the image (the paper), or within `spread` pixels of the centre window;
    with `include_centre` the first one is the centre window itself (the test feature)."""
    _check(image, size)
    h, w = image.shape
    k_row, k_col = jax.random.split(key)
    r0, c0 = (h - size) // 2, (w - size) // 2
    lo_r, hi_r = (0, h - size) if spread is None else (max(0, r0 - spread), min(h - size, r0 + spread))
    lo_c, hi_c = (0, w - size) if spread is None else (max(0, c0 - spread), min(w - size, c0 + spread))
    rows = jax.random.randint(k_row, (count,), lo_r, hi_r + 1)
    cols = jax.random.randint(k_col, (count,), lo_c, hi_c + 1)
    if include_centre:
        rows, cols = rows.at[0].set(r0), cols.at[0].set(c0)
    return jax.vmap(lambda r, c: window(image, r, c, size))(rows, cols)
