"""The display curve in numpy, as glsl/common.glsl applies it: exposure, ACES, sRGB encoding.

The lights use it to decide what the picture can show: a light's range ends where it adds less
than half an 8-bit step, and the many-light approximation keeps its error below one step.
"""

from __future__ import annotations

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


def faintest_visible(exposure: float = 1.0, steps: float = 0.5) -> float:
    """The linear radiance that, alone on black, displays as `steps` 8-bit steps (bisection: the
    curve is increasing)."""
    lo, hi = 0.0, 1.0
    for _ in range(60):
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if display(mid, exposure) < steps * STEP else (lo, mid)
    return hi
