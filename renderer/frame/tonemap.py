"""The display curve in numpy, as glsl/common.glsl applies it: exposure, ACES, sRGB encoding.

The lights use it to decide what the picture can show: the lights' ranges end where all that
they leave out moves no pixel by half an 8-bit step, whatever the pixel shows (steepest_slope).
"""

from __future__ import annotations

import functools

import numpy as np
from numpy.typing import ArrayLike, NDArray

STEP = 1.0 / 255.0  # one 8-bit step of the displayed value


def aces(value: ArrayLike) -> NDArray[np.float64]:
    c = np.asarray(value, dtype=np.float64)
    return np.clip((c * (2.51 * c + 0.03)) / (c * (2.43 * c + 0.59) + 0.14), 0.0, 1.0)


def srgb_to_linear(value: ArrayLike) -> NDArray[np.float64]:
    c = np.asarray(value, dtype=np.float64)
    linear: NDArray[np.float64] = np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)
    return linear


def linear_to_srgb(value: ArrayLike) -> NDArray[np.float64]:
    c = np.clip(np.asarray(value, dtype=np.float64), 0.0, 1.0)
    encoded: NDArray[np.float64] = np.where(
        c < 0.0031308, c * 12.92, 1.055 * np.power(c, 1.0 / 2.4) - 0.055
    )
    return encoded


def display(hdr: ArrayLike, exposure: float = 1.0) -> NDArray[np.float64]:
    """Linear HDR radiance → displayed value in [0, 1] (what the shaders' display() returns)."""
    return linear_to_srgb(aces(np.asarray(hdr, dtype=np.float64) * exposure))


@functools.lru_cache(maxsize=64)
def steepest_slope(exposure: float = 1.0) -> float:
    """The display curve's largest slope, displayed value per unit of linear radiance, anywhere:
    ACES's toe makes it steeper a little above black than at black (6.4 near 0.009 at exposure
    1), so a radiance of half a step over it moves no pixel by more than half a step, dark or
    bright. Cached: every frame's state asks for it."""
    x = np.geomspace(1e-5, 20.0, 20000) / exposure
    return float(np.max(np.diff(display(x, exposure)) / np.diff(x)))
