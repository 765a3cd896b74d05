"""Where a frame is drawn and read from: a multisampled target (output.samples > 1), resolved
into a plain framebuffer; with FXAA the resolved picture is a texture that FXAA draws into the
final framebuffer, which is read back. A deferred canvas (one sample) also has the G-buffer
(glsl/gbuffer.glsl) that the lit surfaces are drawn into, sharing the target's depth."""

from __future__ import annotations

import moderngl
import numpy as np

from renderer.errors import GpuError
from renderer.gl.shaders import build_program, set_uniforms

_CLEAR = (0.0, 0.0, 0.0, 1.0)
_GBUFFER_CLEAR = (0.0, 0.0, 0.0, 0.0)  # kind 0: nothing drawn


def full_screen_state(ctx: moderngl.Context) -> None:
    """A full-screen triangle's state: every pixel drawn, whatever the draws before it left (no
    depth test, no face culled: a triangle culled as a back face would draw nothing)."""
    ctx.disable(moderngl.DEPTH_TEST)
    ctx.disable(moderngl.CULL_FACE)


class Canvas:
    def __init__(
        self,
        ctx: moderngl.Context,
        size: tuple[int, int],
        samples: int,
        fxaa: bool,
        image_unit: int,
        deferred: bool = False,
    ):
        self.ctx, self.image_unit = ctx, image_unit
        self.fxaa = None
        self.gbuffer: GBuffer | None = None
        try:
            depth = ctx.depth_renderbuffer(size)
            if fxaa:
                self.image = ctx.texture(size, 4)
                self.image.filter = (moderngl.LINEAR, moderngl.LINEAR)
                self.image.repeat_x = self.image.repeat_y = False
                self.final = ctx.framebuffer(ctx.renderbuffer(size))
                program = build_program(ctx, "sky.vert", "fxaa.frag")
                set_uniforms([program], {"u_image": image_unit})
                self.fxaa = ctx.vertex_array(program, [])
                color: moderngl.Texture | moderngl.Renderbuffer = self.image
            else:
                color = ctx.renderbuffer(size)
            self.resolved = ctx.framebuffer(color, depth)
            if not fxaa:
                self.final = self.resolved
            if samples > 1:
                self.target = ctx.framebuffer(
                    ctx.renderbuffer(size, samples=samples),
                    ctx.depth_renderbuffer(size, samples=samples),
                )
            else:
                self.target = self.resolved
            if deferred:  # the renderer defers only with one sample
                self.gbuffer = GBuffer(ctx, size, color, depth, self.target)
        except moderngl.Error as exc:
            raise GpuError(f"cannot allocate a {size[0]}x{size[1]} framebuffer: {exc}") from None

    def begin(self, surfaces_copied: bool = False) -> None:
        """Cleared; a deferred canvas then draws into its G-buffer (nothing drawn: kind 0).
        `surfaces_copied`: a copy is to fill the surfaces' target whole (gl/static_layer.py), which
        is left as it is."""
        surfaces, clear = self.surfaces
        if surfaces is not self.target:  # the target under the G-buffer: cleared every frame
            self.target.use()
            self.ctx.clear(*_CLEAR, depth=1.0)
        surfaces.use()
        if not surfaces_copied:
            self.ctx.clear(*clear, depth=1.0)

    @property
    def surfaces(self) -> tuple[moderngl.Framebuffer, tuple[float, float, float, float]]:
        """Where the surfaces are drawn (the G-buffer, or the target), and its clear colour."""
        if self.gbuffer is not None:
            return self.gbuffer.surfaces, _GBUFFER_CLEAR
        return self.target, _CLEAR

    def finish(self) -> None:
        """Resolve the samples, then FXAA (a full-screen triangle reading the resolved image)."""
        ctx = self.ctx
        if self.target is not self.resolved:
            ctx.copy_framebuffer(self.resolved, self.target)
        if self.fxaa is not None:
            self.final.use()
            full_screen_state(ctx)
            self.image.use(location=self.image_unit)
            self.fxaa.render(moderngl.TRIANGLES, vertices=3)

    def read_into(self, out: np.ndarray) -> None:
        self.final.read_into(out, components=4)


class GBuffer:
    """The deferred path's framebuffers (glsl/gbuffer.glsl): the lit surfaces draw their position,
    normal and albedo into `textures` with the scene's depth; each pixel's kind of surface is then
    drawn as the depth of `kinds`, and the light passes draw the canvas's colour through `lit`,
    tested against that depth; `target` is the canvas again, for the sun and the sky."""

    def __init__(
        self,
        ctx: moderngl.Context,
        size: tuple[int, int],
        color: moderngl.Texture | moderngl.Renderbuffer,
        depth: moderngl.Renderbuffer,
        target: moderngl.Framebuffer,
    ):
        self.textures = [ctx.texture(size, 4, dtype="f4") for _ in range(3)]
        for texture in self.textures:
            texture.filter = (moderngl.NEAREST, moderngl.NEAREST)
        self.surfaces = ctx.framebuffer(self.textures, depth)
        kinds = ctx.depth_renderbuffer(size)
        self.kinds = ctx.framebuffer(depth_attachment=kinds)
        self.lit = ctx.framebuffer(color, kinds)
        self.target = target
