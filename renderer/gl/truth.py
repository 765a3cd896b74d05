"""The ground truth's one draw a frame: the surfaces alone into the G-buffer (one sample, so no
pixel blends two surfaces), read back as floats (frame/ground_truth.Surfaces)."""

from __future__ import annotations

import typing

import moderngl
import numpy as np

from renderer.errors import GpuError
from renderer.frame.ground_truth import (
    INSTANCE_IDS,
    Surfaces,
    channel_slices,
    depth_scale,
    encode,
)
from renderer.frame.passes import TRUTH_LIST, picture_pass
from renderer.frame.state import FrameState, frame_state
from renderer.gl.renderer import Renderer
from renderer.interrupts import held
from renderer.scene.model import Scene


class SurfaceReader:
    """`normals=False`: the normals are not read back (their buffer stays zero): a third less to
    read where no pass needs them."""

    def __init__(self, ctx: moderngl.Context, scene: Scene, normals: bool = True):
        # The albedo pass: unlit, no sun shadows, no FXAA; `truth` makes it the G-buffer alone.
        self.renderer = Renderer(ctx, scene, "albedo", truth=True)
        self.width, self.height = self.renderer.width, self.renderer.height
        self.buffers = [np.zeros((self.height, self.width, 4), np.float32) for _ in range(3)]
        self.read_normals = normals

    @held
    def read(self, state: FrameState) -> Surfaces:
        frame = self.renderer.draw(state)
        gbuffer = self.renderer.canvas.gbuffer
        assert gbuffer is not None, "a truth renderer always defers"
        for n, (texture, buffer) in enumerate(zip(gbuffer.textures, self.buffers, strict=True)):
            if n != 1 or self.read_normals:  # 1: the normals (glsl/gbuffer.glsl)
                texture.read_into(buffer)
        error = self.renderer.ctx.error
        if error != "GL_NO_ERROR":
            raise GpuError(f"OpenGL reported {error} while drawing frame {state.frame}'s surfaces")
        position, normal, albedo = self.buffers
        kind = np.rint(position[..., 3]).astype(np.int32)
        index = np.rint(albedo[..., 3]).astype(np.int32)
        surfaces = Surfaces(position[..., :3].copy(), kind, normal[..., :3].copy(), index)
        # A balloon's surfaces carry its light's row in the light table: back to its index.
        balloon = surfaces.balloon
        index[balloon] = frame.lights[index[balloon]]
        return surfaces


class TruthRenderer:
    """Ground-truth passes as one frame source for the render loop (pipeline.py): each frame's
    surfaces read once, every pass encoded from them into one H×W×channels uint16 buffer."""

    def __init__(self, ctx: moderngl.Context, scene: Scene, passes: tuple[str, ...]):
        self.scene, self.passes = scene, passes
        self.reader = SurfaceReader(ctx, scene, normals="normals" in passes)
        self.width, self.height = self.reader.width, self.reader.height
        self.slices = channel_slices(passes)
        self.channels = self.slices[passes[-1]].stop
        self.depth_scale = depth_scale(scene)
        self.used: dict[str, object] = {
            "samples": 1,
            "fxaa": False,
            "depth_scale": self.depth_scale,
        }
        # A picture pass beside them is drawn as it would be alone (its own samples and FXAA).
        name = picture_pass(passes)
        self.picture = Renderer(ctx, scene, name) if name else None
        if self.picture is not None:
            self.used["picture"] = self.picture.used

    def describe(self) -> dict[str, object]:
        """What each pass's files hold, for the manifest."""
        encodings = {p.name: p.encoding for p in TRUTH_LIST if p.name in self.passes}
        return {"passes": encodings, "depth_scale": self.depth_scale, "ids": INSTANCE_IDS}

    def buffer(self) -> np.ndarray:
        return np.empty((self.height, self.width, self.channels), np.uint16)

    def render(self, state: FrameState, out: np.ndarray | None = None) -> np.ndarray:
        out = self.buffer() if out is None else out
        then = None
        if "flow" in self.passes:  # frame k+1 follows k by one frame's time, past the last too
            k = state.frame
            t = (
                self.scene.frame_time(k + 1)
                if k is not None
                else state.time + 1 / self.scene.output.fps
            )
            then = frame_state(self.scene, t, None if k is None else k + 1)
        encode(self.passes, self.reader.read(state), state, then, self.depth_scale, out)
        if self.picture is not None:
            where = self.slices[typing.cast(str, picture_pass(self.passes))]
            out[..., where] = self.picture.render(state)[..., :3]
        return out
