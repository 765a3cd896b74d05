"""Camera math (numpy): view and projection matrices, and fitting a camera around points."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class CameraState:
    position: np.ndarray
    target: np.ndarray
    fov: float  # vertical, degrees
    near: float
    far: float
    view: np.ndarray  # 4×4, column vectors (p_view = view @ p)
    projection: np.ndarray  # 4×4, OpenGL clip space

    def to_view(self, points: np.ndarray) -> np.ndarray:
        """World points → view space (n, 3): the camera at the origin looking down -z."""
        points = np.atleast_2d(points)
        return (np.c_[points, np.ones(len(points))] @ self.view.T)[:, :3]

    def project(self, points: np.ndarray, width: int, height: int) -> np.ndarray:
        """World points → pixel (x, y) with y from the top row, and depth in front (+)."""
        p = np.c_[np.atleast_2d(points), np.ones(len(np.atleast_2d(points)))]
        clip = p @ (self.projection @ self.view).T
        ndc = clip[:, :3] / clip[:, 3:4]
        x = (ndc[:, 0] + 1) / 2 * width
        y = (1 - ndc[:, 1]) / 2 * height
        return np.stack([x, y, clip[:, 3]], axis=1)


def look_at(eye, target, up=(0.0, 1.0, 0.0)) -> np.ndarray:
    eye, target, up = (np.asarray(v, dtype=np.float64) for v in (eye, target, up))
    f = target - eye
    f /= np.linalg.norm(f)
    s = np.cross(f, up)
    s /= np.linalg.norm(s)
    u = np.cross(s, f)
    m = np.identity(4)
    m[0, :3], m[1, :3], m[2, :3] = s, u, -f
    m[:3, 3] = -m[:3, :3] @ eye
    return m


def perspective(fov_deg: float, aspect: float, near: float, far: float) -> np.ndarray:
    f = 1.0 / np.tan(np.radians(fov_deg) / 2)
    m = np.zeros((4, 4))
    m[0, 0], m[1, 1] = f / aspect, f
    m[2, 2], m[2, 3] = (far + near) / (near - far), 2 * far * near / (near - far)
    m[3, 2] = -1.0
    return m


def make_camera(position, target, fov: float, aspect: float, far: float) -> CameraState:
    position, target = np.asarray(position, float), np.asarray(target, float)
    near = max(0.05, 0.002 * far)
    return CameraState(
        position,
        target,
        fov,
        near,
        far,
        look_at(position, target),
        perspective(fov, aspect, near, far),
    )


def fit_camera(
    points: np.ndarray, forward: np.ndarray, fov: float, aspect: float, margin: float
) -> CameraState:
    """The nearest camera looking along `forward` that sees every point inside the margin.

    In the camera basis a point (x, y, z) is in frame when |x - a| ≤ tx·(z + d) (and likewise
    for y), with (a, b) the camera's sideways offset and d its distance back: each axis gives
    the smallest d in closed form, and the larger of the two frames both.
    """
    forward = forward / np.linalg.norm(forward)
    right = np.cross(forward, [0.0, 1.0, 0.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    origin = points.mean(axis=0)
    rel = points - origin
    x, y, z = rel @ right, rel @ up, rel @ forward
    ty = np.tan(np.radians(fov) / 2) * (1 - margin)
    tx = ty * aspect

    def solve(coord: np.ndarray, t: float) -> tuple[float, float]:
        high, low = np.max(coord / t - z), np.max(-coord / t - z)
        return t * (high - low) / 2, (high + low) / 2

    a, dx = solve(x, tx)
    b, dy = solve(y, ty)
    d = max(dx, dy)
    position = origin + a * right + b * up - d * forward
    far = float(np.max(np.linalg.norm(points - position, axis=1))) * 1.5
    return make_camera(position, position + forward * d, fov, aspect, far)
