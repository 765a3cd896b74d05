"""Meshes cut into patches, for drawing only what the camera can see.

A grid of quads (the terrain, the land beyond it) is regrouped so that each patch's triangles are
one run of the index buffer, with a world-space box around each patch; a frame draws the runs of
the patches whose box meets the view. A patch out of view has no triangle that reaches a pixel,
so the picture is the same; what is saved is the vertex work and the setup of its triangles,
which llvmpipe does on one thread while the rasteriser's threads wait.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from renderer.frame import horizon
from renderer.frame.geometry import Mesh
from renderer.frame.terrain_data import HeightField

PATCH = (16, 16)  # quads a side: ~500 triangles a draw, ~250 patches for the 256-quad terrain
MARGIN = 1e-3  # of the terrain's size, around each box: float32 on the GPU, float64 here


@dataclass(frozen=True)
class Patches:
    indices: np.ndarray  # the mesh's indices (uint32), patch after patch
    starts: np.ndarray  # (n + 1,) where each patch's indices start; the last is len(indices)
    lo: np.ndarray  # (n, 3) each patch's box, world units
    hi: np.ndarray


def quad_patches(
    indices: np.ndarray,
    rows: int,
    cols: int,
    patch: tuple[int, int],
    vertex_lo: np.ndarray,
    vertex_hi: np.ndarray,
) -> Patches:
    """`indices`: six per quad (two triangles), quads row after row in a rows × cols grid, cut
    into patches of patch[0] × patch[1] quads. `vertex_lo`, `vertex_hi` (n, 3): bounds on where
    each vertex lies in the world (its position, or a range where the GPU decides its height)."""
    r, c = np.divmod(np.arange(rows * cols), cols)
    per_row = -(-cols // patch[1])
    patch_of_quad = (r // patch[0]) * per_row + c // patch[1]
    return grouped_patches(indices.reshape(-1, 6), patch_of_quad, vertex_lo, vertex_hi)


def grouped_patches(
    items: np.ndarray, patch_of_item: np.ndarray, vertex_lo: np.ndarray, vertex_hi: np.ndarray
) -> Patches:
    """`items` (m, k): rows of indices (a quad's six, a triangle's three), each in the patch
    `patch_of_item` names (0 to n - 1, every one of them used)."""
    order = np.argsort(patch_of_item, kind="stable")
    # (np.take: row gathers here are several times faster than fancy indexing)
    items = np.take(items, order, axis=0)
    counts = np.bincount(patch_of_item, minlength=int(patch_of_item.max()) + 1)
    starts = np.concatenate([[0], np.cumsum(counts)])
    first_items = starts[:-1]
    # Each item's box from its corners taken a column at a time (a reduction across the middle
    # axis of (items, k, 3) is several times slower), then each patch's from its items'.
    item_lo, item_hi = np.take(vertex_lo, items[:, 0], 0), np.take(vertex_hi, items[:, 0], 0)
    for k in range(1, items.shape[1]):
        np.minimum(item_lo, np.take(vertex_lo, items[:, k], 0), out=item_lo)
        np.maximum(item_hi, np.take(vertex_hi, items[:, k], 0), out=item_hi)
    lo = np.minimum.reduceat(item_lo, first_items)
    hi = np.maximum.reduceat(item_hi, first_items)
    return Patches(items.ravel().astype(np.uint32), items.shape[1] * starts, lo, hi)


def in_view(patches: Patches, clip: np.ndarray) -> np.ndarray:
    """Which patches' boxes may meet the view of the clip matrix (projection @ view): a box is out
    only when all eight corners lie beyond one plane of the frustum (conservative)."""
    bits = (np.arange(8)[:, None] >> np.arange(3)) & 1  # (8, 3): the corners' choice of lo/hi
    corners = np.where(bits[None], patches.hi[:, None], patches.lo[:, None])  # (n, 8, 3)
    h = np.concatenate([corners, np.ones(corners.shape[:2] + (1,))], axis=2) @ clip.T
    xyz, w = h[..., :3], h[..., 3:]
    beyond: np.ndarray = np.concatenate([xyz > w, xyz < -w], axis=2)  # (n, 8, 6)
    out: np.ndarray = np.all(beyond, axis=1).any(axis=1)
    return ~out


def runs(patches: Patches, visible: np.ndarray) -> list[tuple[int, int]]:
    """(first index, index count) of each run of consecutive visible patches."""
    edges = np.diff(np.concatenate([[0], visible.astype(np.int8), [0]]))
    begin, end = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    return [
        (int(patches.starts[b]), int(patches.starts[e] - patches.starts[b]))
        for b, e in zip(begin, end, strict=True)
    ]


def terrain_patches(grid: Mesh, field: HeightField, quads: int) -> Patches:
    """The height-mapped grid (geometry.grid): each vertex where terrain.vert puts it."""
    u, v = grid.vertices[:, 0], grid.vertices[:, 1]
    size = field.size
    y = field.sample_uv(u, v) * field.y_offset * size
    world = np.stack([(u - 0.5) * size, y, (v - 0.5) * size], axis=1)
    m = MARGIN * size
    return quad_patches(grid.indices, quads, quads, PATCH, world - m, world + m)


def horizon_patches(ring: Mesh, field: HeightField) -> Patches:
    """The land beyond the map (horizon.horizon_ring): each vertex where horizon.vert puts it
    across the ground, its height between the terrain's edge and the plain's lowest or highest."""
    uv, distance = ring.vertices[:, :2].astype(np.float64), ring.vertices[:, 2]
    size = field.size
    edge = (uv - 0.5) * size
    xz = edge + edge / np.linalg.norm(edge, axis=1, keepdims=True) * distance[:, None]
    edge_h = field.sample_uv(uv[:, 0], uv[:, 1])
    plain = horizon.horizon_uniforms(field)
    low = np.minimum(edge_h, plain["u_plain_height"] - plain["u_hills"])
    high = np.maximum(edge_h, plain["u_plain_height"] + plain["u_hills"])
    scale = field.y_offset * size
    m = MARGIN * size
    lo = np.stack([xz[:, 0], low * scale, xz[:, 1]], axis=1) - m
    hi = np.stack([xz[:, 0], high * scale, xz[:, 1]], axis=1) + m
    # Patches of 8 bands of rings by a sixteenth of the turn (64 spokes, where all are kept).
    triangles = ring.indices.reshape(-1, 3)
    band = np.searchsorted(np.unique(distance), np.take(distance, triangles[:, 0])) // 8
    angle = np.arctan2(edge[:, 1], edge[:, 0])
    sector = np.minimum((np.take(angle, triangles[:, 0]) + np.pi) * (16 / (2 * np.pi)), 15)
    _, patch_of_triangle = np.unique(band * 16 + sector.astype(int), return_inverse=True)
    return grouped_patches(triangles, patch_of_triangle.ravel(), lo, hi)
