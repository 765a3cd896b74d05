"""The automatic camera (a scene that sets none): it frames the terrain, every balloon's whole
path and the sun, the same for every frame of a scene. A scene's own camera: camera_paths.py."""

from __future__ import annotations

import functools

import numpy as np

from renderer.frame.camera import (
    CameraState,
    direction_from_angles,
    fit_camera,
    make_camera,
    sun_framing,
)
from renderer.frame.geometry import mouth_y
from renderer.frame.motion import fleet
from renderer.frame.sun import sun_angular_radius
from renderer.frame.terrain_data import height_field
from renderer.scene.model import Scene


def points_of_interest(scene: Scene) -> np.ndarray:
    """What the automatic camera keeps in frame: the terrain, every balloon's whole path (not its
    position now, so the camera does not depend on time). The sun, a direction, is kept in
    frame by the view's direction and width (camera.sun_framing)."""
    f, b = fleet(scene), scene.balloons
    field = height_field(scene.terrain, scene.seed)
    # The ground at the centre of the flight area (the terrain runs on out to the horizon).
    cx, cz = b.center
    pts = [np.array([[cx, float(field.world_height(cx, cz)), cz]])]
    for i, motion in enumerate(f.of_balloon):
        top = f.size[i] * 1.05
        bottom = f.size[i] * (1.8 - mouth_y(b.stretch))
        ring, lift = motion.extent(i)
        pts += [ring + [0, top + lift, 0], ring - [0, bottom + lift, 0]]
    return np.concatenate(pts)


@functools.lru_cache(maxsize=16)
def auto_camera(scene: Scene, aspect: float) -> CameraState:
    fr, sun = scene.framing, scene.sun
    forward, fov = sun_framing(
        direction_from_angles(sun.azimuth, sun.elevation),
        sun_angular_radius(scene),
        sun.azimuth + fr.azimuth,  # towards the sunset, a little aside
        fr.pitch,
        fr.fov,
        aspect,
        fr.margin,
    )
    camera = fit_camera(points_of_interest(scene), forward, fov, aspect, fr.margin)
    # The far plane behind the sun's disc, whose distance is from the camera.
    far = max(camera.far, 1.05 * (sun.distance + sun.radius))
    return make_camera(camera.position, camera.target, fov, aspect, far)
