"""The sun: a direction at infinity, and the disc drawn along it from the camera."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from renderer.frame.camera import CameraState, direction_from_angles
from renderer.scene.model import Scene


@dataclass(frozen=True)
class SunState:
    direction: np.ndarray  # the light's incident vector L, from the sun towards the scene
    position: np.ndarray  # where the disc is drawn: `sun.distance` from the camera, towards the sun
    radius: float
    angular_radius: float  # the disc's radius seen from the camera, radians
    color: np.ndarray  # display colour
    intensity: float


def sun_state(scene: Scene, camera: CameraState) -> SunState:
    """The sun is at infinity: its light arrives along one direction everywhere, so its disc is
    drawn in that direction from the camera, wherever the camera is; disc, sky glow and shading
    agree for every elevation and azimuth."""
    s = scene.sun
    towards_sun = direction_from_angles(s.azimuth, s.elevation)
    position = camera.position + towards_sun * s.distance
    return SunState(
        -towards_sun,
        position,
        s.radius,
        sun_angular_radius(scene),
        np.asarray(s.color, float),
        s.intensity,
    )


def sun_angular_radius(scene: Scene) -> float:
    return float(np.arcsin(min(scene.sun.radius / scene.sun.distance, 1.0)))
