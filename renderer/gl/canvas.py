"""Where a frame is drawn and read from: a multisampled target (output.samples > 1), resolved
into a plain framebuffer; with FXAA the resolved picture is a texture that FXAA draws into the
final framebuffer, which is read back."""

from __future__ import annotations

import moderngl
import numpy as np

from renderer.errors import GpuError
from renderer.gl.shaders import build_program, set_uniforms


class Canvas:
    def __init__(
        self,
        ctx: moderngl.Context,
        size: tuple[int, int],
        samples: int,
        fxaa: bool,
        image_unit: int,
    ):
        self.ctx, self.image_unit = ctx, image_unit
        self.fxaa = None
        try:
            depth = ctx.depth_renderbuffer(size)
            if fxaa:
                self.image = ctx.texture(size, 4)
                self.image.filter = (moderngl.LINEAR, moderngl.LINEAR)
                self.image.repeat_x = self.image.repeat_y = False
                self.resolved = ctx.framebuffer(self.image, depth)
                self.final = ctx.framebuffer(ctx.renderbuffer(size))
                program = build_program(ctx, "sky.vert", "fxaa.frag")
                set_uniforms([program], {"u_image": image_unit})
                self.fxaa = ctx.vertex_array(program, [])
            else:
                self.resolved = ctx.framebuffer(ctx.renderbuffer(size), depth)
                self.final = self.resolved
            if samples > 1:
                self.target = ctx.framebuffer(
                    ctx.renderbuffer(size, samples=samples),
                    ctx.depth_renderbuffer(size, samples=samples),
                )
            else:
                self.target = self.resolved
        except moderngl.Error as exc:
            raise GpuError(f"cannot allocate a {size[0]}x{size[1]} framebuffer: {exc}") from None

    def begin(self) -> None:
        self.target.use()
        self.ctx.clear(0.0, 0.0, 0.0, 1.0, depth=1.0)

    def finish(self) -> None:
        """Resolve the samples, then FXAA (a full-screen triangle reading the resolved image)."""
        ctx = self.ctx
        if self.target is not self.resolved:
            ctx.copy_framebuffer(self.resolved, self.target)
        if self.fxaa is not None:
            self.final.use()
            ctx.disable(moderngl.DEPTH_TEST)
            self.image.use(location=self.image_unit)
            self.fxaa.render(moderngl.TRIANGLES, vertices=3)

    def read_into(self, out: np.ndarray) -> None:
        self.final.read_into(out, components=4)
