"""The balloons' point lights on the GPU: the light table (POINT_LIGHT rows, in the frame's draw
order) and the lists of lights per cluster that fragments loop over (frame/lights.py)."""

from __future__ import annotations

import moderngl
import numpy as np

from renderer.frame.lights import bin_lights, reaches_everything
from renderer.frame.state import FrameState
from renderer.frame.tonemap import srgb_to_linear
from renderer.gl.drawables import Frame
from renderer.gl.layouts import POINT_LIGHT, pack, row_bytes
from renderer.gl.shaders import Uniforms
from renderer.scene.model import Scene

LIGHTS_BINDING, CLUSTERS_BINDING = 1, 2  # the storage buffers of glsl/lighting.glsl


class LightTable:
    """`cull=False`: every fragment sums every light, the reference culling is measured by."""

    def __init__(self, ctx: moderngl.Context, scene: Scene, cull: bool = True):
        self.scene, self.cull = scene, cull
        self.lights = ctx.buffer(reserve=max(scene.balloons.count, 1) * row_bytes(POINT_LIGHT))
        self.tiles = ctx.buffer(reserve=4096)

    def upload(self, frame: Frame) -> Uniforms:
        """Write the frame's lights and cluster lists; the uniforms that bound their reach."""
        state, order = frame.state, frame.order
        reach = state.light_range[order]
        color = srgb_to_linear(state.light_color[order]) * state.light_intensity[order, None]
        falloff = self.scene.balloons.light.falloff
        lights = pack(
            POINT_LIGHT,
            position_inv_range2=np.column_stack([state.light_position[order], 1.0 / reach**2]),
            color_inv_falloff2=np.column_stack([color, np.full(len(order), 1.0 / falloff**2)]),
        )
        self.lights.write(lights.tobytes())
        positions = lights[:, :3]  # as the GPU has them (float32)
        everywhere = reaches_everything(positions, reach, *self._lit_bounds(state))
        tiles = bin_lights(positions, reach, state.camera, frame.grid, everywhere | (not self.cull))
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
        self.lights.bind_to_storage_buffer(LIGHTS_BINDING)
        self.tiles.bind_to_storage_buffer(CLUSTERS_BINDING)

    def _lit_bounds(self, state: FrameState) -> tuple[np.ndarray, np.ndarray]:
        """A box around every surface the point lights shade: the terrain and the balloons."""
        t = self.scene.terrain
        lo, hi = np.array([-0.5, 0.0, -0.5]) * t.size, np.array([0.5, t.y_offset, 0.5]) * t.size
        extent = 3.0 * state.size[:, None]  # envelope, stretch, basket
        lo = np.minimum(lo, (state.positions - extent).min(axis=0))
        hi = np.maximum(hi, (state.positions + extent).max(axis=0))
        return lo, hi
