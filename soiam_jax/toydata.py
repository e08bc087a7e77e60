"""Small synthetic data sets with known clusters, for tests, demos and notebooks."""

from __future__ import annotations

import numpy as np


def soinn_2d(seed: int = 0, n: int = 6000, noise: float = 0.05):
    """A 2-D set in the style of SOINN 2006 (Furao & Hasegawa, Fig. 6): two Gaussians, two
    concentric rings and a sinusoid -- five clusters -- plus a fraction `noise` of uniform
    noise over the unit square. Returns (xs [n, 2] float32 in random order, labels [n]
    int32 with 0-4 for the clusters and -1 for noise)."""
    rng = np.random.default_rng(seed)
    n_noise = int(round(noise * n))
    per = np.full(5, (n - n_noise) // 5)
    per[: (n - n_noise) % 5] += 1
    parts = []
    # Two Gaussians, top left.
    for centre in ((0.15, 0.78), (0.38, 0.78)):
        parts.append(rng.normal(centre, 0.035, (per[len(parts)], 2)))
    # Two concentric rings, top right.
    for radius in (0.18, 0.09):
        k = per[len(parts)]
        angle = rng.uniform(0, 2 * np.pi, k)
        r = radius + rng.uniform(-0.012, 0.012, k)
        parts.append(np.stack([0.74 + r * np.cos(angle), 0.74 + r * np.sin(angle)], axis=1))
    # A sinusoid along the bottom.
    k = per[len(parts)]
    u = rng.uniform(0.05, 0.95, k)
    parts.append(np.stack([u, 0.25 + 0.12 * np.sin(4 * np.pi * u) + rng.uniform(-0.015, 0.015, k)], axis=1))
    parts.append(rng.uniform(0, 1, (n_noise, 2)))
    xs = np.concatenate(parts).astype(np.float32)
    labels = np.concatenate([np.full(len(p), i if i < 5 else -1) for i, p in enumerate(parts)]).astype(np.int32)
    order = rng.permutation(n)
    return xs[order], labels[order]


def photo_windows(seed: int = 0, n: int = 4000, places: int = 10, size: int = 40, window: int = 24,
                  noise: float = 0.02):
    """Inputs shaped like the paper's (Sec. 5.2) without a simulator: `places` grayscale
    size x size crops of the two photographs bundled with scikit-learn stand for camera
    images; each input is a random window x window sub-image of one of them plus Gaussian
    noise, flattened (576-d for 24 x 24). Returns (xs [n, window**2] float32 in [0, 1],
    place [n] int32)."""
    from sklearn.datasets import load_sample_images

    rng = np.random.default_rng(seed)
    photos = [img.mean(axis=2) / 255.0 for img in load_sample_images().images]
    crops = []
    for k in range(places):
        photo = photos[k % len(photos)]
        r, c = rng.integers(0, photo.shape[0] - size), rng.integers(0, photo.shape[1] - size)
        crops.append(photo[r:r + size, c:c + size])
    place = rng.integers(0, places, n).astype(np.int32)
    rows, cols = rng.integers(0, size - window + 1, (2, n))
    xs = np.stack([crops[p][r:r + window, c:c + window] for p, r, c in zip(place, rows, cols)])
    xs = xs.reshape(n, -1) + noise * rng.standard_normal((n, window * window))
    return np.clip(xs, 0.0, 1.0).astype(np.float32), place


RING_CW, RING_CCW = np.array([1.0, -1.0]), np.array([-1.0, 1.0])  # (L, R): right, left turn


def ring_places(seed: int = 0, places: int = 12) -> np.ndarray:
    """Features of `places` places on a ring [places, 4]: neighbours 2.6 apart, with two
    random extra coordinates (a stand-in for images when no simulator is needed)."""
    rng = np.random.default_rng(seed)
    angle = 2 * np.pi * np.arange(places) / places
    return np.stack([5 * np.cos(angle), 5 * np.sin(angle), rng.normal(0, 1, places), rng.normal(0, 1, places)], 1)


def ring_walk(rng: np.random.Generator, protos: np.ndarray, arc, moves: int, windows: int = 8,
              noise: float = 0.1):
    """A random walk along `arc` (place indices in ring order) that turns right (RING_CW) to
    go to the next place and left (RING_CCW) to go back. Per move: the noisy windows of the
    image before [windows, D], the (L, R) action [2] and the windows after. float32."""
    k = len(arc) // 2
    before, actions, after = [], [], []
    for _ in range(moves):
        step = rng.choice([-1, 1]) if 0 < k < len(arc) - 1 else (1 if k == 0 else -1)
        before.append(protos[arc[k]] + noise * rng.standard_normal((windows, protos.shape[1])))
        actions.append((RING_CW if step == 1 else RING_CCW) + 0.02 * rng.standard_normal(2))
        k += step
        after.append(protos[arc[k]] + noise * rng.standard_normal((windows, protos.shape[1])))
    return tuple(np.asarray(v, np.float32) for v in (before, actions, after))
