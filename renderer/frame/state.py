"""frame_state(scene, t): where everything is at time t, assembled from the balloons' motion, the
camera, the sun and the lights' reach. Pure numpy; no GL, no clock."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from renderer.frame.burners import burst_levels, light_intensity
from renderer.frame.camera import CameraState
from renderer.frame.camera_paths import camera_at
from renderer.frame.framing import auto_camera
from renderer.frame.light_reach import light_reach
from renderer.frame.motion import balloon_positions, fleet
from renderer.frame.sun import SunState, sun_state
from renderer.scene.model import Scene


@dataclass(frozen=True)
class FrameState:
    time: float
    frame: int | None
    camera: CameraState
    sun: SunState
    kinds: tuple[str, ...]
    positions: np.ndarray  # (n, 3) envelope centres, world space
    yaw: np.ndarray  # (n,)
    size: np.ndarray  # (n,) envelope radii
    texture: np.ndarray  # (n,) envelope texture index
    light_position: np.ndarray  # (n, 3)
    light_color: np.ndarray  # (n, 3) display colour
    light_intensity: np.ndarray  # (n,)
    light_range: np.ndarray  # (n,) no light reaches further (see light_reach)
    burst: np.ndarray  # (n,) how far each burner is into a burst: 0 its pilot glow, 1 full


def frame_state(scene: Scene, t: float, frame: int | None = None) -> FrameState:
    f = fleet(scene)
    positions = balloon_positions(scene, t)
    yaw = f.spin[:, 0] + f.spin[:, 1] * t
    offset = scene.balloons.light.offset * f.size
    light_position = positions + np.stack([np.zeros_like(offset), offset, np.zeros_like(offset)], 1)
    aspect = scene.output.width / scene.output.height
    camera = camera_at(scene, t, aspect) if scene.camera else auto_camera(scene, aspect)
    return FrameState(
        time=t,
        frame=frame,
        camera=camera,
        sun=sun_state(scene, camera),
        kinds=f.kinds,
        positions=positions,
        yaw=yaw,
        size=f.size,
        texture=f.texture,
        light_position=light_position,
        light_color=f.light_color,
        light_intensity=(intensity := light_intensity(scene, t)),
        light_range=light_reach(scene, intensity),
        burst=burst_levels(scene, t),
    )
