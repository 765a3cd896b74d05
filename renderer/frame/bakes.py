"""Light baked once per scene from the height field (numpy): where the fixed sun is hidden behind
ridges, how much sky each point of the terrain sees, and how high above the ground the ridges'
shadow reaches (for what flies over it).

The first two march the height field along straight lines and keep the steepest rise seen (a
horizon angle); the sun's shadow marches towards the sun, the occlusion in a ring of directions.
The shadow's height is exact for a height field under a directional sun: a point at height y
over (x, z) sees the sun's centre at elevation e iff y >= S(x, z) = max over t >= 0 of
H((x, z) + t·d) - t·tan(e), d the sun's direction across the ground. Values sit at the height
map's texel centres, so the terrain samples them at its own uv.
"""

from __future__ import annotations

import functools
import io
from collections.abc import Callable
from pathlib import Path

import numpy as np

from renderer.frame.terrain_data import HeightField, height_field
from renderer.resources import cache_path, read_bounded, store
from renderer.scene.model import Terrain

OUTSIDE = -1e9  # the height beyond the map's edge: nothing there rises above anything
MAX_BAKE = 512  # texels per side: a finer map is averaged down (the penumbrae are wider)
OCCLUSION_DIRECTIONS = 12
OCCLUSION_REACH = 0.12  # of the terrain's width: how far a valley wall can hide the sky
NPY_HEADER = 4096  # bytes before a .npy file's data, at most


def _steps(limit: float) -> np.ndarray:
    """Distances in texels: every texel close by, then growing by 4% (a horizon far away needs
    less detail than one at hand; a 2-texel chimney is still met at 50 texels)."""
    near = np.arange(1.0, 33.0)
    far = 32.0 * 1.04 ** np.arange(1, 200)
    steps = np.concatenate([near, far])
    return steps[steps <= limit]


def _shift(padded: np.ndarray, pad: int, dim: int, dy: float, dx: float) -> np.ndarray:
    """The map sampled (bilinear) at every texel + (dy, dx) texels; OUTSIDE beyond the edges."""
    iy, ix = int(np.floor(dy)), int(np.floor(dx))
    fy, fx = np.float32(dy - iy), np.float32(dx - ix)
    r, c = pad + iy, pad + ix
    a = padded[r : r + dim, c : c + dim]
    b = padded[r : r + dim, c + 1 : c + 1 + dim]
    top = a + (b - a) * fx
    a = padded[r + 1 : r + 1 + dim, c : c + dim]
    b = padded[r + 1 : r + 1 + dim, c + 1 : c + 1 + dim]
    bottom = a + (b - a) * fx
    sampled: np.ndarray = top + (bottom - top) * fy
    return sampled


def _padded(heights: np.ndarray, steps: np.ndarray) -> tuple[np.ndarray, int]:
    """The map inside a border of OUTSIDE wide enough for a march of `steps`, and its width."""
    dim = heights.shape[0]
    pad = int(np.ceil(steps.max() if len(steps) else 1)) + 2
    padded = np.full((dim + 2 * pad, dim + 2 * pad), OUTSIDE, dtype=np.float32)
    padded[pad : pad + dim, pad : pad + dim] = heights
    return padded, pad


def max_rise(
    heights: np.ndarray,
    cell: float,
    direction: tuple[float, float],
    steps: np.ndarray,
    stop_below: float = -np.inf,
) -> np.ndarray:
    """The steepest tan(angle) from each texel to the height field along `direction` (dx, dz,
    unit, in texels), over the given distances; -inf where the line leaves the map at once.

    `stop_below`: the march ends once no point further on could rise more steeply than this.
    """
    dim = heights.shape[0]
    padded, pad = _padded(heights, steps)
    span = float(heights.max() - heights.min())
    best = np.full(heights.shape, -np.inf, dtype=np.float32)
    dx, dz = direction
    for s in steps:
        if span / (s * cell) < stop_below:
            break
        rise = (_shift(padded, pad, dim, s * dz, s * dx) - heights) / np.float32(s * cell)
        np.maximum(best, rise, out=best)
    return best


def disc_above(elevation: np.ndarray, radius: float) -> np.ndarray:
    """The visible fraction of a disc of angular `radius` whose centre is `elevation` above a
    straight horizon (radians): 0 set, 1/2 halfway, 1 risen; smooth, the penumbra's profile."""
    t = np.clip(elevation / max(radius, 1e-6), -1.0, 1.0)
    return np.asarray(0.5 + (t * np.sqrt(1.0 - t * t) + np.arcsin(t)) / np.pi)


