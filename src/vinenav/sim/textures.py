"""Procedural textures (seeded numpy + OpenCV drawing): soil, leaves, bark, wood, reflective tape.

Every image is generated from its own :class:`numpy.random.Generator`, so a pool of variants of
one material never repeats a tile. Images are RGB ``uint8`` arrays (H, W, 3), row 0 at the top.
Textures carry fine detail (pebbles, leaf edges, bark cracks) so that camera frames give the
visual odometry real corners to track.
"""

from __future__ import annotations

import cv2
import numpy as np
from numpy.typing import NDArray

Image = NDArray[np.uint8]


def fractal_noise(rng: np.random.Generator, size: int, octaves: int = 7) -> NDArray[np.float32]:
    """Smooth value noise in [0, 1], (size, size): octaves of random grids, cubic-upsampled."""
    out = np.zeros((size, size), np.float32)
    weight_sum = 0.0
    for octave in range(1, octaves + 1):
        cells = min(2**octave, size)
        grid = rng.random((cells + 1, cells + 1)).astype(np.float32)
        layer = cv2.resize(grid, (size, size), interpolation=cv2.INTER_CUBIC)
        weight = 0.6**octave
        out += weight * layer
        weight_sum += weight
    out /= weight_sum
    lo, hi = float(out.min()), float(out.max())
    return (out - lo) / max(hi - lo, 1e-6)


def _tint(
    gray: NDArray[np.float32], dark: tuple[int, int, int], light: tuple[int, int, int]
) -> Image:
    dark_a = np.asarray(dark, np.float32)
    span = np.asarray(light, np.float32) - dark_a
    rgb = dark_a + gray[..., None].astype(np.float32) * span
    return np.clip(rgb, 0.0, 255.0).astype(np.uint8)


def soil(rng: np.random.Generator, size: int = 512) -> Image:
    """Dry vineyard soil: mottled brown with pebbles and clods of random size and shade."""
    base = 0.65 * fractal_noise(rng, size) + 0.35 * rng.random((size, size), np.float32)
    img = _tint(base, (70, 50, 32), (170, 135, 100))
    n_stones = size * size // 250
    centres = rng.integers(0, size, (n_stones, 2))
    radii = rng.integers(1, 5, n_stones)
    shades = rng.integers(60, 230, n_stones)
    for (x, y), r, s in zip(centres, radii, shades, strict=True):
        colour = (int(s), int(s * 0.85), int(s * 0.7))
        cv2.circle(img, (int(x), int(y)), int(r), colour, -1, lineType=cv2.LINE_8)
    return img


def leaves(rng: np.random.Generator, size: int = 512) -> Image:
    """Foliage: overlapping leaf ellipses in many greens over a dark background."""
    img = _tint(fractal_noise(rng, size), (15, 40, 10), (45, 90, 30))
    n_leaves = size * size // 90
    centres = rng.integers(0, size, (n_leaves, 2))
    axes = rng.integers(3, 11, (n_leaves, 2))
    angles = rng.uniform(0.0, 180.0, n_leaves)
    greens = rng.uniform(0.25, 1.0, n_leaves)
    for (x, y), (a, b), ang, g in zip(centres, axes, angles, greens, strict=True):
        colour = (int(40 + 60 * g), int(70 + 130 * g), int(15 + 40 * g))
        cv2.ellipse(img, (int(x), int(y)), (int(a), int(b)), float(ang), 0.0, 360.0, colour, -1)
    return img


def _streaks(rng: np.random.Generator, size: int, dark: tuple[int, int, int],
             light: tuple[int, int, int], cracks: int) -> Image:  # fmt: skip
    """Vertical grain (stretched noise) with dark cracks: bark and weathered wood."""
    grain = cv2.resize(
        fractal_noise(rng, size // 8 * 8, 6)[::8, :], (size, size), interpolation=cv2.INTER_LINEAR
    )
    img = _tint(0.7 * grain + 0.3 * rng.random((size, size), np.float32), dark, light)
    for _ in range(cracks):
        x = int(rng.integers(0, size))
        y0 = int(rng.integers(0, size))
        length = int(rng.integers(size // 16, size // 3))
        wobble = int(rng.integers(-6, 7))
        cv2.line(img, (x, y0), (x + wobble, y0 + length), (25, 18, 12), int(rng.integers(1, 3)))
    return img


def bark(rng: np.random.Generator, size: int = 256) -> Image:
    """Vine trunk bark: dark brown grain with many cracks."""
    return _streaks(rng, size, (45, 30, 20), (120, 90, 60), cracks=size // 2)


def wood(rng: np.random.Generator, size: int = 256) -> Image:
    """Trellis post: grey weathered wood."""
    return _streaks(rng, size, (80, 75, 65), (170, 160, 140), cracks=size // 6)


def tape(rng: np.random.Generator, size: int = 256) -> Image:
    """Retro-reflective tape in white and red bands (thesis §6), with slight sheen noise."""
    rows = np.arange(size)[:, None]
    band = (rows // max(size // 8, 1)) % 2 == 0
    img = np.where(band[..., None], np.array([235, 235, 235]), np.array([200, 30, 30]))
    sheen = rng.normal(0.0, 8.0, (size, size, 1))
    return np.clip(img + sheen, 0, 255).astype(np.uint8)


GENERATORS = {"soil": soil, "leaves": leaves, "bark": bark, "wood": wood, "tape": tape}
