"""What the fairy chimneys take from the light of the ground around them: their shadows and the
sky they hide, drawn once per scene into a texture over the terrain (glsl/chimney_light.frag says
how) and read by the terrain's fragments with the ridges' bake (glsl/terrain_light.glsl); and
what they take of the sun from each other: each chimney's casters (frame/chimney_casters.py) in
a small texture its fragments read (glsl/chimney_shadows.glsl).

Drawn on the GPU at a few times the height map's resolution: a chimney's shadow is a streak one
to three units wide and, at a low sun, a hundred long, which the map's 0.66-unit texels would
show as steps; mipmapped, as the far land sees it smaller than a pixel. Each chimney is one
rectangle over its reach (glsl/chimney_light.vert), its share multiplied into the texture."""

from __future__ import annotations

import typing
from pathlib import Path

import moderngl
import numpy as np

from renderer.frame.bakes import cached
from renderer.frame.chimney_casters import casters, columns
from renderer.frame.chimneys import Chimneys
from renderer.frame.terrain_data import HeightField
from renderer.gl.shaders import Uniforms, build_program, set_uniforms
from renderer.gl.textures import data_texture, upload_levels
from renderer.resources import GLSL_DIR

_SOURCES = (
    "chimney_light.vert",
    "chimney_light.frag",
    "column_shadow.glsl",
    "heightmap.glsl",
    "common.glsl",
)

SIDE = 1024  # texels a side: 0.17 units on the default valley
LEVELS = SIDE.bit_length()  # its mip levels, 1024² to 1²
SIDES = [SIDE >> k for k in range(LEVELS)]
SKY_CUT = 1e-3  # a chimney's reach ends where it hides less of the sky than this
BLOCK = 8  # texels a side of the blocks `reach` finds the lowest ground in
# What drawing it reads of the renderer's scene uniforms: the terrain's placement and height map.
TERRAIN_UNIFORMS = ("u_model", "u_y_offset", "u_terrain_size", "u_height_map")


