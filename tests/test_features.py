"""Sub-image windows (Sec. 5.2) against plain NumPy slicing."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from soiam_jax import features


def test_windows_are_the_numpy_slices():
    image = np.arange(40 * 40, dtype=np.float32).reshape(40, 40)
    np.testing.assert_array_equal(np.asarray(features.centre_window(jnp.asarray(image))), image[8:32, 8:32].ravel())
    wins = np.asarray(features.train_windows(jax.random.key(0), jnp.asarray(image)))
    assert wins.shape == (20, 576)
    for w in wins:  # each is a contiguous 24x24 block: recover its corner from the first pixel
        r, c = divmod(int(w[0]), 40)
        assert r <= 16 and c <= 16
        np.testing.assert_array_equal(w, image[r:r + 24, c:c + 24].ravel())
    assert len({int(w[0]) for w in wins}) > 10  # positions vary
    again = np.asarray(features.train_windows(jax.random.key(0), jnp.asarray(image)))
    np.testing.assert_array_equal(wins, again)


def test_bad_image_is_a_clear_error():
    with pytest.raises(ValueError, match="24x24"):
        features.centre_window(jnp.zeros((20, 40)))
