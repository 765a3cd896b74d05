"""How far each balloon's light reaches: as far as the picture can show it."""

from __future__ import annotations

import numpy as np

from renderer.frame.exposure import exposure
from renderer.frame.tonemap import faintest_visible
from renderer.scene.model import Scene

# The largest a surface can reflect of a light: albedo 1 facing it plus the envelopes' highlight
# (k_s = 0.22 in glsl/balloon.frag).
MAX_RESPONSE = 1.25


def light_reach(scene: Scene, intensity: np.ndarray) -> np.ndarray:
    """Each light's range: `balloons.light.range` if the scene sets one, else where the lights
    stop mattering to the picture. A light's falloff is I · f² / (f² + d²) (inverse square beyond
    the falloff distance f); on the brightest surface there is (MAX_RESPONSE: white albedo plus
    the shiniest highlight) it adds less than 1/n of half an 8-bit step after tone mapping beyond
    d = f · sqrt(I · MAX_RESPONSE · n / faintest - 1), for n lights: so the tails that the windows
    taking each light to 0 there leave out, all n of them together, change no pixel by more than
    that half step (one light's half step would let a crowd's tails add up to steps: 3 at 1,000
    balloons under the crowd's exposure)."""
    light = scene.balloons.light
    intensity = np.asarray(intensity, dtype=np.float64)
    if light.range is not None:
        return np.full(intensity.shape, float(light.range))
    faintest = faintest_visible(exposure(scene)) / max(intensity.size, 1)
    ratio = np.maximum(intensity * MAX_RESPONSE / faintest - 1.0, 1e-6)
    return np.asarray(light.falloff * np.sqrt(ratio))
