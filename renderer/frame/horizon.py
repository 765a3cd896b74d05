"""The land beyond the height map (numpy side): spokes from the terrain's edge vertices out to
the horizon, their heights and normals computed on the GPU (glsl/horizon.vert)."""

from __future__ import annotations

import numpy as np

from renderer.frame.geometry import Mesh
from renderer.frame.terrain_data import HeightField

REACH = 24.0  # terrain widths: past this the haze has long hidden the land
FIRST_STEP = 1.0  # the first ring's distance from the edge, in the grid's quads
GROWTH = 1.12  # each ring that much further than the last


def edge_uvs(quads: int) -> np.ndarray:
    """The grid's edge vertices once each, counter-clockwise seen from above, as the grid itself
    computes their uv (k / quads), so the spokes start exactly on its vertices."""
    k = np.arange(quads)
    t = (k / quads).astype(np.float32)
    back = ((quads - k) / quads).astype(np.float32)
    zero, one = np.zeros(quads, np.float32), np.ones(quads, np.float32)
    sides = [(t, zero), (one, t), (back, one), (zero, back)]
    return np.concatenate([np.stack(side, axis=1) for side in sides])


def ring_distances(quads: int, size: float) -> np.ndarray:
    """Distances along a spoke, world units: 0, then growing geometrically to REACH widths."""
    step = FIRST_STEP * size / quads
    count = int(np.ceil(np.log(1 + REACH * size * (GROWTH - 1) / step) / np.log(GROWTH)))
    return np.concatenate([[0.0], step * (GROWTH ** np.arange(1, count + 1) - 1) / (GROWTH - 1)])


def horizon_ring(quads: int, size: float) -> Mesh:
    """Rows of (u, v, distance): every spoke at every ring distance, and the triangles between
    neighbouring spokes and rings."""
    uvs = edge_uvs(quads)
    distances = ring_distances(quads, size).astype(np.float32)
    spokes, rings = len(uvs), len(distances)
    vertices = np.concatenate(
        [np.repeat(uvs[None], rings, 0), np.repeat(distances[:, None, None], spokes, 1)], axis=2
    ).reshape(-1, 3)
    ring = np.arange(rings - 1)[:, None] * spokes
    spoke = np.arange(spokes)[None, :]
    a = (ring + spoke).ravel()
    b = (ring + (spoke + 1) % spokes).ravel()
    c, d = a + spokes, b + spokes
    indices = np.stack([a, b, c, b, d, c], axis=1).ravel().astype(np.uint32)
    return Mesh(vertices.astype(np.float32), indices, ("in_uv:2", "in_distance:1"))


def horizon_uniforms(field: HeightField) -> dict[str, float]:
    """The plain the land settles into beyond the map: the edge's mean height (h units), hills of
    a quarter of the edge's spread of heights, reached a twelfth of the terrain's width out."""
    h = field.heights
    edge = np.concatenate([h[0], h[-1], h[:, 0], h[:, -1]])
    return {
        "u_plain_height": float(edge.mean()),
        "u_hills": float(0.25 * (edge.max() - edge.min()) + 0.02),
        "u_ring_blend": float(field.size / 12),
    }
