"""Per frame, which balloons to draw first and with how fine an envelope mesh (numpy, no GL).

Near balloons are drawn first (and before the terrain), so the depth test rejects what they hide
before it is shaded. An envelope's mesh is chosen by its radius on screen so that the polygon never
strays more than about 0.3 px from the true outline: a 12-sided one below 8 px of radius, while
one that fills the frame gets 48 sides.
"""

from __future__ import annotations

import numpy as np

from .camera import CameraState

# (longitudes, latitudes, smallest on-screen radius in pixels it is used for), finest first.
ENVELOPE_LODS = ((48, 32, 24.0), (24, 16, 8.0), (12, 8, 0.0))


def draw_order(positions: np.ndarray, camera: CameraState) -> np.ndarray:
    """Indices of the balloons, nearest first."""
    view = np.c_[positions, np.ones(len(positions))] @ camera.view.T
    return np.argsort(view[:, 2] * -1.0, kind="stable")


def envelope_lod(
    positions: np.ndarray, radii: np.ndarray, camera: CameraState, height: int
) -> np.ndarray:
    """Per balloon, the index into ENVELOPE_LODS of the mesh to draw it with."""
    view = np.c_[positions, np.ones(len(positions))] @ camera.view.T
    depth = np.maximum(-view[:, 2] - radii, 1e-3)  # the nearest point of its bounding sphere
    pixels = radii * camera.projection[1, 1] * height / 2 / depth
    level = np.full(len(positions), len(ENVELOPE_LODS) - 1)
    for i in reversed(range(len(ENVELOPE_LODS))):
        level[pixels >= ENVELOPE_LODS[i][2]] = i
    return level
