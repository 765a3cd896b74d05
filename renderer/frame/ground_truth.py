"""Ground truth from a frame's surfaces (numpy only): depth along the view axis, instance ids,
world normals and optical flow to the next frame, each encoded losslessly as 16-bit values.

Every value is worked out from what the G-buffer recorded at each pixel's centre (its world
position, kind of surface, normal and index) and from the frame states of k and k+1, which are
pure functions of (scene, t): the labels are exact, not estimated from pictures.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from renderer.frame import surfaces
from renderer.frame.camera import CameraState
from renderer.frame.camera_paths import camera_at
from renderer.frame.framing import auto_camera
from renderer.frame.state import FrameState
from renderer.frame.sun import SunState
from renderer.scene.model import Scene

SKY, SUN, TERRAIN, CHIMNEYS = 0, 1, 2, 3  # instance ids of what is not a balloon
FIRST_BALLOON = 16  # balloon i is FIRST_BALLOON + i (basket, rigging and envelope alike)
INSTANCE_IDS = {"sky": SKY, "sun": SUN, "terrain": TERRAIN, "chimneys": CHIMNEYS,
                "balloon i": f"{FIRST_BALLOON} + i"}  # fmt: skip
MAX_DEPTH_SCALE = 256  # KITTI's: a 1/256 step
FLOW_SCALE, FLOW_ZERO = 64.0, 2**15  # KITTI's flow encoding: value = u * 64 + 2^15
_BALLOON_KINDS = (
    surfaces.surface_index(surfaces.ENVELOPE),
    surfaces.surface_index(surfaces.BASKET),
)


@dataclass(frozen=True)
class Surfaces:
    """What the G-buffer holds at each pixel's centre (H×W, top row first)."""

    position: np.ndarray  # (H, W, 3) world, float32
    kind: np.ndarray  # (H, W) int: 0 nothing drawn, else a SURFACE_* (frame/surfaces.py)
    normal: np.ndarray  # (H, W, 3) the unit normal shaded with (towards the camera)
    index: np.ndarray  # (H, W) int: the balloon's index on its surfaces, a chimney's on chimneys

    @property
    def drawn(self) -> np.ndarray:
        return np.asarray(self.kind > 0)

    @property
    def balloon(self) -> np.ndarray:
        return np.isin(self.kind, _BALLOON_KINDS)


def depth(s: Surfaces, camera: CameraState) -> np.ndarray:
    """Distance along the view axis (H×W, scene units); 0 where nothing is drawn."""
    view = s.position.astype(np.float64) @ camera.view[:3, :3].T + camera.view[:3, 3]
    return np.where(s.drawn, -view[..., 2], 0.0)


def depth_scale(scene: Scene) -> float:
    """Depth's step, 1/scale units: the finest power of two (KITTI's 256 at most) at which the
    clip's farthest far plane still fits 16 bits; the same for every frame and shard."""
    aspect = scene.output.width / scene.output.height
    if scene.camera is None:
        far = auto_camera(scene, aspect).far
    else:
        frames = range(scene.output.frames)
        far = max(camera_at(scene, scene.frame_time(k), aspect).far for k in frames)
    scale = float(MAX_DEPTH_SCALE)
    while scale > 2.0**-8 and far * scale > 65535:
        scale /= 2
    return scale


def encode_depth(d: np.ndarray, scale: float) -> np.ndarray:
    """16-bit depth: round(depth * scale), 0 where there is none."""
    out: np.ndarray = np.clip(np.rint(d * scale), 0, 65535).astype(np.uint16)
    return out


def pixel_rays(camera: CameraState, width: int, height: int) -> np.ndarray:
    """(H, W, 3) unit directions through the pixels' centres, top row first."""
    x = ((np.arange(width) + 0.5) / width * 2 - 1) / camera.projection[0, 0]
    y = (1 - (np.arange(height) + 0.5) / height * 2) / camera.projection[1, 1]
    view = np.stack(np.broadcast_arrays(x[None, :], y[:, None], -1.0), -1)  # the view's axes
    rays = view @ camera.view[:3, :3]  # to the world: the view's rotation, inverted
    out: np.ndarray = rays / np.linalg.norm(rays, axis=-1, keepdims=True)
    return out


def sun_disc(camera: CameraState, sun: SunState, width: int, height: int) -> np.ndarray:
    """Where the sun's disc is, seen from the camera (its angular radius around its centre)."""
    centre = sun.position - camera.position
    centre = centre / np.linalg.norm(centre)
    out: np.ndarray = pixel_rays(camera, width, height) @ centre >= np.cos(sun.angular_radius)
    return out


