"""The learned place-feature encoder on a synthetic exploration run.

The stream: a 1-D walk around a ring of K places, each a distinct smooth random texture
(40x40, gray levels in [0, 1]); every frame is its place's texture shifted by a few pixels,
with a gray-level offset and pixel noise, and the walk dwells ~4 frames per place.
"""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from soiam_jax import encoder

K = 8  # places on the ring; chance for nearest-neighbour place accuracy is 1 / K
CONFIG = encoder.EncoderConfig(hidden=(128,), batch=64, steps=600)  # small: fast on CPU


def _textures(rng, k, size=40, blur=2.0):
    f = np.fft.fftfreq(size)
    g = np.exp(-2 * (np.pi * blur) ** 2 * (f[:, None] ** 2 + f[None, :] ** 2))
    out = []
    for _ in range(k):
        t = np.real(np.fft.ifft2(np.fft.fft2(rng.standard_normal((size, size))) * g))
        out.append(np.clip(0.5 + 0.18 * (t - t.mean()) / t.std(), 0, 1))
    return np.stack(out)


def _walk(rng, tex, frames, speed=0.25, flip=0.1, shift=4, noise=0.05):
    """Frames [T, 40, 40] float32 in time order and their place labels [T]."""
    pos, vel, ims, place = rng.uniform(0, len(tex)), speed, [], []
    for _ in range(frames):
        vel = -vel if rng.random() < flip else vel
        pos = (pos + vel) % len(tex)
        i = int(pos) % len(tex)
        im = np.roll(tex[i], rng.integers(-shift, shift + 1, 2), axis=(0, 1))
        im = im + rng.uniform(-0.03, 0.03) + noise * rng.standard_normal(im.shape)
        ims.append(np.clip(im, 0, 1))
        place.append(i)
    return np.asarray(ims, np.float32), np.asarray(place)


@pytest.fixture(scope="module")
def stream():
    tex = _textures(np.random.default_rng(0), K)
    train = _walk(np.random.default_rng(1), tex, 240)
    held_out = _walk(np.random.default_rng(2), tex, 160)  # same places, new noise and shifts
    return train, held_out


@pytest.fixture(scope="module")
def trained(stream):
    (frames, _), _ = stream
    return {seed: encoder.train_encoder(jax.random.key(seed), frames, CONFIG) for seed in (0, 1)}


def _random_windows(rng, images, size=24):
    """One 24x24 window per image at a random position, flattened [N, 576] (NumPy: no
    per-op compiles for test data)."""
    r, c = rng.integers(0, images.shape[1] - size + 1, (2, len(images)))
    return np.stack([im[i:i + size, j:j + size].ravel() for im, i, j in zip(images, r, c)])


def _nn_accuracy(gallery, g_place, queries, q_place):
    d = ((queries[:, None] - gallery[None]) ** 2).sum(-1)
    return float((g_place[d.argmin(1)] == q_place).mean())


def test_loss_falls(trained):
    _, losses = trained[0]
    losses = np.asarray(losses)
    assert losses.shape == (CONFIG.steps,) and losses.dtype == np.float32
    assert np.all(np.isfinite(losses))
    first, last = losses[:30].mean(), losses[-30:].mean()
    print(f"loss: first 30 steps {first:.3f}, last 30 {last:.3f}")
    assert last < first - 1.0 and last < 0.8 * first


def test_same_place_features_are_nearest(stream, trained):
    """Held-out frames' random windows, matched to the training frames' centre windows
    (the paper's test feature) by Euclidean nearest neighbour, recover the place."""
    (frames, place), (held, held_place) = stream
    params, _ = trained[0]
    q_win = _random_windows(np.random.default_rng(7), held)
    acc = _nn_accuracy(np.asarray(encoder.encode_images(params, frames)), place,
                       np.asarray(encoder.encode(params, q_win)), held_place)
    raw = _nn_accuracy(frames[:, 8:32, 8:32].reshape(len(frames), -1), place, q_win, held_place)
    print(f"nearest-neighbour place accuracy: encoder {acc:.3f}, raw pixels {raw:.3f}, chance {1 / K:.3f}")
    assert acc >= 0.85  # seeds 0-2 give 0.93-0.94 here
    assert acc > raw + 0.1  # the learned features beat raw windows under shifts


def test_training_is_deterministic_per_key(stream, trained):
    (frames, _), _ = stream
    again, losses = encoder.train_encoder(jax.random.key(0), frames, CONFIG)
    params, ref_losses = trained[0]
    np.testing.assert_array_equal(np.asarray(losses), np.asarray(ref_losses))
    for name in params:
        np.testing.assert_array_equal(np.asarray(again[name]), np.asarray(params[name]))
    other, _ = trained[1]
    assert all(not np.array_equal(np.asarray(other[n]), np.asarray(params[n])) for n in params)


def test_encode_shapes_dtype_and_vmap():
    params = encoder.init_params(jax.random.key(3), CONFIG)
    assert set(params) == {"w0", "b0", "w1", "b1"}
    assert params["w0"].shape == (576, 128) and params["w1"].shape == (128, CONFIG.out_dim)
    assert all(v.dtype == jnp.float32 for v in params.values())
    wins = np.random.default_rng(4).uniform(size=(2, 3, 576)).astype(np.float32)
    z = encoder.encode(params, wins)
    assert z.shape == (2, 3, CONFIG.out_dim) and z.dtype == jnp.float32
    np.testing.assert_allclose(np.linalg.norm(np.asarray(z), axis=-1), 1.0, rtol=1e-5)
    zv = jax.vmap(jax.vmap(lambda w: encoder.encode(params, w)))(wins)
    np.testing.assert_allclose(np.asarray(zv), np.asarray(z), rtol=1e-5, atol=1e-6)
    zj = jax.jit(encoder.encode)(params, wins[0])
    np.testing.assert_allclose(np.asarray(zj), np.asarray(z[0]), rtol=1e-5, atol=1e-6)
    images = np.random.default_rng(5).uniform(size=(4, 40, 40)).astype(np.float32)
    zi = encoder.encode_images(params, images)
    assert zi.shape == (4, CONFIG.out_dim)
    centre = images[:, 8:32, 8:32].reshape(4, 576)  # the paper's test window (Sec. 5.2)
    np.testing.assert_allclose(np.asarray(zi), np.asarray(encoder.encode(params, centre)), rtol=1e-5, atol=1e-6)


def test_bad_inputs_are_clear_errors():
    with pytest.raises(ValueError, match="frames"):
        encoder.train_encoder(jax.random.key(0), jnp.zeros((10, 20, 40)), CONFIG)
    with pytest.raises(ValueError, match="EncoderConfig"):
        dataclasses.replace(CONFIG, batch=1)


def test_plot_loss(tmp_path):
    pytest.importorskip("matplotlib")
    path = encoder.plot_loss(np.linspace(5, 3, 100), tmp_path / "loss.png")
    assert path.stat().st_size > 1000
