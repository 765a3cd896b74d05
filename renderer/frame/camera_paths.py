"""The scene's own camera at time t: fixed, or along one path (orbit, dolly, follow, keyframes).
Each is a pure function of the scene and t, as everything that moves is, so a frame's camera is
the same whether it is rendered alone, in a shard or in a full run.

A pose is (position, target, fov). Poses between keys are cubic Hermite curves in time (position,
target and fov alike), so a path passes through its keys with a continuous velocity; easing sets
the velocity at a key to zero. A pose under the ground is lifted to CLEARANCE above it (with a
warning): the path is the user's, but a camera inside the land shows nothing.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import NamedTuple

import numpy as np

from renderer.frame.camera import CameraState, direction_from_angles, make_camera
from renderer.frame.motion import fleet
from renderer.frame.terrain_data import height_field
from renderer.notices import warn
from renderer.scene.model import Dolly, Follow, Key, Orbit, Scene

CLEARANCE = 2.0  # world units: the least height of a camera above the ground under it
FOLLOW_SAMPLES = 33  # points of the balloon's path averaged for a followed camera's position
# Hermite weights of the eased unit move from 0 to 1 (h(0) = 0, h(1) = 1): the velocity at an
# eased end is zero, at a linear end that of the straight move.
_EASE = {
    "linear": lambda u: u,
    "ease-in": lambda u: 2 * u * u - u**3,
    "ease-out": lambda u: u + u * u - u**3,
    "ease-in-out": lambda u: 3 * u * u - 2 * u**3,
}


class Pose(NamedTuple):
    position: np.ndarray  # (3,)
    target: np.ndarray  # (3,)
    fov: float


def camera_at(scene: Scene, t: float, aspect: float) -> CameraState:
    """The scene's camera (scene.camera is set) at time t."""
    pose = lifted(scene, path_pose(scene, t), t)
    distance = float(np.linalg.norm(pose.position - pose.target))
    far = 2.5 * (scene.sun.distance + distance)
    return make_camera(pose.position, pose.target, pose.fov, aspect, far)


def path_pose(scene: Scene, t: float) -> Pose:
    """The pose the camera's path gives at t, before any lift above the ground."""
    c = scene.camera
    assert c is not None, "for a scene that sets its camera"
    if c.orbit is not None:
        return orbit_pose(scene, c.orbit, t)
    if c.dolly is not None:
        return dolly_pose(scene, c.dolly, t)
    if c.follow is not None:
        return follow_pose(scene, c.follow, t)
    if c.keyframes is not None:
        return keyframe_pose(c.keyframes, t)
    assert c.position is not None, "the model gives a camera one kind"
    return Pose(np.array(c.position, float), np.array(c.target, float), c.fov)


def orbit_center(scene: Scene, orbit: Orbit) -> np.ndarray:
    if orbit.center is not None:
        return np.array(orbit.center, float)
    b = scene.balloons
    return np.array([b.center[0], (b.height[0] + b.height[1]) / 2, b.center[1]])


def orbit_pose(scene: Scene, orbit: Orbit, t: float) -> Pose:
    """At `start + speed·t` degrees round the centre from the side away from the sun."""
    center = orbit_center(scene, orbit)
    away = -direction_from_angles(scene.sun.azimuth + orbit.start + orbit.speed * t, 0.0)
    position = center + orbit.radius * away + [0.0, orbit.height, 0.0]
    return Pose(position, center, orbit.fov)


def dolly_pose(scene: Scene, dolly: Dolly, t: float) -> Pose:
    o = scene.output
    begin, end = dolly.span or (o.start, scene.frame_time(o.frames - 1))
    u = 1.0 if end <= begin else min(max((t - begin) / (end - begin), 0.0), 1.0)
    h = _EASE[dolly.easing](u)
    a, b = dolly.start, dolly.end
    return Pose(
        np.array(a.position) + h * np.subtract(b.position, a.position),
        np.array(a.target) + h * np.subtract(b.target, a.target),
        a.fov + h * (b.fov - a.fov),
    )


def follow_pose(scene: Scene, follow: Follow, t: float) -> Pose:
    """The balloon's own position as the target; the camera at the offset from its path averaged
    over a Gaussian window centred on t (its bob and the physics' jitter smoothed out)."""
    f = fleet(scene)
    here = f.position_of(follow.balloon, t)
    if follow.smoothing > 0:
        sigma = follow.smoothing / 4  # the window: two standard deviations each side
        offsets = np.linspace(-2 * sigma, 2 * sigma, FOLLOW_SAMPLES)
        weights = np.exp(-0.5 * (offsets / sigma) ** 2)
        path = np.array([f.position_of(follow.balloon, t + dt) for dt in offsets])
        smoothed = weights @ path / weights.sum()
    else:
        smoothed = here
    return Pose(smoothed + np.array(follow.offset), here, follow.fov)


def keyframe_pose(keys: tuple[Key, ...], t: float) -> Pose:
    """Through every key with a continuous velocity: cubic Hermite in time, Catmull–Rom tangents
    at inner keys, zero at the first and the last (the pose holds before and after) and at a key
    where an adjacent move eases."""
    times = np.array([k.time for k in keys])
    poses = np.array([[*k.position, *k.target, k.fov] for k in keys])
    if t <= times[0] or len(keys) == 1:
        return _pose(poses[0])
    if t >= times[-1]:
        return _pose(poses[-1])
    i = int(np.searchsorted(times, t, side="right") - 1)
    tangents = _tangents(keys, times, poses)
    span = times[i + 1] - times[i]
    u = (t - times[i]) / span
    h00, h10 = 2 * u**3 - 3 * u**2 + 1, u**3 - 2 * u**2 + u
    h01, h11 = -2 * u**3 + 3 * u**2, u**3 - u**2
    row = (
        h00 * poses[i]
        + h10 * span * tangents[i]
        + h01 * poses[i + 1]
        + h11 * span * tangents[i + 1]
    )
    return _pose(row)


def _tangents(keys: tuple[Key, ...], times: np.ndarray, poses: np.ndarray) -> np.ndarray:
    """Each key's velocity (per second) of position, target and fov."""
    tangents = np.zeros_like(poses)
    for k in range(1, len(keys) - 1):
        at_rest = keys[k - 1].easing in ("ease-out", "ease-in-out") or keys[k].easing in (
            "ease-in",
            "ease-in-out",
        )
        if not at_rest:
            tangents[k] = (poses[k + 1] - poses[k - 1]) / (times[k + 1] - times[k - 1])
    return tangents


def _pose(row: np.ndarray) -> Pose:
    return Pose(row[:3].copy(), row[3:6].copy(), float(row[6]))


def lifted(scene: Scene, pose: Pose, t: float) -> Pose:
    """The pose with its position at least CLEARANCE above the ground under it (the height map;
    beyond it, its nearest edge), said once in a warning."""
    ground = _ground(scene)(float(pose.position[0]), float(pose.position[2]))
    lowest = ground + CLEARANCE
    if pose.position[1] >= lowest:
        return pose
    below = float(lowest - pose.position[1])
    warn(
        f"camera: the path comes within {CLEARANCE:g} units of the ground or under it (first at"
        f" t = {t:g} s, {below:.3g} units too low): lifted to {CLEARANCE:g} above it there"
    )
    position = pose.position.copy()
    position[1] = lowest
    return Pose(position, pose.target, pose.fov)


@functools.lru_cache(maxsize=16)
def _ground(scene: Scene) -> Callable[[float, float], float]:
    return height_field(scene.terrain, scene.seed).height_at()