def _world_heights(field: HeightField) -> tuple[np.ndarray, float]:
    heights = field.heights.astype(np.float32) * np.float32(field.size * field.y_offset)
    dim = heights.shape[0]
    factor = int(np.ceil(dim / MAX_BAKE))
    if factor > 1:
        dim -= dim % factor
        heights = heights[:dim, :dim].reshape(dim // factor, factor, dim // factor, factor)
        heights = heights.mean(axis=(1, 3))
    return np.ascontiguousarray(heights), field.size / heights.shape[0]


def sun_visibility(
    field: HeightField, towards_sun: np.ndarray, angular_radius: float
) -> np.ndarray:
    """The fraction of the sun's disc each texel sees above the ridges between them (0..1)."""
    heights, cell = _world_heights(field)
    towards_sun = np.asarray(towards_sun, dtype=np.float64)
    across = float(np.hypot(towards_sun[0], towards_sun[2]))
    elevation = float(np.arctan2(towards_sun[1], across))
    if across < 1e-9:  # the sun overhead: no ridge hides it
        return np.ones_like(heights)
    direction = (towards_sun[0] / across, towards_sun[2] / across)
    lowest = np.tan(max(elevation - angular_radius, -1.5))
    rise = max_rise(heights, cell, direction, _steps(1.5 * heights.shape[0]), lowest)
    return disc_above(elevation - np.arctan(rise), angular_radius).astype(np.float32)


def shadow_heights(
    field: HeightField, towards_sun: np.ndarray, elevations: tuple[float, ...]
) -> np.ndarray:
    """S(x, z) (world units) for the sun's direction across the ground at each elevation (radians):
    below it a point cannot see a sun that high. Never below the ground itself (t = 0). Marched
    at the distances the ground's own shadow is (_steps), so the two agree."""
    heights, cell = _world_heights(field)
    best = np.repeat(heights[None], len(elevations), axis=0)
    across = float(np.hypot(towards_sun[0], towards_sun[2]))
    if across < 1e-9:  # the sun overhead: no ridge hides it
        return best
    dx, dz = towards_sun[0] / across, towards_sun[2] / across
    dim = heights.shape[0]
    drops = [np.float32(cell * np.tan(min(e, 1.5))) for e in elevations]
    steps = _steps(1.5 * dim)
    padded, pad = _padded(heights, steps)
    top = float(heights.max())
    for s in steps:
        if top - s * min(drops) < best.min():  # nothing further on rises above any S yet
            break
        ahead = _shift(padded, pad, dim, s * dz, s * dx)
        for layer, drop in zip(best, drops, strict=True):
            np.maximum(layer, ahead - np.float32(s) * drop, out=layer)
    return best


def sky_visibility(field: HeightField) -> np.ndarray:
    """The cosine-weighted share of the sky each texel sees past its neighbouring ridges (0..1):
    per direction cos²(horizon angle above the local slope), averaged around the circle."""
    heights, cell = _world_heights(field)
    dim = heights.shape[0]
    # Every texel for the first few, then 25% further each: occlusion is a soft, broad shade.
    steps = np.unique(np.round(1.25 ** np.arange(30), 1))
    steps = steps[steps <= max(2.0, OCCLUSION_REACH * dim)]
    grad_z, grad_x = np.gradient(heights, cell)
    total = np.zeros_like(heights)
    for k in range(OCCLUSION_DIRECTIONS):
        angle = 2 * np.pi * (k + 0.5) / OCCLUSION_DIRECTIONS
        dx, dz = np.cos(angle), np.sin(angle)
        rise = max_rise(heights, cell, (dx, dz), steps)
        slope = grad_x * dx + grad_z * dz  # the tangent plane's own rise that way
        above = np.maximum(np.arctan(rise) - np.arctan(slope), 0.0)
        total += np.cos(above) ** 2
    return np.asarray(total / OCCLUSION_DIRECTIONS, dtype=np.float32)


def cached(
    key: bytes, bake: Callable[[], np.ndarray], shape: tuple[int, ...], dtype: type
) -> np.ndarray:
    """bake() (an array of `shape` and `dtype`), or what an earlier run of the same bake left on
    disk; keyed by `key` and this module's own source (a changed bake never reads an old one).
    The cache is untrusted input: an entry is read only if it is a regular file (not a link,
    nor a FIFO) no bigger than such an array, and used only if it is one; else it is baked
    again and replaced."""
    path = cache_path("bakes", key + Path(__file__).read_bytes(), ".npy")
    size = int(np.prod(shape)) * np.dtype(dtype).itemsize
    try:
        found = np.load(io.BytesIO(read_bounded(path, size + NPY_HEADER)), allow_pickle=False)
        if found.shape == shape and found.dtype == dtype:
            return np.asarray(found)
    except (OSError, ValueError, EOFError):
        pass
    baked = bake()
    buffer = io.BytesIO()
    np.save(buffer, baked, allow_pickle=False)
    store(path, buffer.getvalue())
    return baked


@functools.lru_cache(maxsize=4)
def terrain_light(
    terrain: Terrain,
    seed: int,
    towards_sun: tuple[float, float, float],
    angular_radius: float,
    shadows: bool,
    occlusion: bool,
) -> np.ndarray:
    """dim×dim×4 float32: on the ground, the sun's visible fraction and the sky's (1 where a bake
    is off); above it, the heights over which the whole sun's disc is seen and under which none
    of it is (the shadow height at the disc's lowest and highest edge; OUTSIDE where shadows are
    off). Cached in memory and on disk (the first frame of the next run need not wait)."""
    field = height_field(terrain, seed)

    def bake() -> np.ndarray:
        heights, _ = _world_heights(field)
        sun = sun_visibility(field, np.array(towards_sun), angular_radius) if shadows else None
        sky = sky_visibility(field) if occlusion else None
        ones = np.ones_like(heights)
        layers = [ones if sun is None else sun, ones if sky is None else sky]
        if shadows:
            direction = np.array(towards_sun)
            elevation = float(np.arctan2(direction[1], np.hypot(direction[0], direction[2])))
            edges = (elevation - angular_radius, elevation + angular_radius)
            layers += list(shadow_heights(field, direction, edges))
        else:
            layers += [np.full_like(heights, OUTSIDE)] * 2
        return np.stack(layers, axis=-1)

    if not (shadows or occlusion):
        baked = bake()
    else:
        params = (field.size, field.y_offset, towards_sun, angular_radius, shadows, occlusion)
        dim = _world_heights(field)[0].shape[0]
        key = field.heights.tobytes() + repr(params).encode()
        baked = cached(key, bake, (dim, dim, 4), np.float32)
    baked.setflags(write=False)
    return baked
