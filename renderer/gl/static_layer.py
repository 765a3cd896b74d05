"""The land as a frame's surfaces hold it before the balloons, drawn once for a view and copied
into every frame that has that view.

While the camera holds still, the terrain, the land beyond it and the chimneys write the same
depth and the same surface target (the G-buffer, or a debug view's colours) in every frame: what
they draw depends on the scene and on the camera alone (`view_key`). Their layer is
drawn into a framebuffer of the target's formats the second frame running that a view is seen
(a camera that moves never pays for it), then copied into each frame's target, and the balloons
are drawn over it: the same bytes as drawing the land after them, since of equally near fragments
the land keeps its own (gl/drawables.py's LAND_DEPTH_FUNC) and balloons fail at equal depth.
"""

from __future__ import annotations

import typing
from collections.abc import Callable

import moderngl
import numpy as np

from renderer.errors import GpuError
from renderer.frame.state import FrameState

Colour = tuple[float, float, float, float]


# The most a layer and what a still view keeps with it may take: what the G-buffer itself may
# (gl/renderer.py's shades_deferred). Deferred, 104 bytes a pixel: up to 2560x1440, not 4K.
BUDGET_BYTES = 400 * 10**6
KEPT_LIGHT_BYTES = 48  # a pixel's kept light (gl/drawables.py's Lighting: 3 RGBA32F)
KEPT_SKY_BYTES = 4  # and its sky (gl/drawables.py's Sky: RGBA8)
_DEPTH_BYTES = 4


def bytes_per_pixel(target: moderngl.Framebuffer, kept_light: bool) -> int:
    """What a layer of `target` takes a pixel with the kept sky, and the kept light with it if
    `kept_light`."""
    attached = typing.cast(
        list[moderngl.Texture | moderngl.Renderbuffer], list(target.color_attachments)
    )
    colours = sum(a.components * int(a.dtype[1:]) for a in attached)
    kept = KEPT_SKY_BYTES + KEPT_LIGHT_BYTES * kept_light
    return (colours + _DEPTH_BYTES) * max(target.samples, 1) + kept


def fits(pixels: int, per_pixel: int) -> bool:
    return pixels * per_pixel <= BUDGET_BYTES


def view_key(state: FrameState) -> bytes:
    """All that the land's draws and its kept light read of a frame: the camera (its matrices
    transform the vertices and cull the patches; its position and far plane, the haze) and the
    sun (fixed by the scene today; a sun that moved would be another view)."""
    camera, sun = state.camera, state.sun
    parts = (
        camera.view,
        camera.projection,
        camera.position,
        camera.far,
        sun.direction,
        sun.position,
    )
    return b"".join(np.asarray(part, np.float64).tobytes() for part in parts)


class StaticLayer:
    """A copy of `target`'s attachments (colours and depth, same formats and samples), cleared
    as the frame clears it, holding the land for the view `key`."""

    def __init__(self, ctx: moderngl.Context, target: moderngl.Framebuffer, clear: Colour):
        self.ctx, self.clear = ctx, clear
        attached = target.color_attachments
        colours = typing.cast(list[moderngl.Texture | moderngl.Renderbuffer], list(attached))
        depth = target.depth_attachment
        size, samples = target.size, target.samples
        try:
            copies = [
                ctx.renderbuffer(size, c.components, samples=samples, dtype=c.dtype)
                for c in colours
            ]
            depth_copy = ctx.depth_renderbuffer(size, samples=samples)
        except moderngl.Error as exc:
            raise GpuError(
                f"cannot allocate a {size[0]}x{size[1]} layer of the land: {exc}"
            ) from None
        self.framebuffer = ctx.framebuffer(copies, depth_copy)
        # A blit copies the read framebuffer's first colour into every colour of the drawn one:
        # one pair of framebuffers per attachment (the first pair with the depth).
        self.copies = [
            (
                ctx.framebuffer([copy], self.framebuffer.depth_attachment if i == 0 else None),
                ctx.framebuffer([colour], depth if i == 0 else None),
            )
            for i, (copy, colour) in enumerate(zip(copies, colours, strict=True))
        ]
        self.key: bytes | None = None  # the view the layer holds, once drawn
        self.seen: bytes | None = None  # the view of the frame before
        self.reused = 0  # frames built on the layer (the tests read it)

    def ready(self, key: bytes, draw_land: Callable[[], None]) -> bool:
        """Whether a frame of view `key` can be built on the layer: it holds that view, or it
        does now, drawn by `draw_land` into the bound framebuffer, the view being the one of the
        frame before."""
        seen, self.seen = self.seen, key
        if key != self.key and key == seen:
            self.framebuffer.use()
            self.ctx.clear(*self.clear, depth=1.0)
            draw_land()
            self.key = key
        return key == self.key

    def copy_into(self) -> None:
        """The layer's pixels and depth into the target (the bound framebuffer stays bound)."""
        for copy, target in self.copies:
            self.ctx.copy_framebuffer(target, copy)
        self.reused += 1
