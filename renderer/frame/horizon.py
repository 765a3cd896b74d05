"""The land beyond the height map (numpy side): spokes from the terrain's edge vertices out to
the horizon, their heights and normals computed on the GPU (glsl/horizon.vert)."""

from __future__ import annotations

import numpy as np

from renderer.frame.geometry import Mesh
from renderer.frame.terrain_data import HeightField

REACH = 24.0  # terrain widths: past this the haze has long hidden the land
FIRST_STEP = 1.0  # the first ring's distance from the edge, in the grid's quads
GROWTH = 1.12  # each ring that much further than the last
BLEND_PARTS = 12  # the edge's heights turn into the plain's over this share of the terrain's width
# How far a coarser ring of spokes may move the land from the full mesh's, as a share of what
# the full mesh's own choice of diagonal in each quad already moves it (spoke_levels).
TWIST_SHARE = 0.5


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


def spoke_levels(distances: np.ndarray, quads: int, size: float) -> np.ndarray:
    """Per ring: it keeps every 2**level-th spoke (0: all of them, as far as the land is the
    terrain's edge blending into the plain, whose heights only every spoke carries).

    Not by pixels: the spokes fan out from the map's centre 1/quads to 2/quads radians apart, so
    from over the map they never close up (2-3 px apart at 720p, 12-18 at 8K, at any distance).
    Beyond the blend the land is the plain, a smooth function of the ground, and dropping spokes
    moves it by its interpolation error across them. A ring at level k, its spokes 2**k·Δ apart
    (Δ: the full mesh's neighbouring spokes, at most s·(1 + 2d/size) apart, s = size/quads),
    differs from the full mesh by (4**k - 1)·Δ²·f_tt/8 midway between them; the full mesh's two
    diagonals of a quad Δ by R (the ring spacing) differ by Δ·R·f_tr/2 at its centre, a change
    the picture already leaves to chance. For a smooth isotropic field f_tt is √3 times f_tr
    (RMS), so level k is allowed where (4**k - 1)·√3·Δ ≤ 4·TWIST_SHARE·R. A ring steps at most
    one level past the one before it (band_triangles' strips), and no further than the
    spokes halve evenly."""
    s = size / quads
    spacing = np.diff(distances)  # R of the band inside each ring from the second on
    widest = s * (1 + 2 * distances[1:] / size)  # Δ at each ring
    room = 4 * TWIST_SHARE * spacing / (np.sqrt(3) * widest)  # 4**k - 1 may be this large
    level = np.floor(np.log(1 + room) / np.log(4)).astype(int)
    level[distances[:-1] < np.float32(size / BLEND_PARTS)] = 0  # its band still blends the edge
    spokes = 4 * quads  # halving evenly, and no ring of fewer than 8
    even = (spokes & -spokes).bit_length() - 1
    level = np.clip(level, 0, max(0, min(even, int(np.log2(spokes / 8)))))
    level = np.concatenate([[0], level])
    index = np.arange(len(level))
    return np.minimum.accumulate(level - index) + index  # at most one level a ring


def horizon_ring(quads: int, size: float, lod: bool = True) -> Mesh:
    """Rows of (u, v, distance): each ring's spokes (every one, or every 2**level-th as
    spoke_levels allows; all of them with lod=False), ring after ring, and the triangles between
    neighbouring spokes and rings, where the spokes halve a strip whose triangles share the
    vertices of both rings (no crack)."""
    uvs = edge_uvs(quads)
    distances = ring_distances(quads, size).astype(np.float32)
    levels = spoke_levels(distances, quads, size) if lod else np.zeros(len(distances), int)
    counts = len(uvs) >> levels
    first = np.concatenate([[0], np.cumsum(counts)])
    vertices = np.concatenate(
        [
            np.column_stack([uvs[:: len(uvs) // n], np.full(n, d, np.float32)])
            for n, d in zip(counts, distances, strict=True)
        ]
    )
    bands = [
        band_triangles(first[i], counts[i], first[i + 1], counts[i + 1])
        for i in range(len(distances) - 1)
    ]
    indices = np.concatenate(bands).astype(np.uint32)
    return Mesh(vertices, indices, ("in_uv:2", "in_distance:1"))


def band_triangles(inner: int, inner_count: int, outer: int, outer_count: int) -> np.ndarray:
    """The triangles between two rings whose spokes start at vertex `inner` and `outer`: two a
    quad where the rings have the same spokes; where the outer has every other one, three to a
    pair of inner spokes (two fans from the outer vertices and one between), so every edge along
    the inner ring is a triangle's and the seam has no T-junction."""
    j = np.arange(outer_count)
    o0, o1 = outer + j, outer + (j + 1) % outer_count
    if inner_count == outer_count:
        i0, i1 = inner + j, inner + (j + 1) % inner_count
        return np.stack([i0, i1, o0, i1, o1, o0], axis=1).ravel()
    assert inner_count == 2 * outer_count
    i0, i1, i2 = inner + 2 * j, inner + 2 * j + 1, inner + (2 * j + 2) % inner_count
    return np.stack([i0, i1, o0, i1, o1, o0, i1, i2, o1], axis=1).ravel()


def horizon_uniforms(field: HeightField) -> dict[str, float]:
    """The plain the land settles into beyond the map: the edge's mean height (h units), hills of
    a quarter of the edge's spread of heights, reached a twelfth of the terrain's width out."""
    h = field.heights
    edge = np.concatenate([h[0], h[-1], h[:, 0], h[:, -1]])
    return {
        "u_plain_height": float(edge.mean()),
        "u_hills": float(0.25 * (edge.max() - edge.min()) + 0.02),
        "u_ring_blend": float(field.size / BLEND_PARTS),
    }
