"""Posters for procedural arenas: a 128x128 gray picture from an integer key.

A poster is a smooth random background with a few shapes on it (ellipses, rotated
rectangles, patches of stripes), each of its own gray level, so that two posters differ
at every scale the robot's 40-pixel camera sees, as the paper's photo blocks do (Sec. 5.3).
Keys come from `soiam_jax.splits` (train and test keys are disjoint, so a test arena shows
posters the train split never shows). Pure NumPy on the host, the same bytes for a key on
every machine with the same NumPy; `png` writes one as a grayscale PNG for MuJoCo.
"""

from __future__ import annotations

import struct
import zlib

import numpy as np

SIZE = 128  # texels a side, as the photos in scenes/textures
_SALT = 0x7E47  # keeps poster streams apart from the arena layouts' streams


def poster(key: int, size: int = SIZE) -> np.ndarray:
    """[size, size] uint8: the poster of `key`."""
    rng = np.random.default_rng([_SALT, int(key)])
    y, x = np.mgrid[0:size, 0:size].astype(np.float64) / size
    image = _smooth_noise(rng, size, cycles=rng.uniform(1.5, 5.0))
    image = rng.uniform(0.25, 0.75) + rng.uniform(0.1, 0.3) * image
    for _ in range(int(rng.integers(3, 9))):
        kind = rng.integers(3)
        cx, cy = rng.uniform(0.05, 0.95, 2)
        a, b = rng.uniform(0.06, 0.32, 2)
        angle = rng.uniform(0, np.pi)
        u = (x - cx) * np.cos(angle) + (y - cy) * np.sin(angle)
        v = -(x - cx) * np.sin(angle) + (y - cy) * np.cos(angle)
        if kind == 0:  # ellipse
            mask = (u / a) ** 2 + (v / b) ** 2 <= 1.0
        elif kind == 1:  # rectangle
            mask = (np.abs(u) <= a) & (np.abs(v) <= b)
        else:  # a disc of stripes
            mask = (u / a) ** 2 + (v / a) ** 2 <= 1.0
            stripes = np.sin(2 * np.pi * u * rng.uniform(6, 16)) > 0
            mask &= stripes
        image = np.where(mask, rng.uniform(0.0, 1.0), image)
    return np.clip(np.round(image * 255), 0, 255).astype(np.uint8)


def _smooth_noise(rng: np.random.Generator, size: int, cycles: float) -> np.ndarray:
    """White noise low-passed to about `cycles` cycles across the picture, scaled to [-1, 1]."""
    spectrum = np.fft.fft2(rng.standard_normal((size, size)))
    f = np.fft.fftfreq(size) * size
    radius = np.hypot(f[:, None], f[None, :])
    field = np.real(np.fft.ifft2(spectrum * np.exp(-(radius / cycles) ** 2)))
    return field / max(np.abs(field).max(), 1e-9)


def png(image: np.ndarray) -> bytes:
    """An [H, W] uint8 picture as an 8-bit grayscale PNG (no metadata)."""
    image = np.ascontiguousarray(image, np.uint8)
    if image.ndim != 2:
        raise ValueError(f"png needs an [H, W] uint8 picture, got shape {image.shape}")
    h, w = image.shape
    rows = b"".join(b"\x00" + image[r].tobytes() for r in range(h))

    def chunk(tag: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + tag + data + struct.pack(">I", zlib.crc32(tag + data) & 0xFFFFFFFF)

    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 0, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(rows, 9)) + chunk(b"IEND", b""))
