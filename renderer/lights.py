"""Tiled light culling on the CPU (numpy): which point lights can reach each screen tile.

A light reaches nothing beyond its range (its attenuation is exactly 0 there), so a tile only
lists the lights whose range sphere's screen footprint covers it, and culling changes no pixel.
"""

from __future__ import annotations

import numpy as np

from .camera import CameraState

TILE = 16


def tile_columns(width: int, tile: int = TILE) -> int:
    return -(-width // tile)


def light_footprints(
    positions: np.ndarray, reach: float, camera: CameraState, width: int, height: int
) -> np.ndarray:
    """Per light, the pixel rectangle (x0, y0, x1, y1) its range sphere can cover (y from the
    top; empty rectangles for lights wholly behind the camera)."""
    view = np.c_[positions, np.ones(len(positions))] @ camera.view.T
    depth = -view[:, 2]  # distance in front of the camera
    projected = camera.project(positions, width, height)
    fy = camera.projection[1, 1] * height / 2
    fx = camera.projection[0, 0] * width / 2
    # A sphere at depth z with radius r spans at most r / (z - r) of the focal length.
    clear = depth - reach > camera.near
    safe = np.where(clear, depth - reach, 1.0)
    rx, ry = fx * reach / safe, fy * reach / safe
    rect = np.stack(
        [projected[:, 0] - rx, projected[:, 1] - ry, projected[:, 0] + rx, projected[:, 1] + ry],
        axis=1,
    )
    straddles = ~clear & (depth + reach > camera.near)  # crosses the near plane: the whole frame
    rect[straddles] = (0, 0, width, height)
    rect[depth + reach <= camera.near] = (1, 1, 0, 0)
    return rect


def bin_lights(
    positions: np.ndarray,
    reach: float,
    camera: CameraState,
    width: int,
    height: int,
    tile: int = TILE,
) -> tuple[np.ndarray, int]:
    """The Tiles buffer: (offset, count) per tile, row-major from the top-left, then light ids."""
    tiles_x, tiles_y = tile_columns(width, tile), tile_columns(height, tile)
    n_tiles = tiles_x * tiles_y
    rect = light_footprints(positions, reach, camera, width, height) / tile
    x0 = np.clip(np.floor(rect[:, 0]), 0, tiles_x).astype(np.int64)
    y0 = np.clip(np.floor(rect[:, 1]), 0, tiles_y).astype(np.int64)
    x1 = np.clip(np.floor(rect[:, 2]) + 1, 0, tiles_x).astype(np.int64)
    y1 = np.clip(np.floor(rect[:, 3]) + 1, 0, tiles_y).astype(np.int64)
    w, h = np.maximum(x1 - x0, 0), np.maximum(y1 - y0, 0)
    area = w * h
    light = np.repeat(np.arange(len(positions)), area)
    k = np.arange(area.sum()) - np.repeat(np.cumsum(area) - area, area)  # index inside the rect
    wl = np.maximum(w[light], 1)
    tile_ids = (y0[light] + k // wl) * tiles_x + x0[light] + k % wl
    order = np.argsort(tile_ids, kind="stable")
    counts = np.bincount(tile_ids, minlength=n_tiles)
    offsets = 2 * n_tiles + np.cumsum(counts) - counts
    data = np.empty(2 * n_tiles + len(light), dtype=np.uint32)
    data[0 : 2 * n_tiles : 2] = offsets
    data[1 : 2 * n_tiles : 2] = counts
    data[2 * n_tiles :] = light[order]
    return data
