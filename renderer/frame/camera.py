"""Camera math (numpy): view and projection matrices, fitting a camera around points, and a
framing that keeps the sun (a direction: it is at infinity) in frame for any elevation."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike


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
        view: np.ndarray = (np.c_[points, np.ones(len(points))] @ self.view.T)[:, :3]
        return view

    def project(self, points: np.ndarray, width: int, height: int) -> np.ndarray:
        """World points → pixel (x, y) with y from the top row, and depth in front (+)."""
        p = np.c_[np.atleast_2d(points), np.ones(len(np.atleast_2d(points)))]
        clip = p @ (self.projection @ self.view).T
        ndc = clip[:, :3] / clip[:, 3:4]
        x = (ndc[:, 0] + 1) / 2 * width
        y = (1 - ndc[:, 1]) / 2 * height
        return np.stack([x, y, clip[:, 3]], axis=1)


def direction_from_angles(azimuth_deg: float, elevation_deg: float) -> np.ndarray:
    """Unit vector at an azimuth around +Y (from +Z towards +X) and an elevation above XZ."""
    az, el = np.radians(azimuth_deg), np.radians(elevation_deg)
    return np.array([np.sin(az) * np.cos(el), np.sin(el), np.cos(az) * np.cos(el)])


def look_at(eye: ArrayLike, target: ArrayLike, up: ArrayLike = (0.0, 1.0, 0.0)) -> np.ndarray:
    """The view matrix from eye towards target, `up` above; looking along `up` itself (straight
    down or up), the frame's top is towards -Z instead."""
    eye, target, up = (np.asarray(v, dtype=np.float64) for v in (eye, target, up))
    f = target - eye
    f /= np.linalg.norm(f)
    s = np.cross(f, up)
    if np.linalg.norm(s) < 1e-9:
        s = np.cross(f, [0.0, 0.0, -1.0])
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


def make_camera(
    position: ArrayLike, target: ArrayLike, fov: float, aspect: float, far: float
) -> CameraState:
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


def disc_in_frame(
    towards: np.ndarray,
    angular_radius: float,
    forward: np.ndarray,
    fov: float,
    aspect: float,
    margin: float,
) -> bool:
    """Whether a disc (a cone of `angular_radius` radians around the unit vector `towards`) lies
    inside the frame of a camera looking along `forward`, clear of the margin: inside each of
    the frustum's four side planes by at least its radius."""
    right = np.cross(forward, [0.0, 1.0, 0.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    x, y, z = towards @ right, towards @ up, towards @ forward
    ty = np.tan(np.radians(fov) / 2) * (1 - margin)
    half_y, half_x = np.arctan(ty), np.arctan(ty * aspect)
    inside = [
        z * np.sin(half_y) - y * np.cos(half_y),  # below the top plane, …
        z * np.sin(half_y) + y * np.cos(half_y),
        z * np.sin(half_x) - x * np.cos(half_x),
        z * np.sin(half_x) + x * np.cos(half_x),
    ]
    return bool(min(inside) >= np.sin(angular_radius))


def sun_framing(
    towards_sun: np.ndarray,
    angular_radius: float,
    azimuth: float,
    pitch: float,
    fov: float,
    aspect: float,
    margin: float,
    horizon: float = 0.4,
    widest: float = 140.0,
) -> tuple[np.ndarray, float]:
    """The view direction and vertical fov that keep the sun's disc in frame with the scene the
    subject: the framing's own pitch and fov while the sun fits; for a higher sun the camera
    first tilts up, but only until the horizon is `horizon` of the frame's height above its
    bottom (the ground below it, the balloons above), and only then widens its view just enough,
    tilting with it, the sun at the frame's top edge. Backing the camera off instead would
    shrink the valley to a strip at the bottom of a frame of haze; widening alone, at the
    framing's pitch, needs a 146° view for a sun at 60°; tilting alone loses the ground.
    Returns (forward, fov); a sun too high for `widest` gets the widest view."""

    def highest_pitch(f: float) -> float:
        """The pitch that puts the horizon at `horizon` of the frame's height."""
        return float(np.degrees(np.arctan((1 - 2 * horizon) * np.tan(np.radians(f) / 2))))

    def fits(p: float, f: float) -> bool:
        forward = direction_from_angles(azimuth, p)
        return disc_in_frame(towards_sun, angular_radius, forward, f, aspect, margin)

    def lowest(lo: float, hi: float, ok: Callable[[float], bool]) -> float:
        """The smallest x in [lo, hi] with ok(x), given ok(hi) (bisection: ok is monotone)."""
        for _ in range(40):
            mid = (lo + hi) / 2
            lo, hi = (lo, mid) if ok(mid) else (mid, hi)
        return hi

    tilt = max(pitch, highest_pitch(fov))
    if fits(pitch, fov):
        return direction_from_angles(azimuth, pitch), fov
    if fits(tilt, fov):
        return direction_from_angles(azimuth, lowest(pitch, tilt, lambda p: fits(p, fov))), fov

    def widened(f: float) -> bool:
        return fits(max(pitch, highest_pitch(f)), f)

    f = lowest(fov, widest, widened) if widened(widest) else widest
    return direction_from_angles(azimuth, max(pitch, highest_pitch(f))), f
