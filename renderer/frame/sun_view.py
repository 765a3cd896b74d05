"""The sun's view of the balloons (numpy): the orthographic projection the balloons' shadow map is
rendered with, fitted each frame around the balloons so that its texels are spent on them.

Only the balloons cast into the map (the ridges' shadows are baked, renderer/frame/bakes.py), so the
map covers their bounding spheres across the sun's rays and, along them, reaches from the
nearest balloon to the farthest point of the terrain that could lie in their shadow.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from renderer.frame.camera import look_at
from renderer.frame.geometry import mouth_y

BASKET_BELOW_MOUTH = 0.72  # envelope radii from the mouth to the basket's floor (geometry.py)
MAX_PENUMBRA = 24  # texels: the widest the shadow filter reaches (glsl/shadows.glsl)
CASTER_CELL = 16  # texels of the shadow map a side per cell of its casters' grid


@dataclass(frozen=True)
class SunView:
    matrix: np.ndarray  # 4×4 world → clip space of the map (x, y, z each in [-1, 1])
    texel: float  # one texel, world units (texels are square)
    depth: float  # world units from the near plane (depth 0) to the far one (depth 1)


def balloon_spheres(
    positions: np.ndarray, size: np.ndarray, stretch: float
) -> tuple[np.ndarray, np.ndarray]:
    """A sphere around each balloon's envelope, rigging and basket: (centres, radii)."""
    bottom = mouth_y(stretch) - BASKET_BELOW_MOUTH  # envelope radii below the centre
    offset = 0.5 * (1.0 + bottom)  # the span [bottom, 1] around its middle
    centres = positions + np.outer(size, [0.0, offset, 0.0])
    radii = size * max(0.5 * (1.0 - bottom), np.hypot(1.0, offset))
    return centres, radii


def fit_sun_view(
    towards_sun: np.ndarray,
    centres: np.ndarray,
    radii: np.ndarray,
    ground: np.ndarray,
    resolution: int,
) -> SunView:
    """An orthographic view along the sun's rays around the casters (spheres) and down to the
    ground's corners (8 points bounding the terrain), with a texel of margin on every side."""
    towards_sun = towards_sun / np.linalg.norm(towards_sun)
    up = (0.0, 1.0, 0.0) if abs(towards_sun[1]) < 0.99 else (0.0, 0.0, 1.0)
    middle = centres.mean(axis=0)
    view = look_at(middle + towards_sun, middle, up)  # looking down the rays
    casters = (np.c_[centres, np.ones(len(centres))] @ view.T)[:, :3]
    low = (casters[:, :2] - radii[:, None]).min(axis=0)
    high = (casters[:, :2] + radii[:, None]).max(axis=0)
    half = 0.5 * float((high - low).max()) * (1.0 + 4.0 / resolution)
    mid = 0.5 * (low + high)
    near = float((-casters[:, 2] - radii).min())  # view space looks down -z
    receivers = (np.c_[ground, np.ones(len(ground))] @ view.T)[:, 2]
    far = max(float(-receivers.min()), float((-casters[:, 2] + radii).max())) + 1.0
    ortho = np.identity(4)
    ortho[0, 0] = ortho[1, 1] = 1.0 / half
    ortho[0, 3], ortho[1, 3] = -mid[0] / half, -mid[1] / half
    ortho[2, 2] = -2.0 / (far - near)
    ortho[2, 3] = -(far + near) / (far - near)
    return SunView(ortho @ view, 2.0 * half / resolution, far - near)


def terrain_corners(size: float, top: float) -> np.ndarray:
    """The 8 corners of the box the terrain lies in."""
    s = 0.5 * size
    return np.array([[x, y, z] for x in (-s, s) for y in (0.0, top) for z in (-s, s)])


def caster_cells(resolution: int) -> int:
    """Cells a side of the casters' grid over a shadow map of `resolution` texels a side."""
    return -(-resolution // CASTER_CELL)


def nearest_casters(
    to_map: np.ndarray, view: SunView, centres: np.ndarray, radii: np.ndarray, resolution: int
) -> np.ndarray:
    """cells×cells float32 over the shadow map: the least depth (in the map's units, 0 at the
    near plane, 1 at the far) of any caster whose bounding sphere, widened by the filter's reach,
    touches the cell; +inf where none does. A point no farther from the sun than its cell's value
    finds no blocker in the map, so its filter can be skipped with the same result.

    `to_map`: world → (u, v, depth) of the map, each in [0, 1] (the matrix the shaders use).
    """
    cells = caster_cells(resolution)
    nearest = np.full((cells, cells), np.inf, dtype=np.float32)
    mapped = np.c_[centres, np.ones(len(centres))] @ to_map.T
    # Bilinear compared taps reach a texel beyond their centre.
    reach = radii / (view.texel * resolution) + (MAX_PENUMBRA + 1.0) / resolution
    low = np.clip(np.floor((mapped[:, :2] - reach[:, None]) * cells), 0, cells).astype(int)
    high = np.clip(np.floor((mapped[:, :2] + reach[:, None]) * cells) + 1, 0, cells).astype(int)
    depth = mapped[:, 2] - radii / view.depth
    for (u0, v0), (u1, v1), d in zip(low, high, depth, strict=True):
        block = nearest[v0:v1, u0:u1]  # rows along v
        np.minimum(block, d, out=block)
    return nearest
