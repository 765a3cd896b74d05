"""Images from disk into GL textures (colour textures are sampled as display values)."""

from __future__ import annotations

from typing import TypeVar

import moderngl
import numpy as np
from PIL import Image

from renderer.scene.images import load_image

_Mipmapped = TypeVar("_Mipmapped", moderngl.Texture, moderngl.TextureArray)


def read_rgba(path: str, field: str, size: tuple[int, int] | None = None) -> np.ndarray:
    """An image as RGBA bytes; errors name the scene field (e.g. terrain.textures[1])."""
    image = load_image(path, field).convert("RGBA")
    if size is not None and image.size != size:
        image = image.resize(size, Image.Resampling.LANCZOS)
    return np.asarray(image)


def _finish(texture: _Mipmapped, repeat: bool = True) -> _Mipmapped:
    texture.build_mipmaps()
    texture.filter = (moderngl.LINEAR_MIPMAP_LINEAR, moderngl.LINEAR)
    texture.repeat_x = texture.repeat_y = repeat
    return texture


def color_texture(ctx: moderngl.Context, path: str, field: str) -> moderngl.Texture:
    rgba = read_rgba(path, field)
    return _finish(ctx.texture((rgba.shape[1], rgba.shape[0]), 4, rgba.tobytes()))


def color_texture_array(
    ctx: moderngl.Context, paths: tuple[str, ...], field: str
) -> moderngl.TextureArray:
    """Layers of one size (the first image's); others are resized to it."""
    first = read_rgba(paths[0], f"{field}[0]")
    size = (first.shape[1], first.shape[0])
    layers = [first] + [read_rgba(p, f"{field}[{i}]", size) for i, p in enumerate(paths[1:], 1)]
    data = np.stack(layers).tobytes()
    return _finish(ctx.texture_array((size[0], size[1], len(layers)), 4, data))


def last_mip_level(texture: moderngl.Texture) -> tuple[float, ...]:
    """The mean colour of a mipmapped 8-bit texture as the GL filtered it: its last level's texel
    (what textureLod(t, uv, 16.0) reads), display values in [0, 1]."""
    level = int(np.log2(max(texture.size)))
    texel = np.frombuffer(texture.read(level=level), np.uint8)[: texture.components]
    return tuple(float(c) / 255.0 for c in texel)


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
