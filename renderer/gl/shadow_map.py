"""The balloons' shadow map: their depth seen from the sun, drawn before the frame and read by
every lit fragment twice, compared (PCF) and raw (the blocker search of glsl/shadows.glsl), with
the grid of its nearest casters that lets most fragments skip both."""

from __future__ import annotations

import moderngl
import numpy as np

from renderer.errors import GpuError
from renderer.frame.sun_view import balloon_spheres, caster_cells, fit_sun_view, nearest_casters
from renderer.gl.drawables import Balloons, Frame
from renderer.gl.shaders import set_uniforms

# Clip space (x, y, z in [-1, 1]) → texture coordinates and depth in [0, 1].
SHADOW_SAMPLERS = ("u_shadow_map", "u_shadow_depths", "u_shadow_casters")  # what bind() binds
_TO_UNIT = np.array([[0.5, 0, 0, 0.5], [0, 0.5, 0, 0.5], [0, 0, 0.5, 0.5], [0, 0, 0, 1.0]])


def gl_matrix(m: np.ndarray) -> bytes:
    return np.ascontiguousarray(m.T, dtype="f4").tobytes()  # GL wants column-major


class ShadowMap:
    """`side` texels square; a 1×1 map that is never drawn when the frame casts no shadows (the
    samplers are bound either way)."""

    def __init__(self, ctx: moderngl.Context, side: int, stretch: float, ground_box: np.ndarray):
        self.ctx, self.stretch, self.ground_box = ctx, stretch, ground_box
        try:
            self.depth = ctx.depth_texture((side, side))
        except moderngl.Error as exc:
            raise GpuError(f"cannot allocate a {side}x{side} shadow map: {exc}") from None
        self.depth.compare_func = "<="
        self.depth.filter = (moderngl.LINEAR, moderngl.LINEAR)
        self.depth.repeat_x = self.depth.repeat_y = False
        self.raw = ctx.sampler(
            texture=self.depth,
            filter=(moderngl.NEAREST, moderngl.NEAREST),
            compare_func="",
            repeat_x=False,
            repeat_y=False,
        )
        self.target = ctx.framebuffer(depth_attachment=self.depth)
        # Per cell of the map, the nearest caster within the filter's reach (sun_view.py).
        cells = caster_cells(side)
        self.casters = ctx.texture((cells, cells), 1, dtype="f4")
        self.casters.filter = (moderngl.NEAREST, moderngl.NEAREST)
        self.casters.repeat_x = self.casters.repeat_y = False

    def draw(self, frame: Frame, balloons: Balloons, flip: np.ndarray) -> dict[str, object]:
        """Draw the map, fitted around the balloons this frame; return the uniforms by which lit
        fragments look it up. `flip`: the camera's clip-space flip, so winding stays the same."""
        state = frame.state
        centres, radii = balloon_spheres(state.positions, state.size, self.stretch)
        view = fit_sun_view(-state.sun.direction, centres, radii, self.ground_box, self.depth.width)
        clip = flip @ view.matrix
        set_uniforms(balloons.depth_programs, {"u_view_projection": gl_matrix(clip)})
        ctx = self.ctx
        self.target.use()
        ctx.clear(depth=1.0)
        ctx.enable(moderngl.DEPTH_TEST | moderngl.CULL_FACE)
        ctx.depth_func = "<"
        # The faces turned away from the sun: a lit surface is then far in front of its own
        # depth in the map and never shadows itself, and what lies behind a balloon still does.
        ctx.cull_face = "front"
        balloons.draw_depth(frame)
        ctx.cull_face = "back"
        to_map = _TO_UNIT @ clip
        side = self.depth.width
        self.casters.write(nearest_casters(to_map, view, centres, radii, side).tobytes())
        return {
            "u_shadow_matrix": gl_matrix(to_map),
            "u_shadow_texel": view.texel,
            "u_shadow_depth": view.depth,
        }

    def bind(self, compared: int, raw: int, casters: int) -> None:
        self.depth.use(location=compared)
        self.raw.use(location=raw)
        self.casters.use(location=casters)
