"""The terrain's height map on the CPU: the base map plus the seeded noise, and sampling it."""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from renderer.frame.noise import fbm
from renderer.scene.images import check_heights, load_image, require_square
from renderer.scene.model import Noise, Terrain

NOISE_STREAM = 101


def read_heightmap(path: str) -> np.ndarray:
    """A square grayscale image (8 or 16 bit, or floats from 0 to 1) as float32 in [0, 1];
    colour images use red."""
    image = load_image(path, "terrain.heightmap")
    require_square(image, path, "terrain.heightmap")
    check_heights(image, path, "terrain.heightmap")
    if image.mode == "F":
        heights = np.asarray(image, dtype=np.float64)
    elif image.mode in ("I;16", "I;16B", "I;16L", "I"):
        array = np.asarray(image, dtype=np.float64)
        scale = 65535.0 if array.max() > 255 or image.mode.startswith("I;16") else 255.0
        heights = array / scale
    else:
        red = image.convert("RGB").getchannel("R")  # one channel to floats, not three
        heights = np.asarray(red, dtype=np.float64) / 255.0
    return np.clip(heights, 0.0, 1.0).astype(np.float32)


@functools.lru_cache(maxsize=8)
def _combined(path: str, seed: int, noise: Noise) -> np.ndarray:
    base = read_heightmap(path)
    if noise.amplitude == 0:
        return base
    rng = np.random.default_rng([seed, NOISE_STREAM])
    extra = fbm(base.shape[0], noise.frequency, noise.octaves, rng)
    combined: np.ndarray = np.clip(base + noise.amplitude * extra, 0.0, 1.0).astype(np.float32)
    combined.setflags(write=False)
    return combined


@dataclass(frozen=True)
class HeightField:
    """Heights in height-map units (row = v, column = u), and the world placement of the plane."""

    heights: np.ndarray
    size: float
    y_offset: float

    @property
    def dim(self) -> int:
        return int(self.heights.shape[0])

    def sample_uv(self, u: ArrayLike, v: ArrayLike) -> np.ndarray:
        """Bilinear, clamp-to-edge: what GL's linear filter returns for texture(height_map, uv)."""
        h, dim = self.heights, self.dim
        x = np.clip(np.asarray(u, dtype=np.float64) * dim - 0.5, 0, dim - 1)
        y = np.clip(np.asarray(v, dtype=np.float64) * dim - 0.5, 0, dim - 1)
        x0 = np.minimum(np.floor(x).astype(int), dim - 2)
        y0 = np.minimum(np.floor(y).astype(int), dim - 2)
        fx, fy = x - x0, y - y0
        top = h[y0, x0] * (1 - fx) + h[y0, x0 + 1] * fx
        bottom = h[y0 + 1, x0] * (1 - fx) + h[y0 + 1, x0 + 1] * fx
        height: np.ndarray = top * (1 - fy) + bottom * fy
        return height

    def world_height(self, x: ArrayLike, z: ArrayLike) -> np.ndarray:
        """World y of the terrain surface above world (x, z)."""
        u = np.asarray(x) / self.size + 0.5
        v = np.asarray(z) / self.size + 0.5
        return np.asarray(self.size * self.y_offset * self.sample_uv(u, v))

    def height_at(self) -> Callable[[float, float], float]:
        """world_height for one point in plain floats: the same arithmetic in the same order,
        a hundred times cheaper than numpy on scalars (the physics step asks every 1/120 s)."""
        h = np.ascontiguousarray(self.heights, dtype=np.float32).ravel().data
        size, scale, dim = self.size, self.size * self.y_offset, self.dim
        last, inner = dim - 1, dim - 2
        floor_ = math.floor

        def height(x: float, z: float) -> float:  # np.clip and np.minimum, in plain floats
            u = (x / size + 0.5) * dim - 0.5
            v = (z / size + 0.5) * dim - 0.5
            u = 0 if u < 0 else (last if u > last else u)
            v = 0 if v < 0 else (last if v > last else v)
            i, j = floor_(u), floor_(v)
            i, j = (inner if i > inner else i), (inner if j > inner else j)
            fu, fv = u - i, v - j
            row = j * dim + i
            top = h[row] * (1 - fu) + h[row + 1] * fu
            bottom = h[row + dim] * (1 - fu) + h[row + dim + 1] * fu
            return scale * (top * (1 - fv) + bottom * fv)

        return height

    @property
    def top(self) -> float:
        return float(self.size * self.y_offset * self.heights.max())


def grid_quads(terrain: Terrain, field: HeightField) -> int:
    """The terrain grid's quads per side: as the scene says, else one per height-map texel (the
    mesh as fine as the map it displays, within the schema's 2048)."""
    return terrain.quads if terrain.quads is not None else min(field.dim, 2048)


def height_field(terrain: Terrain, seed: int) -> HeightField:
    return HeightField(
        _combined(terrain.heightmap, seed, terrain.noise), terrain.size, terrain.y_offset
    )
