"""How far each balloon's light reaches: as far as the picture can show it."""

from __future__ import annotations

import numpy as np

from renderer.frame.exposure import exposure
from renderer.frame.tonemap import STEP, steepest_slope
from renderer.scene.model import Scene

# The largest a surface can reflect of a light: albedo 1 facing it plus the envelopes' highlight
# (k_s = 0.22 in glsl/balloon.frag).
MAX_RESPONSE = 1.25
# The window that takes a light to 0 at its range also takes light inside it: at most this many
# times what the light gives at its range (2u² - u⁶ at u⁴ = 2/3, u = d / range, where the
# falloff is inverse-square; less where it is flatter).
WINDOW_LOSS = 1.0887


def light_reach(scene: Scene, intensity: np.ndarray) -> np.ndarray:
    """Each light's range: `balloons.light.range` if the scene sets one, else where the lights
    stop mattering to the picture. A light's falloff is I · f² / (f² + d²) (inverse square beyond
    the falloff distance f), windowed to 0 at its range. With n lights, each range is where the
    light gives the brightest surface there is (MAX_RESPONSE: white albedo plus the shiniest
    highlight) a radiance `a` with n · WINDOW_LOSS · a · steepest_slope = half an 8-bit step: all
    that the n windows leave out, together, moves no pixel by more than half a step, on any
    background (the display curve is nowhere steeper), so the light sum is exact in 8 bits. That
    is d = f · sqrt(I · MAX_RESPONSE / a - 1)."""
    light = scene.balloons.light
    intensity = np.asarray(intensity, dtype=np.float64)
    if light.range is not None:
        return np.full(intensity.shape, float(light.range))
    slope = steepest_slope(exposure(scene))
    faintest = 0.5 * STEP / (slope * WINDOW_LOSS * max(intensity.size, 1))
    ratio = np.maximum(intensity * MAX_RESPONSE / faintest - 1.0, 1e-6)
    return np.asarray(light.falloff * np.sqrt(ratio))
