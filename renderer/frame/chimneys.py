"""Fairy chimneys (numpy): a tapered tuff column under a wider, darker cap, one mesh drawn once per
chimney in one of three shapes, and where the seed stands them: in clusters on the valley's lower
slopes, where erosion leaves them, from a couple of units to over eight tall.

The shapes (KINDS; glsl/chimney.vert reshapes the one mesh): a tuff cone (no cap, pointed), a
column under a basalt cap, and a "mushroom", a slender stem under a broad cap.

The mesh is a unit chimney on (0, 0, 0) (height 1, the column's foot of radius 1, sunk a little
below the ground so that a slope never shows its base); each chimney scales it by its height
and foot radius. Rows of (position xyz, normal xyz, cap): cap 1 on the cap, 0 on the column.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from renderer.frame.geometry import Mesh
from renderer.frame.terrain_data import HeightField

CHIMNEY_STREAM = 131  # the seed's stream for chimneys (terrain noise: 101)
COUNT = 80
# The profile, (radius, height) from the foot up: the column tapers from its sunk foot to its
# neck, the cap overhangs it (rim wider than the neck), and closes in a low dome.
COLUMN = ((1.0, -0.25), (0.92, 0.3), (0.72, 0.62), (0.5, 0.84))  # the foot sunk by 1/4
CAP = ((0.5, 0.84), (0.88, 0.86), (0.9, 0.9), (0.55, 1.0), (0.2, 1.1), (0.0, 1.13))
HEIGHT = (0.008, 0.05)  # of the terrain's width, drawn log-uniform: 1.4-8.5 units (6x)
KINDS = ("cone", "column", "mushroom")
KIND_SHARES = (0.35, 0.4, 0.25)
CLUSTERS = 12  # groups the chimneys stand in, each around a seeded spot of the lower slopes
SPREAD = 0.015  # a cluster's spread (standard deviation), of the terrain's width: 2.6 units
FOOT = (0.17, 0.24)  # foot radius, of the height
LOWER_SLOPES = (0.12, 0.5)  # the band of the map's heights (quantiles) they stand in
SLOPE = (0.08, 0.9)  # rise over run: off the flat fields, not on cliffs
SPACING = 1.3  # between feet, in foot radii (theirs summed): a cluster's may nearly touch


def _bands(profile: tuple[tuple[float, float], ...], sides: int, cap: float) -> list[np.ndarray]:
    """One band of quads per profile segment, each with its own normals (the profile's corners
    stay crisp; around the axis the normals are smooth)."""
    theta = np.linspace(0.0, 2.0 * np.pi, sides + 1)
    c, s = np.cos(theta), np.sin(theta)
    bands = []
    for (r0, y0), (r1, y1) in zip(profile, profile[1:], strict=False):
        n_r, n_y = y1 - y0, r0 - r1  # the segment's outward normal in (radius, height)
        length = np.hypot(n_r, n_y)
        n_r, n_y = n_r / length, n_y / length
        rows = []
        for r, y in ((r0, y0), (r1, y1)):
            rows.append(np.stack([r * c, np.full_like(c, y), r * s, n_r * c, np.full_like(c, n_y),
                                  n_r * s, np.full_like(c, cap)], axis=1))  # fmt: skip
        bands.append(np.stack(rows))  # (2, sides + 1, 7)
    return bands


def chimney_mesh(sides: int = 16) -> Mesh:
    """The unit chimney: column and cap bands, counter-clockwise seen from outside."""
    vertices: list[np.ndarray] = []
    indices: list[np.ndarray] = []
    for band in _bands(COLUMN, sides, 0.0) + _bands(CAP, sides, 1.0):
        first = sum(len(v) for v in vertices)
        vertices.append(band.reshape(-1, 7))
        k = np.arange(sides)
        a, b = first + k, first + k + 1  # the lower ring
        c, d = a + sides + 1, b + sides + 1  # the upper ring
        indices.append(np.stack([a, c, b, b, c, d], axis=1).ravel())
    return Mesh(
        np.concatenate(vertices).astype(np.float32),
        np.concatenate(indices).astype(np.uint32),
        ("in_position:3", "in_normal:3", "in_cap:1"),
    )


@dataclass(frozen=True)
class Chimneys:
    base: np.ndarray  # (n, 3) world: the foot's centre, sunk below the ground
    height: np.ndarray  # (n,) world units, from the base to the cap's top
    foot: np.ndarray  # (n,) the foot's radius, world units
    yaw: np.ndarray  # (n,) radians: each turned its own way
    kind: np.ndarray | None = None  # (n,) index into KINDS; None: all capped columns

    @property
    def kinds(self) -> np.ndarray:
        return np.ones(len(self.height), int) if self.kind is None else self.kind


def _slope(field: HeightField, x: np.ndarray, z: np.ndarray) -> np.ndarray:
    e = field.size / field.dim
    gx = field.world_height(x + e, z) - field.world_height(x - e, z)
    gz = field.world_height(x, z + e) - field.world_height(x, z - e)
    slope: np.ndarray = np.hypot(gx, gz) / (2 * e)
    return slope


def place_chimneys(field: HeightField, seed: int, count: int = COUNT) -> Chimneys:
    """Up to `count` chimneys, seeded: candidates drawn in CLUSTERS groups around spots of the
    lower slopes, kept where the ground lies in the lower slopes' band of heights and is neither
    flat nor a cliff, at least SPACING apart, each standing on the lowest ground under its foot."""
    rng = np.random.default_rng([seed, CHIMNEY_STREAM])
    tries = 40 * count
    world = field.heights * np.float32(field.size * field.y_offset)
    low, high = np.quantile(world, LOWER_SLOPES)

    def fitting(x: np.ndarray, z: np.ndarray) -> np.ndarray:
        ground, slope = field.world_height(x, z), _slope(field, x, z)
        inside = (np.abs(x) <= 0.46 * field.size) & (np.abs(z) <= 0.46 * field.size)
        band = (ground >= low) & (ground <= high)
        return np.asarray(inside & band & (slope >= SLOPE[0]) & (slope <= SLOPE[1]))

    spots = rng.uniform(-0.46, 0.46, (2, tries)) * field.size
    spots = spots[:, fitting(*spots)][:, :CLUSTERS]
    member = rng.integers(0, max(spots.shape[1], 1), tries)
    spread = rng.normal(0.0, SPREAD * field.size, (2, tries))
    x, z = (spots[:, member] + spread) if spots.shape[1] else spread
    height = np.exp(rng.uniform(np.log(HEIGHT[0]), np.log(HEIGHT[1]), tries)) * field.size
    foot = rng.uniform(*FOOT, tries) * height
    yaw = rng.uniform(0.0, 2.0 * np.pi, tries)
    kind = np.searchsorted(np.cumsum(KIND_SHARES), rng.uniform(0.0, 1.0, tries), side="right")
    ground = field.world_height(x, z)
    chosen: list[int] = []
    for i in np.flatnonzero(fitting(x, z)):
        if len(chosen) == count:
            break
        if chosen:
            apart = np.hypot(x[chosen] - x[i], z[chosen] - z[i])
            if (apart < SPACING * (foot[chosen] + foot[i])).any():
                continue
        chosen.append(int(i))
    pick = np.array(chosen, dtype=int)
    angles = np.linspace(0.0, 2.0 * np.pi, 8, endpoint=False)
    around = [field.world_height(x[pick] + foot[pick] * np.cos(a), z[pick] + foot[pick] * np.sin(a))
              for a in angles]  # fmt: skip
    lowest = np.minimum(ground[pick], np.min(around, axis=0)) if len(pick) else ground[pick]
    base = np.stack([x[pick], lowest, z[pick]], axis=1)  # the mesh's foot sinks below it
    return Chimneys(base, height[pick], foot[pick], yaw[pick], np.minimum(kind[pick], 2))
