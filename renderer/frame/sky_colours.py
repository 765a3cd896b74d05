"""The sky's colours for the sun's elevation: the scene's `sky` colours are the dawn sky, with the
sun at the horizon; as the sun climbs they turn to a day sky, reached at 60 degrees.

A fit of our own (not Preetham's): the colours are mixed by how much less air the sunlight
crosses than at dawn, x = (sin e - sin e0) / (sin 60° - sin e0) (the air mass is about 1 / sin e
above a few degrees), eased as 1 - (1 - x)², so a low sun turns the sky quickly, as a real one
does, and the day sky is reached smoothly. The haze is drawn in the sky's colour, so it follows.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from renderer.frame.tonemap import srgb_to_linear
from renderer.scene.model import Scene

DAWN_ELEVATION = 4.5  # degrees: the scene's own colours up to here (the bundled scene's sun)
DAY_ELEVATION = 60.0  # degrees: the day sky from here up
# Display colours of a clear day sky (deep blue overhead, pale blue-white at the horizon, a
# white glow around the sun, a blue skylight).
DAY_ZENITH = (0.20, 0.42, 0.82)
DAY_HORIZON = (0.68, 0.80, 0.94)
DAY_GLOW = (1.0, 0.96, 0.88)
DAY_AMBIENT = (0.45, 0.58, 0.86)


@dataclass(frozen=True)
class SkyColours:
    """Linear colours: the sky's gradient, the glow (times the sun's intensity), the ambient
    (times its intensity)."""

    zenith: tuple[float, float, float]
    horizon: tuple[float, float, float]
    glow: tuple[float, float, float]
    ambient: tuple[float, float, float]


def day_share(elevation: float) -> float:
    """0 at dawn (the scene's colours), 1 for a day sky; increasing in between."""
    s = np.sin(np.radians([elevation, DAWN_ELEVATION, DAY_ELEVATION]))
    x = float(np.clip((s[0] - s[1]) / (s[2] - s[1]), 0.0, 1.0))
    return 1.0 - (1.0 - x) ** 2


def sky_colours(scene: Scene) -> SkyColours:
    sky, sun = scene.sky, scene.sun
    w = day_share(sun.elevation)

    def mixed(
        dawn: tuple[float, ...], day: tuple[float, ...], gain: float
    ) -> tuple[float, float, float]:
        linear = srgb_to_linear((1.0 - w) * np.asarray(dawn) + w * np.asarray(day)) * gain
        return (float(linear[0]), float(linear[1]), float(linear[2]))

    return SkyColours(
        mixed(sky.zenith, DAY_ZENITH, 1.0),
        mixed(sky.horizon, DAY_HORIZON, 1.0),
        mixed(sky.glow, DAY_GLOW, sun.intensity),
        mixed(sky.ambient, DAY_AMBIENT, sky.ambient_intensity),
    )
