"""A frame's annotations (numpy only): the camera's intrinsics and extrinsics, and each balloon's
3-D position, 2-D box, mask (COCO's run-length encoding) and visible fraction, from the instance
ids (frame/ground_truth.instance_ids) and the frame state.

The visible fraction is the balloon's pixels in the instance pass over the pixels its own
silhouette covers in frame, nothing in front: the envelope's convex outline and the basket's and
rigging's triangles, projected and sampled at the pixels' centres as the rasteriser samples them.
So terrain, chimneys and other balloons in front count as occlusion; the frame's edge does not
(a balloon half out of frame, nothing in front, is 1).
"""

from __future__ import annotations

import functools
from typing import Any

import numpy as np

from renderer.frame import geometry
from renderer.frame.camera import CameraState
from renderer.frame.ground_truth import FIRST_BALLOON, yawed
from renderer.frame.lod import ENVELOPE_LODS, envelope_lod
from renderer.frame.state import FrameState

# OpenCV's camera axes (x right, y down, z forward) from the view's (x right, y up, -z forward).
_GL_TO_CV = np.diag([1.0, -1.0, -1.0, 1.0])


def camera_record(camera: CameraState, width: int, height: int) -> dict[str, Any]:
    """Intrinsics K (pixels, origin at the top-left pixel's corner, y down) and extrinsics
    world_to_camera (OpenCV axes, so K @ world_to_camera projects), and the GL view matrix."""
    fx, fy = camera.projection[0, 0] * width / 2, camera.projection[1, 1] * height / 2
    return {
        "width": width,
        "height": height,
        "K": [[fx, 0.0, width / 2], [0.0, fy, height / 2], [0.0, 0.0, 1.0]],
        "world_to_camera": (_GL_TO_CV @ camera.view).tolist(),
        "gl_view": camera.view.tolist(),
        "position": camera.position.tolist(),
        "fov_deg": camera.fov,
        "near": camera.near,
        "far": camera.far,
    }


def rle(mask: np.ndarray) -> dict[str, Any]:
    """COCO's uncompressed run-length encoding: runs down the columns, starting with a run of 0s."""
    flat = mask.ravel(order="F").astype(np.int8)
    edges = [0, *(np.flatnonzero(np.diff(flat)) + 1).tolist(), len(flat)]
    counts = np.diff(edges).tolist()
    if flat[0]:
        counts = [0, *counts]
    return {"counts": counts, "size": [int(mask.shape[0]), int(mask.shape[1])]}


def box(mask: np.ndarray) -> list[int]:
    """COCO's [x, y, width, height] of the pixels set, in whole pixels."""
    ys, xs = np.nonzero(mask)
    return [
        int(xs.min()),
        int(ys.min()),
        int(xs.max() - xs.min() + 1),
        int(ys.max() - ys.min() + 1),
    ]


def _hull(points: np.ndarray) -> np.ndarray:
    """The convex hull of 2-D points, in order round it (Andrew's monotone chain)."""
    pts = sorted(set(map(tuple, np.round(points, 6))))
    if len(pts) < 3:
        return np.array(pts)

    def half(seq: list[tuple[float, float]]) -> list[tuple[float, float]]:
        out: list[tuple[float, float]] = []
        for p in seq:
            while len(out) >= 2 and _cross(out[-2], out[-1], p) <= 0:
                out.pop()
            out.append(p)
        return out[:-1]

    return np.array(half(pts) + half(pts[::-1]))


def _cross(o: tuple[float, float], a: tuple[float, float], b: tuple[float, float]) -> float:
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def _fill_convex(mask: np.ndarray, polygons: np.ndarray) -> None:
    """Set the pixels whose centres lie inside any of the convex polygons ((n, k, 2): n of k
    corners each, in order either way round)."""
    if polygons.shape[1] < 3:
        return
    height, width = mask.shape
    corners = polygons.reshape(-1, 2)
    x0, y0 = np.maximum(np.floor(corners.min(axis=0)).astype(int), 0)
    x1, y1 = np.minimum(np.ceil(corners.max(axis=0)).astype(int), [width, height])
    if x0 >= x1 or y0 >= y1:
        return
    yy, xx = np.mgrid[y0:y1, x0:x1] + 0.5
    a = polygons[..., None, None]  # (n, k, 2, 1, 1)
    b = np.roll(polygons, -1, axis=1)[..., None, None]
    side = (b[:, :, 0] - a[:, :, 0]) * (yy - a[:, :, 1]) - (b[:, :, 1] - a[:, :, 1]) * (
        xx - a[:, :, 0]
    )
    inside = np.all(side >= 0, axis=1) | np.all(side <= 0, axis=1)
    mask[y0:y1, x0:x1] |= inside.any(axis=0)


@functools.lru_cache(maxsize=8)
def _outline_points(stretch: float, level: int) -> tuple[np.ndarray, np.ndarray]:
    """Object-space points of the envelope (the vertices of mesh `level`, deformed) and the
    basket's and rigging's triangles' corners."""
    sphere = geometry.sphere(*ENVELOPE_LODS[level]).vertices[:, :3]
    rig = geometry.basket_and_rigging(stretch).vertices[:, :3]
    return geometry.deform_envelope(sphere, stretch), rig


def silhouette(
    state: FrameState, i: int, stretch: float, width: int, height: int
) -> np.ndarray | None:
    """The pixels balloon i would cover with nothing in front; None if any of it is behind the
    camera's near plane (no outline to speak of)."""

    def world(points: np.ndarray) -> np.ndarray:
        out: np.ndarray = state.positions[i] + yawed(state.yaw[i], points * state.size[i])
        return out

    cam = state.camera
    # The mesh the renderer drew it with (from float32 rows, as it places them): a finer one's
    # outline is up to lod.OUTLINE_ERROR_PX wider, pixels no surface of it covers.
    rows = state.positions.astype(np.float32), state.size.astype(np.float32)
    envelope, rig = _outline_points(stretch, int(envelope_lod(*rows, cam, height)[i]))
    flat = cam.project(world(envelope), width, height)
    triangles = cam.project(world(rig), width, height)
    if min(flat[:, 2].min(), triangles[:, 2].min()) <= cam.near:
        return None
    mask = np.zeros((height, width), bool)
    _fill_convex(mask, _hull(flat[:, :2])[None])
    _fill_convex(mask, triangles[:, :2].reshape(-1, 3, 2))
    return mask


def frame_record(
    ids: np.ndarray, state: FrameState, stretch: float, with_masks: bool = True
) -> dict[str, Any]:
    """Frame k's annotations: its camera and every balloon (those in view with their box, mask
    and visible fraction)."""
    height, width = ids.shape
    balloons = []
    for i in range(len(state.positions)):
        mask = ids == FIRST_BALLOON + i
        entry: dict[str, Any] = {
            "index": i,
            "instance_id": FIRST_BALLOON + i,
            "position": state.positions[i].tolist(),
            "radius": float(state.size[i]),
            "area": int(mask.sum()),
            "visible_fraction": 0.0,
        }
        if entry["area"]:
            alone = silhouette(state, i, stretch, width, height)
            whole = entry["area"] if alone is None else max(int((alone | mask).sum()), 1)
            entry["visible_fraction"] = round(entry["area"] / whole, 6)
            entry["bbox"] = box(mask)
            if with_masks:
                entry["segmentation"] = rle(mask)
        balloons.append(entry)
    return {
        "frame": state.frame,
        "time": state.time,
        "camera": camera_record(state.camera, width, height),
        "balloons": balloons,
    }
