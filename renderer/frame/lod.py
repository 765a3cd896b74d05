"""Per frame, which balloons to draw first and with how fine an envelope mesh (numpy, no GL).

Near balloons are drawn first (and before the terrain), so the depth test rejects what they hide
before it is shaded. An envelope's mesh is the coarsest whose outline strays at most
OUTLINE_ERROR_PX from the true circle at its radius on screen: an n-gon of radius r is
r (1 - cos(pi / n)) inside it, so 12 sides up to 8.8 px, 24 up to 35 px, 48 beyond.
"""

from __future__ import annotations

import numpy as np

from renderer.frame.camera import CameraState

# (longitudes, latitudes) of the envelope meshes, finest first.
ENVELOPE_LODS = ((48, 32), (24, 16), (12, 8))
OUTLINE_ERROR_PX = 0.3


def largest_radius_px(longitudes: int) -> float:
    """The largest on-screen radius a mesh of this many sides draws within OUTLINE_ERROR_PX."""
    return float(OUTLINE_ERROR_PX / (1.0 - np.cos(np.pi / longitudes)))


def draw_order(positions: np.ndarray, camera: CameraState) -> np.ndarray:
    """Indices of the balloons, nearest first."""
    return np.argsort(-camera.to_view(positions)[:, 2], kind="stable")


def envelope_lod(
    positions: np.ndarray, radii: np.ndarray, camera: CameraState, height: int
) -> np.ndarray:
    """Per balloon, the index into ENVELOPE_LODS of the mesh to draw it with."""
    nearest = -camera.to_view(positions)[:, 2] - radii  # the nearest point of its bounding sphere
    depth = np.maximum(nearest, 1e-3)
    pixels = radii * camera.projection[1, 1] * height / 2 / depth
    level = np.zeros(len(positions), dtype=int)
    for i, (longitudes, _) in enumerate(ENVELOPE_LODS):
        level[pixels <= largest_radius_px(longitudes)] = i  # coarser ones overwrite finer
    return level
