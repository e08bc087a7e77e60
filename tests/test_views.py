"""Shift-tolerant view matching (`soiam_jax.views`) against a NumPy loop, and its heading
offset against the simulator's ground truth: a view turned by k pixels' worth of yaw matches
the stored view at the shift that `heading_offset` turns back into that yaw."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from soiam_jax import views
from soiam_jax.world import env


def _reference(window, strips, max_shift, remove_mean=False):
    size, c0 = strips.shape[1], (strips.shape[2] - strips.shape[1]) // 2
    out = np.zeros((strips.shape[0], 2 * max_shift + 1))
    for n in range(strips.shape[0]):
        for j, s in enumerate(range(-max_shift, max_shift + 1)):
            part, w = strips[n, :, c0 + s:c0 + s + size], window
            if remove_mean:
                part, w = part - part.mean(), w - w.mean()
            out[n, j] = np.sqrt(((part - w) ** 2).sum())
    return out


def test_shifted_distances_match_a_numpy_loop():
    rng = np.random.default_rng(0)
    strips = rng.random((5, 24, 40), dtype=np.float32)
    window = strips[3, :, 8 + 5:8 + 5 + 24].copy()  # view 3 seen 5 px off its centre
    got = np.asarray(views.shifted_distances(jnp.asarray(window), jnp.asarray(strips), 8))
    np.testing.assert_allclose(got, _reference(window, strips, 8), rtol=1e-5, atol=1e-5)
    index, shift, dist = views.best_match(jnp.asarray(window.reshape(-1)), jnp.asarray(strips))
    assert (int(index), int(shift), float(dist)) == (3, 5, 0.0)
    valid = jnp.asarray([True, True, True, False, True])
    assert int(views.best_match(jnp.asarray(window), jnp.asarray(strips), valid)[0]) != 3
    with pytest.raises(ValueError, match="need strips at least 42 wide"):
        views.shifted_distances(jnp.asarray(window), jnp.asarray(strips), 9)


def test_mean_removed_distances_match_numpy_and_ignore_a_lighting_offset():
    rng = np.random.default_rng(2)
    strips = rng.random((4, 24, 40), dtype=np.float32)
    window = strips[1, :, 8 - 2:8 - 2 + 24] * 0.8 + 0.1  # view 1, 2 px off, dimmer and offset
    got = np.asarray(views.shifted_distances(jnp.asarray(window), jnp.asarray(strips), 8, remove_mean=True))
    np.testing.assert_allclose(got, _reference(window, strips, 8, remove_mean=True), rtol=1e-4, atol=1e-4)
    brighter = np.asarray(views.shifted_distances(jnp.asarray(window + 0.15), jnp.asarray(strips), 8, remove_mean=True))
    np.testing.assert_allclose(brighter, got, atol=1e-3)  # a uniform offset cancels
    assert np.unravel_index(np.argmin(got), got.shape) == (1, 8 - 2)


def test_heading_offset_recovers_a_turn_seen_by_the_camera():
    """The robot at the centre of the symbols arena, turned by k pixels' worth of yaw from a
    stored view: the best shift gives back the turn within one pixel, and aligning beats
    comparing centre windows (the paper's test feature) by far."""
    world = env.load_world("exp3_symbols")

    def look(yaw):
        state = env.reset_at(world, jax.random.key(0), jnp.asarray([0.02, -0.01, yaw], jnp.float32))
        return env.observe(world, state, jax.random.key(1))

    look = jax.jit(look)
    for yaw0 in (0.3, 2.0):
        stored = views.strip(look(yaw0))[None]
        for k in (-6, -2, 3, 7):
            turned = look(yaw0 + k * views.RAD_PER_PX)
            window = views.strip(turned)[:, 8:32]
            _, shift, dist = views.best_match(window, stored)
            offset = float(views.heading_offset(shift))
            assert abs(offset - k * views.RAD_PER_PX) <= 1.01 * views.RAD_PER_PX, (yaw0, k, int(shift))
            unaligned = float(views.shifted_distances(window, stored, 8)[0, 8])
            assert float(dist) < 0.7 * unaligned, (yaw0, k)
