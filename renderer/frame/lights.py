"""Clustered light culling on the CPU (numpy): which point lights can reach each cluster.

The view frustum is cut into clusters: TILE×TILE-pixel screen tiles times SLICES depth slices
spaced evenly in log(depth). A light reaches nothing beyond its range (its attenuation is exactly
0 there), so a cluster lists only the lights whose range sphere meets the cluster's view-space
bounding box; a fragment then loops over its own cluster's list, and culling changes no pixel.
Screen tiles alone are not enough: a balloon's light sphere covers a third of the frame, so every
tile of a dense fleet would list nearly every light, though at any depth only a few reach.
64-px tiles × 64 slices: smaller clusters list fewer lights that miss (1.33× the lights that
reach, against 1.41× for 32 px × 32) but cost more to bin on the CPU than they save on the GPU
(at 100 balloons 32 ms against 100 ms a frame; benchmarks/README.md).
A light whose range holds everything it can light (the terrain and the balloons) would be in
every cluster: such lights go in one shared list that every fragment reads instead. The default
ranges (where a light stops mattering to the picture) are longer than the valley, so there every
light is shared, and the frame is the exact sum over all lights by construction.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from renderer.frame.camera import CameraState

TILE = 64
SLICES = 64


def tile_columns(width: int, tile: int = TILE) -> int:
    return -(-width // tile)


@dataclass(frozen=True)
class ClusterGrid:
    width: int
    height: int
    near: float  # depth of the first slice's front
    far: float  # depth of the last slice's back
    tile: int = TILE
    slices: int = SLICES

    @property
    def tiles_x(self) -> int:
        return tile_columns(self.width, self.tile)

    @property
    def tiles_y(self) -> int:
        return tile_columns(self.height, self.tile)

    @property
    def count(self) -> int:
        return self.tiles_x * self.tiles_y * self.slices

    @property
    def slice_scale(self) -> float:
        """slice = floor(log(depth / near) · slice_scale): what the shader computes."""
        return float(self.slices / np.log(self.far / self.near))

    def slice_depths(self) -> np.ndarray:
        """The SLICES + 1 depths that bound the slices."""
        return self.near * (self.far / self.near) ** (np.arange(self.slices + 1) / self.slices)

    def slice_of(self, depth: np.ndarray) -> np.ndarray:
        s = np.floor(np.log(np.maximum(depth, 1e-9) / self.near) * self.slice_scale)
        slices: np.ndarray = np.clip(s, 0, self.slices - 1).astype(np.int64)
        return slices


def cluster_grid(camera: CameraState, width: int, height: int) -> ClusterGrid:
    # Slices start a little in front of the camera: nothing of the scene is closer, and the
    # first slice would otherwise waste the log spacing on the last metre.
    return ClusterGrid(width, height, max(camera.near, 0.5), camera.far)


def light_footprints(
    positions: np.ndarray,
    depth: np.ndarray,
    reach: np.ndarray,
    camera: CameraState,
    width: int,
    height: int,
) -> np.ndarray:
    """Per light (world position, and its distance in front of the camera), the pixel rectangle
    (x0, y0, x1, y1) its range sphere can cover (y from the top; empty rectangles for lights
    wholly behind the camera)."""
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


def _boxes(
    positions: np.ndarray,
    depth: np.ndarray,
    reach: np.ndarray,
    camera: CameraState,
    grid: ClusterGrid,
) -> tuple[np.ndarray, ...]:
    """Per light, the cluster index box [x0, x1) × [y0, y1) × [s0, s1) its sphere may touch."""
    rect = light_footprints(positions, depth, reach, camera, grid.width, grid.height) / grid.tile
    x0 = np.clip(np.floor(rect[:, 0]), 0, grid.tiles_x).astype(np.int64)
    y0 = np.clip(np.floor(rect[:, 1]), 0, grid.tiles_y).astype(np.int64)
    x1 = np.clip(np.floor(rect[:, 2]) + 1, 0, grid.tiles_x).astype(np.int64)
    y1 = np.clip(np.floor(rect[:, 3]) + 1, 0, grid.tiles_y).astype(np.int64)
    s0 = grid.slice_of(depth - reach)
    s1 = grid.slice_of(depth + reach) + 1
    gone = (depth + reach <= camera.near) | (depth - reach > grid.far)
    s1[gone] = s0[gone]
    return x0, x1, y0, y1, s0, s1


def _expand(
    starts: list[np.ndarray], stops: list[np.ndarray]
) -> tuple[np.ndarray, list[np.ndarray]]:
    """Every integer point of each light's box: (light index, coordinates…), boxes row-major.
    Rows of the box (all axes but the last) are enumerated by division, then each row's run
    along the last axis by one subtraction: most points are in runs, so this is the cheap part."""
    sizes = [np.maximum(b - a, 0) for a, b in zip(starts, stops, strict=True)]
    rows_per_light = np.prod(sizes[:-1], axis=0)
    light = np.repeat(np.arange(len(rows_per_light)), rows_per_light)
    first_row = np.cumsum(rows_per_light) - rows_per_light
    k = np.arange(len(light)) - np.repeat(first_row, rows_per_light)
    row_coords = []
    for a, size in zip(reversed(starts[:-1]), reversed(sizes[:-1]), strict=True):
        s = np.maximum(size[light], 1)
        row_coords.append(a[light] + k % s)
        k = k // s
    run = sizes[-1][light]  # points in each row
    first = np.cumsum(run) - run
    point_row = np.repeat(np.arange(len(light)), run)
    last = starts[-1][light][point_row] + np.arange(len(point_row)) - first[point_row]
    return light[point_row], [c[point_row] for c in row_coords[::-1]] + [last]


def reaches_everything(
    positions: np.ndarray, reach: ArrayLike, lo: np.ndarray, hi: np.ndarray
) -> np.ndarray:
    """Per light, whether its range sphere holds the whole box [lo, hi] (all that it can light):
    such a light is in every cluster's list, so it goes in one shared list instead."""
    farthest = np.maximum(np.abs(positions - lo), np.abs(positions - hi))
    inside: np.ndarray = np.linalg.norm(farthest, axis=1) < np.broadcast_to(reach, len(positions))
    return inside


