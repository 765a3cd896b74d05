"""Images from disk into GL textures (colour textures are sampled as display values)."""

from __future__ import annotations

import ctypes
from typing import TypeVar

import moderngl
import numpy as np
from PIL import Image

from renderer.gl.context import gl_function
from renderer.scene.images import load_image

_Mipmapped = TypeVar("_Mipmapped", moderngl.Texture, moderngl.TextureArray)


def read_rgba(path: str, field: str, size: tuple[int, int] | None = None) -> np.ndarray:
    """An image as RGBA bytes; errors name the scene field (e.g. terrain.textures[1])."""
    image = load_image(path, field).convert("RGBA")
    if size is not None and image.size != size:
        image = image.resize(size, Image.Resampling.LANCZOS)
    return np.asarray(image)


def mip_chain(rgba: np.ndarray) -> list[np.ndarray] | None:
    """Levels 1, 2, … 1×1 of square power-of-two RGBA8 images (…×n×n×4), as llvmpipe's
    glGenerateMipmap makes them, texel for texel (tests/test_textures.py): each texel the mean of
    its 2×2 parents, the pairs along a row first, each mean rounded half up. Computed here they
    cost milliseconds; the GL's blit took about 0.3 s of every start. Other sizes: None (the GL
    makes them)."""
    n = rgba.shape[-2]
    if rgba.shape[-3] != n or n & (n - 1) or n < 2:
        return None
    levels: list[np.ndarray] = []
    level: np.ndarray = rgba.astype(np.uint16)
    while level.shape[-2] > 1:
        rows = [(level[..., y::2, 0::2, :] + level[..., y::2, 1::2, :] + 1) >> 1 for y in (0, 1)]
        level = (rows[0] + rows[1] + 1) >> 1
        levels.append(level.astype(np.uint8))
    return levels


_RGBA, _UNSIGNED_BYTE, _TEXTURE_2D, _TEXTURE_2D_ARRAY = 0x1908, 0x1401, 0x0DE1, 0x8C1A
_RGBA8 = 0x8058
# (internal format, format, type) by moderngl's (components, dtype)
_FORMATS = {(4, "f1"): (_RGBA8, _RGBA, _UNSIGNED_BYTE), (2, "f2"): (0x822F, 0x8227, 0x140B)}


def upload_levels(texture: _Mipmapped, levels: list[np.ndarray]) -> None:
    """Define the texture's levels 1… from `levels`, each (layers ×) n × n × components, in the
    texture's own format (RGBA8 or RG16F): moderngl writes only levels that exist."""
    texture.use(0)
    internal, fmt, kind = _FORMATS[(texture.components, texture.dtype)]
    if isinstance(texture, moderngl.TextureArray):
        image = gl_function("glTexImage3D", None, *[ctypes.c_uint32] * 9, ctypes.c_void_p)
        for k, level in enumerate(levels, 1):
            n, layers = level.shape[-2], level.shape[0]
            pixels = np.ascontiguousarray(level).ctypes.data
            image(_TEXTURE_2D_ARRAY, k, internal, n, n, layers, 0, fmt, kind, pixels)
    else:
        image = gl_function("glTexImage2D", None, *[ctypes.c_uint32] * 8, ctypes.c_void_p)
        for k, level in enumerate(levels, 1):
            n = level.shape[-2]
            pixels = np.ascontiguousarray(level).ctypes.data
            image(_TEXTURE_2D, k, internal, n, n, 0, fmt, kind, pixels)


