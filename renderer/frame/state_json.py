"""FrameState as plain JSON data, for `cappa state` and for scripts."""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

import numpy as np

from renderer.frame.motion import fleet
from renderer.frame.state import FrameState
from renderer.scene.model import Scene


def _v(a: Iterable[float]) -> list[float]:
    return [round(float(x), 6) for x in a]


def state_to_dict(scene: Scene, state: FrameState) -> dict[str, Any]:
    f = fleet(scene)
    balloons = []
    for i, kind in enumerate(state.kinds):
        entry = {
            "index": i,
            "motion": kind,
            "position": _v(state.positions[i]),
            "size": round(float(state.size[i]), 6),
            "envelope_texture": int(state.texture[i]),
            "light": {
                "position": _v(state.light_position[i]),
                "color": _v(state.light_color[i]),
                "intensity": round(float(state.light_intensity[i]), 6),
                "range": round(float(state.light_range[i]), 6),
            },
        }
        details = f.of_balloon[i].describe(i)
        if details is not None:
            entry[kind] = details
        balloons.append(entry)
    cam, sun = state.camera, state.sun
    return {
        "time": state.time,
        "frame": state.frame,
        "camera": {"position": _v(cam.position), "target": _v(cam.target), "fov": cam.fov},
        "sun": {
            "direction": _v(sun.direction),
            "color": _v(sun.color),
            "position": _v(sun.position),
            "radius": sun.radius,
            "angular_radius_deg": round(float(np.degrees(sun.angular_radius)), 6),
            "intensity": sun.intensity,
        },
        "balloons": balloons,
    }