def lit_bounds(
    size: float, y_offset: float, positions: np.ndarray, sizes: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """A box around every surface the point lights shade: the terrain (`size` wide, `y_offset`
    of it high) and the balloons at `positions` of envelope radius `sizes`."""
    lo, hi = np.array([-0.5, 0.0, -0.5]) * size, np.array([0.5, y_offset, 0.5]) * size
    extent = 3.0 * np.asarray(sizes)[:, None]  # envelope, stretch, basket
    lo = np.minimum(lo, (positions - extent).min(axis=0, initial=np.inf))
    hi = np.maximum(hi, (positions + extent).max(axis=0, initial=-np.inf))
    return lo, hi


def table_order(shared: np.ndarray) -> np.ndarray:
    """The light table's rows (indices into `shared`): the lights every fragment reads first, so
    that a fragment reads them as one run of the table, without ids; then the binned ones."""
    return np.concatenate([np.flatnonzero(shared), np.flatnonzero(~shared)])


def bin_lights(
    positions: np.ndarray,
    reach: ArrayLike,
    camera: CameraState,
    grid: ClusterGrid,
    everywhere: np.ndarray | None = None,
) -> np.ndarray:
    """The cluster buffer: (offset, count) per cluster, then one more (offset, count) for the
    lights listed `everywhere` (every fragment loops over those too), then the light ids.
    Cluster index = (slice · tiles_y + tile_y) · tiles_x + tile_x, tile rows from the top.
    When every light reaches every fragment (lights whose range is the whole scene), the
    clusters are empty and binning costs nothing: at 1,000 such lights the clusters would hold
    61 MB of ids, and binning them took 16 s a frame."""
    positions = np.asarray(positions, dtype=np.float64).reshape(-1, 3)
    reach = np.broadcast_to(np.asarray(reach, dtype=np.float64), len(positions))
    shared = np.zeros(len(positions), bool) if everywhere is None else np.asarray(everywhere)
    binned = np.flatnonzero(~shared)
    reach = reach[binned] * (1 + 1e-4) + 1e-3  # the shader picks clusters in float32
    view = camera.to_view(positions[binned])
    x0, x1, y0, y1, s0, s1 = _boxes(positions[binned], -view[:, 2], reach, camera, grid)
    light, (s, y, x) = _expand([s0, y0, x0], [s1, y1, x1])
    keep = _gap_to_cluster(view, camera, grid, light, x, y, s) < reach[light]
    light, x, y, s = light[keep], x[keep], y[keep], s[keep]
    cluster = (s * grid.tiles_y + y) * grid.tiles_x + x
    order = np.argsort(cluster, kind="stable")
    n = grid.count
    counts = np.bincount(cluster, minlength=n)
    ids = np.concatenate([binned[light[order]], np.flatnonzero(shared)])
    counts = np.append(counts, shared.sum())
    data = np.empty(2 * (n + 1) + len(ids), dtype=np.uint32)
    data[0 : 2 * (n + 1) : 2] = 2 * (n + 1) + np.cumsum(counts) - counts
    data[1 : 2 * (n + 1) : 2] = counts
    data[2 * (n + 1) :] = ids
    return data


def _gap_to_cluster(
    view: np.ndarray,
    camera: CameraState,
    grid: ClusterGrid,
    light: np.ndarray,
    x: np.ndarray,
    y: np.ndarray,
    s: np.ndarray,
) -> np.ndarray:
    """Distance from light[i] (view space) to the view-space bounding box of cluster
    (x[i], y[i], s[i]). In float32, as the shader works (3× faster than float64): bin_lights'
    margin on the reach covers the rounding."""
    view = view.astype(np.float32)
    lo_x, hi_x, lo_y, hi_y, z0, z1 = (b.astype(np.float32) for b in _cluster_bounds(camera, grid))
    column, row = x * grid.slices + s, y * grid.slices + s  # the tables are (tile, slice)
    center = view[light]
    dx = center[:, 0] - np.clip(center[:, 0], lo_x[column], hi_x[column])
    dy = center[:, 1] - np.clip(center[:, 1], lo_y[row], hi_y[row])
    dz = -center[:, 2] - np.clip(-center[:, 2], z0[s], z1[s])
    gap: np.ndarray = np.sqrt(dx * dx + dy * dy + dz * dz)
    return gap


def _cluster_bounds(camera: CameraState, grid: ClusterGrid) -> tuple[np.ndarray, ...]:
    """View-space box bounds of every cluster, as small tables: x bounds per (tile column, slice),
    y bounds per (tile row, slice), depth bounds per slice (distances in front of the camera)."""
    depths = grid.slice_depths()
    # Fragments nearer than the first slice fall in it, and the far plane clips the last one
    # (a finite bound: 0 · inf would be NaN for a tile edge at the screen's centre line).
    depths[0], depths[-1] = 0.0, grid.far * 1.01
    z0, z1 = depths[:-1], depths[1:]
    # Tile edges in NDC (y up), and where those planes are at the slice's two depths.
    edges_x = np.minimum(np.arange(grid.tiles_x + 1) * grid.tile, grid.width) * 2.0 / grid.width
    edges_y = np.minimum(np.arange(grid.tiles_y + 1) * grid.tile, grid.height) * 2.0 / grid.height
    px0, px1 = edges_x[:-1, None] - 1.0, edges_x[1:, None] - 1.0
    py1, py0 = 1.0 - edges_y[:-1, None], 1.0 - edges_y[1:, None]
    sx, sy = 1.0 / camera.projection[0, 0], 1.0 / camera.projection[1, 1]
    lo_x = (np.minimum(px0 * z0, px0 * z1) * sx).ravel()
    hi_x = (np.maximum(px1 * z0, px1 * z1) * sx).ravel()
    lo_y = (np.minimum(py0 * z0, py0 * z1) * sy).ravel()
    hi_y = (np.maximum(py1 * z0, py1 * z1) * sy).ravel()
    return lo_x, hi_x, lo_y, hi_y, z0, z1
