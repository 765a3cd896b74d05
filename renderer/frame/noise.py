"""Seeded fractal value noise (numpy only), for the terrain's per-seed variation and the assets."""

from __future__ import annotations

import numpy as np


def _fade(t: np.ndarray) -> np.ndarray:
    # quintic: smooth value and slope at cell edges
    faded: np.ndarray = t * t * t * (t * (t * 6 - 15) + 10)
    return faded


def value_noise(
    size: int, cells: float, rng: np.random.Generator, periodic: bool = False
) -> np.ndarray:
    """size×size noise in [-1, 1] with `cells` lattice cells across the square.

    `periodic` makes it tile seamlessly (cells is then rounded to a whole number).
    """
    if periodic:
        cells = max(1, round(cells))
    n = int(np.ceil(cells)) + 2
    lattice = rng.uniform(-1.0, 1.0, (n, n))
    offset = np.zeros(2) if periodic else rng.uniform(0, 1, 2)
    coords = (np.arange(size) + 0.5) / size * cells
    y = coords[:, None] + offset[0]
    x = coords[None, :] + offset[1]
    y0, x0 = np.floor(y).astype(int), np.floor(x).astype(int)
    fy, fx = _fade(y - y0), _fade(x - x0)
    wrap = int(cells) if periodic else n
    y1, x1 = (y0 + 1) % wrap, (x0 + 1) % wrap
    y0, x0 = y0 % wrap, x0 % wrap
    a, b = lattice[y0, x0], lattice[y0, x1]
    c, d = lattice[y1, x0], lattice[y1, x1]
    mixed: np.ndarray = (a + (b - a) * fx) * (1 - fy) + (c + (d - c) * fx) * fy
    return mixed


def fbm(
    size: int,
    frequency: float,
    octaves: int,
    rng: np.random.Generator,
    gain: float = 0.5,
    periodic: bool = False,
) -> np.ndarray:
    """Fractal Brownian motion: octaves of value noise, each twice as fine; result in [-1, 1]."""
    total = np.zeros((size, size))
    amplitude, norm = 1.0, 0.0
    for octave in range(octaves):
        total += amplitude * value_noise(size, frequency * 2.0**octave, rng, periodic)
        norm += amplitude
        amplitude *= gain
    return total / norm
