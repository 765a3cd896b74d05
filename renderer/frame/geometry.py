"""Meshes as numpy arrays: the terrain grid, the unit sphere, boxes, and the envelope formula.

Vertex arrays are float32 rows; index arrays are uint32 triangle lists.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike


@dataclass(frozen=True)
class Mesh:
    vertices: np.ndarray  # (n, k) float32: the attributes named in `layout`, in order
    indices: np.ndarray  # (m,) uint32
    # e.g. ("in_position:3", "in_normal:3", "in_uv:2"): gl/layouts.py makes the vertex format
    # from it, the attributes a program does not read skipped.
    layout: tuple[str, ...]


def grid(quads: int) -> Mesh:
    """The flat terrain plane: (quads+1)² vertices carrying only their texture coordinate.

    Its object-space position is (u - 0.5, 0, v - 0.5): flat; heights are added on the GPU.
    """
    n = quads + 1
    v, u = np.mgrid[0:n, 0:n] / quads
    vertices = np.stack([u.ravel(), v.ravel()], axis=1).astype(np.float32)
    row = np.arange(quads)[:, None] * n
    col = np.arange(quads)[None, :]
    a = (row + col).ravel()
    b, c, d = a + 1, a + n, a + n + 1
    indices = np.stack([a, c, b, b, c, d], axis=1).ravel().astype(np.uint32)
    return Mesh(vertices, indices, ("in_uv:2",))


def sphere(longitudes: int = 48, latitudes: int = 32) -> Mesh:
    """Unit sphere at the origin; u runs around from +X, v from the top pole (0) to the bottom."""
    v, u = np.mgrid[0 : latitudes + 1, 0 : longitudes + 1]
    v, u = v / latitudes, u / longitudes
    theta, phi = v * np.pi, u * 2 * np.pi
    pos = np.stack([np.sin(theta) * np.cos(phi), np.cos(theta), np.sin(theta) * np.sin(phi)], -1)
    vertices = np.concatenate([pos, np.stack([u, v], -1)], -1).reshape(-1, 5).astype(np.float32)
    n = longitudes + 1
    row = np.arange(latitudes)[:, None] * n
    col = np.arange(longitudes)[None, :]
    a = (row + col).ravel()
    b, c, d = a + 1, a + n, a + n + 1
    indices = np.stack([a, b, c, b, d, c], axis=1).ravel().astype(np.uint32)
    return Mesh(vertices, indices, ("in_position:3", "in_uv:2"))


def box(start: ArrayLike, end: ArrayLike, width: float, depth: float | None = None) -> np.ndarray:
    """Triangles of a box whose axis runs from `start` to `end`: rows of position, normal, uv."""
    start, end = np.asarray(start, float), np.asarray(end, float)
    axis = end - start
    length = np.linalg.norm(axis)
    up = axis / length
    helper = np.array([1.0, 0, 0]) if abs(up[0]) < 0.9 else np.array([0, 0, 1.0])
    side = np.cross(up, helper)
    side /= np.linalg.norm(side)
    front = np.cross(side, up)
    half = np.array([width, length, depth if depth is not None else width]) / 2
    basis = np.stack([side, up, front])  # rows: local x, y, z in world
    centre = (start + end) / 2
    rows = []
    for axis_i in range(3):
        for sign in (-1.0, 1.0):
            n = np.zeros(3)
            n[axis_i] = sign
            a, b = [i for i in range(3) if i != axis_i]
            corners = []
            for du, dv in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
                p = n * half
                p = p.copy()
                p[a], p[b] = du * half[a], dv * half[b]
                corners.append((centre + p @ basis, n @ basis, ((du + 1) / 2, (dv + 1) / 2)))
            # Counter-clockwise seen from outside, like the sphere, so back faces can be culled.
            edge_normal = np.cross(corners[1][0] - corners[0][0], corners[2][0] - corners[0][0])
            ccw = edge_normal @ corners[0][1] > 0
            for i in (0, 1, 2, 0, 2, 3) if ccw else (0, 2, 1, 0, 3, 2):
                pos, nrm, uv = corners[i]
                rows.append([*pos, *nrm, uv[0] * half[a] * 4, uv[1] * half[b] * 4])
    return np.asarray(rows, dtype=np.float32)


# --- the envelope: a unit sphere stretched downwards below its equator --------------------------


def envelope_drop(y: np.ndarray, stretch: float) -> np.ndarray:
    """How far (downwards, ≤ 0) a unit-sphere vertex at object-space y moves. Mirrors glsl.

    0 above the equator; in the spec's band y ∈ [-0.5, 0] it grows with y² (so the top half and
    the band meet smoothly); below -0.5 it continues along the same slope, so nothing tears.
    """
    y = np.asarray(y, dtype=np.float64)
    band = -2.0 * stretch * y * y
    below = -0.5 * stretch + 2.0 * stretch * (y + 0.5)
    return np.where(y >= 0, 0.0, np.where(y >= -0.5, band, below))


def envelope_taper(y: np.ndarray) -> np.ndarray:
    """Horizontal scale of the lower half: the envelope narrows to its mouth like a teardrop."""
    t = np.clip(-np.asarray(y, dtype=np.float64), 0.0, 1.0)
    return 1.0 - 0.18 * t * t


def deform_envelope(p: np.ndarray, stretch: float) -> np.ndarray:
    p = np.asarray(p, dtype=np.float64)
    y = p[..., 1]
    g = envelope_taper(y)
    return np.stack([p[..., 0] * g, y + envelope_drop(y, stretch), p[..., 2] * g], axis=-1)


def mouth_y(stretch: float) -> float:
    """Object-space y of the deformed envelope's lowest point."""
    return float(-1.0 + envelope_drop(np.array(-1.0), stretch))


def basket_and_rigging(stretch: float) -> Mesh:
    """Basket box and 4 thin connectors from its corners up to the envelope's mouth, in envelope
    radii with the envelope centre at the origin; rows of position, normal, uv."""
    mouth = mouth_y(stretch)
    ring_y = float(-0.94 + envelope_drop(np.array(-0.94), stretch))  # where the cables attach
    ring_r = float(np.sqrt(1 - 0.94**2) * envelope_taper(np.array(-0.94)))
    half, height, gap = 0.2, 0.3, 0.42
    top = mouth - gap
    parts = [box([0, top - height, 0], [0, top, 0], 2 * half)]
    for sx, sz in ((1, 1), (1, -1), (-1, 1), (-1, -1)):
        corner = np.array([sx * half * 0.9, top, sz * half * 0.9])
        attach = np.array([sx * ring_r * 0.7, ring_y, sz * ring_r * 0.7])
        parts.append(box(corner, attach, 0.025))
    vertices = np.concatenate(parts)
    return Mesh(
        vertices,
        np.arange(len(vertices), dtype=np.uint32),
        ("in_position:3", "in_normal:3", "in_uv:2"),
    )