def _mipmapped(texture: _Mipmapped, rgba: np.ndarray) -> _Mipmapped:
    """Trilinear and repeating, with its mip levels; `extra` holds the last level (1×1 texel per
    layer, display values in [0, 1]): the texture's mean colour as the GL filters it."""
    levels = mip_chain(rgba)
    if levels is None:
        texture.build_mipmaps()
        if isinstance(texture, moderngl.Texture):  # (moderngl reads an array's level 0 only)
            last = int(np.log2(max(texture.size)))
            texture.extra = np.frombuffer(texture.read(level=last), np.uint8) / 255.0
    else:
        upload_levels(texture, levels)
        texture.extra = levels[-1].ravel() / 255.0
    texture.filter = (moderngl.LINEAR_MIPMAP_LINEAR, moderngl.LINEAR)
    texture.repeat_x = texture.repeat_y = True
    return texture


def color_texture(ctx: moderngl.Context, path: str, field: str) -> moderngl.Texture:
    rgba = read_rgba(path, field)
    return _mipmapped(ctx.texture((rgba.shape[1], rgba.shape[0]), 4, rgba.tobytes()), rgba)


def color_texture_array(
    ctx: moderngl.Context, paths: tuple[str, ...], field: str
) -> moderngl.TextureArray:
    """Layers of one size (the first image's); others are resized to it."""
    first = read_rgba(paths[0], f"{field}[0]")
    size = (first.shape[1], first.shape[0])
    layers = [first] + [read_rgba(p, f"{field}[{i}]", size) for i, p in enumerate(paths[1:], 1)]
    stacked = np.stack(layers)
    texture = ctx.texture_array((size[0], size[1], len(layers)), 4, stacked.tobytes())
    return _mipmapped(texture, stacked)


def last_mip_level(texture: moderngl.Texture) -> tuple[float, ...]:
    """The mean colour of a mipmapped 8-bit texture as the GL filters it: its last level's texel
    (what textureLod(t, uv, 16.0) reads), display values in [0, 1]."""
    return tuple(float(c) for c in texture.extra[: texture.components])


NORMAL_STEP = 2  # texels between a vertex and the neighbours its normal is taken from


def height_texture(ctx: moderngl.Context, heights: np.ndarray) -> moderngl.Texture:
    """Float heights, linearly filtered and clamped at the edges (as the CPU sampler assumes).

    Channel r is the height h; g and b are the heights NORMAL_STEP texels along u and along v, so
    the terrain's vertex shader reads h and both neighbours of the spec's finite differences in one
    fetch instead of three. Bilinear filtering is linear in the texels and clamping the shifted
    index is what clamp-to-edge does, so each channel filters to exactly what a fetch of h at the
    shifted coordinate would give, except within half a texel of the low edges (terrain.vert).
    """
    rows, cols = heights.shape
    shift_u = heights[:, np.minimum(np.arange(cols) + NORMAL_STEP, cols - 1)]
    shift_v = heights[np.minimum(np.arange(rows) + NORMAL_STEP, rows - 1), :]
    return data_texture(ctx, np.stack([heights, shift_u, shift_v], axis=-1))


def data_texture(ctx: moderngl.Context, values: np.ndarray) -> moderngl.Texture:
    """rows×cols×channels float32 (values, not colours), linearly filtered, clamped at the edges:
    texel centres at (i + 0.5) / dim, as the height map's."""
    rows, cols, channels = values.shape
    texture = ctx.texture(
        (cols, rows), channels, np.ascontiguousarray(values, dtype="f4").tobytes(), dtype="f4"
    )
    texture.filter = (moderngl.LINEAR, moderngl.LINEAR)
    texture.repeat_x = texture.repeat_y = False
    return texture


class TextureUnits:
    """Each sampler's texture unit, by the sampler uniform's name, handed out the first time it
    is asked for: no unit is numbered by hand, and no two samplers share one. A new texture is
    its sampler's name where it is bound and set; its unit follows."""

    def __init__(self) -> None:
        self._units: dict[str, int] = {}

    def __getitem__(self, sampler: str) -> int:
        return self._units.setdefault(sampler, len(self._units))

    def of(self, *samplers: str) -> dict[str, int]:
        """`{sampler: unit}`, to set as the programs' uniforms."""
        return {name: self[name] for name in samplers}