def instance_ids(s: Surfaces, state: FrameState) -> np.ndarray:
    """16-bit ids (H×W): SKY, SUN, TERRAIN, CHIMNEYS, FIRST_BALLOON + i; one surface a pixel,
    never a blend."""
    height, width = s.kind.shape
    ids = np.full(s.kind.shape, SKY, np.uint16)
    ids[~s.drawn & sun_disc(state.camera, state.sun, width, height)] = SUN
    ids[s.kind == surfaces.surface_index(surfaces.TERRAIN)] = TERRAIN
    ids[s.kind == surfaces.surface_index(surfaces.CHIMNEY)] = CHIMNEYS
    balloon = s.balloon
    ids[balloon] = FIRST_BALLOON + s.index[balloon]
    return ids


def encode_normals(s: Surfaces) -> np.ndarray:
    """16-bit RGB: round((n + 1) / 2 * 65535), so n = value / 65535 * 2 - 1; 0 where none."""
    values = np.rint((s.normal.astype(np.float64) + 1) / 2 * 65535)
    return np.where(s.drawn[..., None], np.clip(values, 0, 65535), 0).astype(np.uint16)


def decode_normals(values: np.ndarray) -> np.ndarray:
    out: np.ndarray = values.astype(np.float64) / 65535 * 2 - 1
    return out


def yawed(angle: np.ndarray | float, v: np.ndarray) -> np.ndarray:
    """`v` (n×3) turned by `angle` (each row's, or one for all) about +Y, as balloon.vert turns
    a balloon by its yaw."""
    c, s = np.cos(angle), np.sin(angle)
    return np.stack([c * v[:, 0] + s * v[:, 2], v[:, 1], -s * v[:, 0] + c * v[:, 2]], axis=1)


def flow(
    s: Surfaces, now: FrameState, then: FrameState, width: int, height: int
) -> tuple[np.ndarray, np.ndarray]:
    """Optical flow from this frame to the next (H×W×2 pixels, x right and y down) and where it
    is known: each pixel's surface point carried to frame k+1 (the terrain and chimneys stay;
    a balloon's points move and turn with it) and projected by that frame's camera. Unknown on
    the sky and sun, and where the point is behind either camera."""
    drawn = s.drawn.ravel()
    points = s.position.reshape(-1, 3).astype(np.float64)[drawn]
    moved = points.copy()
    on_balloon = s.balloon.ravel()[drawn]
    i = s.index.ravel()[drawn][on_balloon]
    turn = then.yaw[i] - now.yaw[i]
    moved[on_balloon] = then.positions[i] + yawed(turn, points[on_balloon] - now.positions[i])
    start = now.camera.project(points, width, height)
    end = then.camera.project(moved, width, height)
    uv = np.zeros((height * width, 2))
    uv[drawn] = end[:, :2] - start[:, :2]
    valid = np.zeros(height * width, bool)
    valid[drawn] = (start[:, 2] > 0) & (end[:, 2] > 0)
    return uv.reshape(height, width, 2), valid.reshape(height, width)


def encode_flow(uv: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """KITTI's flow PNG: R, G = u, v * 64 + 2^15, B = 1 where valid (all 0 elsewhere, and where
    the flow is past what 16 bits hold, ±512 pixels)."""
    values = np.rint(uv * FLOW_SCALE + FLOW_ZERO)
    fits = valid & np.all((values >= 0) & (values <= 65535), axis=-1)
    out = np.zeros((*valid.shape, 3), np.uint16)
    out[fits, :2] = values[fits]
    out[fits, 2] = 1
    return out


def decode_flow(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    uv = (values[..., :2].astype(np.float64) - FLOW_ZERO) / FLOW_SCALE
    return uv, values[..., 2] > 0


# Each pass's 16-bit channels (annotations: the instance ids its masks are made from).
CHANNELS = {"depth": 1, "instance": 1, "normals": 3, "flow": 3, "annotations": 1}
PICTURE_CHANNELS = 3  # a picture pass beside them: its 8-bit RGB


def channel_slices(passes: tuple[str, ...]) -> dict[str, slice]:
    """Where each pass's channels lie in one frame's buffer of them all, in the order given."""
    out, at = {}, 0
    for name in passes:
        count = CHANNELS.get(name, PICTURE_CHANNELS)
        out[name] = slice(at, at + count)
        at += count
    return out


def encode(
    passes: tuple[str, ...],
    s: Surfaces,
    now: FrameState,
    then: FrameState | None,
    scale: float,
    out: np.ndarray,
) -> None:
    """Every ground-truth pass of `passes` into `out` (H×W×channels, uint16), at
    channel_slices' places (a picture pass's are the renderer's to fill); `then` (frame k+1) is
    needed by flow alone."""
    height, width = s.kind.shape
    ids = instance_ids(s, now) if {"instance", "annotations"} & set(passes) else None
    for name, where in channel_slices(passes).items():
        if name == "depth":
            out[..., where] = encode_depth(depth(s, now.camera), scale)[..., None]
        elif name in ("instance", "annotations"):
            assert ids is not None, "worked out above for either"
            out[..., where] = ids[..., None]
        elif name == "normals":
            out[..., where] = encode_normals(s)
        elif name == "flow":
            assert then is not None, "flow needs the next frame"
            out[..., where] = encode_flow(*flow(s, now, then, width, height))