def reach(
    columns: np.ndarray, field: HeightField, towards_sun: np.ndarray, radius: float
) -> np.ndarray:
    """Per chimney (rows of x, z, top y, radius) the rectangle outside which it takes nothing of
    the sun and less than SKY_CUT of the sky: (its shadow's length, its half-width, the sky's
    radius), world units. The shadow ends where its top, seen from the lowest ground it can
    fall on, sinks below the disc's lower edge; that ground is found from the map in the
    rectangle, which shrinks with it (three rounds)."""
    level = float(np.hypot(towards_sun[0], towards_sun[2]))
    along = -np.array([towards_sun[0], towards_sun[2]]) / max(level, 1e-9)
    low = float(np.arctan2(towards_sun[1], level)) - radius  # the disc's lower edge
    size = field.size
    # The map's heights as the lowest of each block of BLOCK texels, at the blocks' centres: a
    # block that comes within its half-diagonal of the rectangle may hold its lowest ground.
    dim = field.dim - field.dim % BLOCK
    blocks = field.heights[:dim, :dim].reshape(dim // BLOCK, BLOCK, dim // BLOCK, BLOCK)
    heights = blocks.min(axis=(1, 3)).reshape(-1) * field.y_offset * size
    cell = size / field.dim
    centres = (np.arange(dim // BLOCK) + 0.5) * BLOCK * cell - size / 2
    grid = np.stack(np.meshgrid(centres, centres), axis=-1).reshape(-1, 2)  # (x, z) of blocks
    slack = BLOCK * cell * 0.71 + cell
    rows = []
    for x, z, top, r in columns:
        tall = max(top - float(heights.min()), 0.0)
        sky = max((r * tall**2 / (np.pi * SKY_CUT)) ** (1 / 3), 2 * r)
        length = 2.0 * size
        for _ in range(3):
            if low <= 1e-3:
                break
            wide = r + length * np.tan(radius) + cell
            rel = grid - (x, z)
            a, b = rel @ along, rel @ (-along[1], along[0])
            inside = (a >= -slack) & (a <= length + slack) & (np.abs(b) <= wide + slack)
            lowest = float(heights[inside].min()) if inside.any() else top
            length = min(max(top - lowest, 0.0) / np.tan(low), 2.0 * size)
        rows.append((length, 1.05 * (r + length * np.tan(radius)) + cell, sky))
    return np.array(rows, np.float32).reshape(-1, 3)


class ChimneyLight:
    def __init__(
        self,
        ctx: moderngl.Context,
        chimneys: Chimneys,
        field: HeightField,
        height_map: moderngl.Texture,
        towards_sun: np.ndarray,
        radius: float,
        scene_uniforms: Uniforms,
    ):
        """`height_map`: the field's texture, read at the unit `scene_uniforms` gives it; from
        them, the terrain's placement (TERRAIN_UNIFORMS) as the renderer gives its programs."""
        self.texture = ctx.texture((SIDE, SIDE), 2, dtype="f2")  # r the sun, g the sky
        self.texture.repeat_x = self.texture.repeat_y = False
        rows = columns(chimneys)

        uniforms = {name: scene_uniforms[name] for name in TERRAIN_UNIFORMS} | {
            "u_chimney_count": len(rows),
            "u_towards_sun": tuple(towards_sun),
            "u_sun_angular_radius": radius,
        }

        def draw() -> np.ndarray:
            target = ctx.framebuffer([self.texture])
            target.use()
            ctx.clear(1.0, 1.0, 1.0, 1.0)  # no chimney: all the sun and sky
            n = len(rows)
            if n:
                extent = reach(rows, field, towards_sun, radius)
                program = build_program(ctx, "chimney_light.vert", "chimney_light.frag")
                set_uniforms([program], uniforms)
                height_map.use(location=typing.cast(int, uniforms["u_height_map"]))
                corners = np.array([[0, 0], [1, 0], [0, 1], [1, 1]], np.float32)
                quad = ctx.vertex_array(
                    program,
                    [
                        (ctx.buffer(corners.tobytes()), "2f", "in_corner"),
                        (ctx.buffer(np.tile(rows, (2, 1)).tobytes()), "4f/i", "in_chimney"),
                        (ctx.buffer(np.tile(extent, (2, 1)).tobytes()), "3f/i", "in_reach"),
                    ],
                )
                ctx.disable(moderngl.DEPTH_TEST | moderngl.CULL_FACE)
                ctx.enable(moderngl.BLEND)
                ctx.blend_func = moderngl.DST_COLOR, moderngl.ZERO  # each one's share multiplies
                quad.render(moderngl.TRIANGLE_STRIP, instances=2 * n)  # shadows, then skies
                ctx.disable(moderngl.BLEND)
                self._keep = (program, quad, target)  # released with the texture, not before
            self.texture.build_mipmaps()  # the GL's own levels, kept with the bake (0.1 s)
            return np.concatenate(
                [np.frombuffer(self.texture.read(level=k), np.float16) for k in range(LEVELS)]
            )

        # Kept on disk with the bakes, keyed by all that it is drawn from.
        sources = (
            b"".join((GLSL_DIR / f).read_bytes() for f in _SOURCES) + Path(__file__).read_bytes()
        )
        inputs = sorted(map(repr, uniforms.items()))
        key = rows.tobytes() + field.heights.tobytes() + repr(inputs).encode() + sources
        texels = (sum(2 * n * n for n in SIDES),)
        levels = np.split(
            cached(key, draw, texels, np.float16), np.cumsum([2 * n * n for n in SIDES[:-1]])
        )
        self.texture.write(levels[0].tobytes())
        upload_levels(
            self.texture,
            [level.reshape(n, n, 2) for level, n in zip(levels[1:], SIDES[1:], strict=True)],
        )
        self.texture.filter = (moderngl.LINEAR_MIPMAP_LINEAR, moderngl.LINEAR)


def casters_texture(
    ctx: moderngl.Context, chimneys: Chimneys, towards_sun: np.ndarray, radius: float
) -> moderngl.Texture:
    """Each chimney's casters (frame/chimney_casters.py) as glsl/chimney_shadows.glsl fetches
    them: row 0, per chimney, its list's first row and length; row 1, the lists' columns."""
    found = casters(chimneys, towards_sun, radius)
    width = max(len(found.spans), len(found.rows), 1)
    texels = np.zeros((2, width, 4), np.float32)
    texels[0, : len(found.spans), :2] = found.spans
    texels[1, : len(found.rows)] = found.rows
    return data_texture(ctx, texels)
