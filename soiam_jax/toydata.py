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
