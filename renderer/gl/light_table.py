"""The balloons' point lights on the GPU: the light table (POINT_LIGHT rows, in the frame's draw
order) and the lists of lights per cluster that fragments loop over (frame/lights.py)."""

from __future__ import annotations

import moderngl
import numpy as np

from renderer.frame.lights import bin_lights
from renderer.frame.tonemap import srgb_to_linear
from renderer.gl.drawables import Frame
from renderer.gl.layouts import POINT_LIGHT, pack, row_bytes
from renderer.gl.shaders import Defines, Uniforms
from renderer.scene.model import Scene

LIGHTS_BINDING, CLUSTERS_BINDING = 1, 2  # the buffers of glsl/lighting.glsl


def in_uniform_block(ctx: moderngl.Context, scene: Scene) -> bool:
    """Whether the scene's light table fits a uniform block (cheaper to read than storage)."""
    size = max(scene.balloons.count, 1) * row_bytes(POINT_LIGHT)
    return size <= int(ctx.info["GL_MAX_UNIFORM_BLOCK_SIZE"])


class LightTable:
    """`cull=False`: every fragment sums every light, the reference culling is measured by."""

    def __init__(self, ctx: moderngl.Context, scene: Scene, cull: bool = True):
        self.scene, self.cull = scene, cull
        self.block = in_uniform_block(ctx, scene)
        # What the lit programs are compiled with to read the table where it is.
        rows = max(scene.balloons.count, 1)
        self.defines: Defines = {"LIGHT_BLOCK_ROWS": rows} if self.block else {}
        self.lights = ctx.buffer(reserve=max(scene.balloons.count, 1) * row_bytes(POINT_LIGHT))
        self.tiles = ctx.buffer(reserve=4096)

    def upload(self, frame: Frame) -> Uniforms:
        """Write the frame's lights and cluster lists; the uniforms that bound their reach."""
        state, rows = frame.state, frame.lights
        reach = state.light_range[rows]
        color = srgb_to_linear(state.light_color[rows]) * state.light_intensity[rows, None]
        falloff = self.scene.balloons.light.falloff
        lights = pack(
            POINT_LIGHT,
            position_inv_range2=np.column_stack([state.light_position[rows], 1.0 / reach**2]),
            color_inv_falloff2=np.column_stack([color, np.full(len(rows), 1.0 / falloff**2)]),
        )
        self.lights.write(lights.tobytes())
        positions = lights[:, :3]  # as the GPU has them (float32)
        shared = np.arange(len(rows)) < frame.shared
        tiles = bin_lights(positions, reach, state.camera, frame.grid, shared)
        if tiles.nbytes > self.tiles.size:
            self.tiles.orphan(int(tiles.nbytes * 1.5))
        self.tiles.write(tiles.tobytes())
        if not len(positions) or not self.cull:  # a box holding everything: nothing is skipped
            return {"u_lights_lo": (-1e30,) * 3, "u_lights_hi": (1e30,) * 3, "u_lights_reach": 1.0}
        return {
            "u_lights_lo": tuple(positions.min(axis=0)),
            "u_lights_hi": tuple(positions.max(axis=0)),
            "u_lights_reach": float(reach.max()),
        }

    def bind(self) -> None:
        if self.block:
            self.lights.bind_to_uniform_block(LIGHTS_BINDING)
        else:
            self.lights.bind_to_storage_buffer(LIGHTS_BINDING)
        self.tiles.bind_to_storage_buffer(CLUSTERS_BINDING)
