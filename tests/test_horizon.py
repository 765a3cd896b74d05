"""The land beyond the height map at the detail it needs: fewer spokes where the land is the
plain's smooth hills (horizon.spoke_levels), a mesh without cracks, and the full mesh's picture."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from renderer.frame import horizon
from renderer.frame.state import frame_state
from renderer.gl import drawables
from renderer.gl.renderer import Renderer
from tests.conftest import tiny

DEFAULT = (256, 170.0)  # the default scene's grid quads and terrain size


def edge_keys(edges: np.ndarray) -> np.ndarray:
    """(n, 2) vertex pairs as one int64 each, keeping their order."""
    return edges[:, 0] * (1 << 32) + edges[:, 1]


def uv_keys(vertices: np.ndarray) -> np.ndarray:
    """Each row's (u, v) bits as one int64."""
    bits = np.ascontiguousarray(vertices[:, :2]).view(np.uint32).astype(np.int64)
    return bits[:, 0] * (1 << 32) + bits[:, 1]


@pytest.mark.parametrize("quads, size", [DEFAULT, (256, 80.0), (512, 170.0), (32, 80.0)])
def test_the_coarser_rings_close_on_the_finer_without_a_crack(quads, size):
    ring = horizon.horizon_ring(quads, size)
    full = horizon.horizon_ring(quads, size, lod=False)
    triangles = ring.indices.reshape(-1, 3).astype(np.int64)
    directed = np.concatenate([triangles[:, [0, 1]], triangles[:, [1, 2]], triangles[:, [2, 0]]])
    keys, first, uses = np.unique(
        edge_keys(np.sort(directed, axis=1)), return_index=True, return_counts=True
    )
    edges = np.sort(directed, axis=1)[first]
    d = ring.vertices[:, 2]
    inner, outer = d.min(), d.max()
    on_rim = (d[edges] == inner).all(axis=1) | (d[edges] == outer).all(axis=1)
    # Every edge inside the mesh is two triangles' (a T-junction leaves edges with one), and
    # the innermost ring is the terrain's edge vertices, every one, as in the full mesh.
    assert (uses[~on_rim] == 2).all() and (uses[on_rim] == 1).all()
    assert np.array_equal(ring.vertices[d == inner], full.vertices[full.vertices[:, 2] == inner])
    # ... wound alike: each inside edge goes one way in one triangle, the other in the other.
    assert len(np.unique(edge_keys(directed))) == len(directed)
    # Every vertex is a full mesh's vertex: the same (u, v, distance), the same land there.
    for distance in np.unique(d):
        here = full.vertices[:, 2] == distance
        assert np.isin(uv_keys(ring.vertices[d == distance]), uv_keys(full.vertices[here])).all()


def test_the_default_land_beyond_has_under_three_fifths_of_the_full_meshs_triangles():
    ring, full = horizon.horizon_ring(*DEFAULT), horizon.horizon_ring(*DEFAULT, lod=False)
    assert len(full.indices) // 3 == 120_832
    assert len(ring.indices) // 3 == 67_840  # 1.78x fewer
    # The rings that blend the terrain's edge into the plain keep every spoke.
    levels = horizon.spoke_levels(horizon.ring_distances(*DEFAULT).astype(np.float32), *DEFAULT)
    blend = horizon.ring_distances(*DEFAULT) < DEFAULT[1] / horizon.BLEND_PARTS
    assert (levels[: np.argmin(blend) + 1] == 0).all() and levels.max() == 2


def _frame(ctx, monkeypatch, ring_of, overrides, t):
    monkeypatch.setattr(drawables.horizon, "horizon_ring", ring_of)
    scene = tiny("output.width=480", "output.height=270", *overrides)
    return Renderer(ctx, scene).render(frame_state(scene, t))[..., :3].astype(int)


@pytest.mark.slow
@pytest.mark.parametrize(
    "overrides, t",
    [
        (("camera.orbit={radius: 70, height: 6, speed: 6}",), 20.0),
        (("camera.position=[0,30,-95]", "camera.target=[0,20,-300]"), 0.0),  # over the land beyond
    ],
)
def test_the_coarser_land_moves_the_picture_less_than_the_full_meshs_other_diagonals(
    ctx, monkeypatch, overrides, t
):
    # spoke_levels' rule: the coarse mesh differs from the full one by less than the full mesh
    # with each quad's other diagonal does (a picture as true as the first).
    real = horizon.horizon_ring

    def flipped(quads, size):
        mesh = real(quads, size, lod=False)
        return replace(mesh, indices=mesh.indices.reshape(-1, 6)[:, [0, 1, 4, 0, 4, 2]].ravel())

    full = _frame(ctx, monkeypatch, lambda q, s: real(q, s, lod=False), overrides, t)
    coarse = np.abs(_frame(ctx, monkeypatch, real, overrides, t) - full)
    other = np.abs(_frame(ctx, monkeypatch, flipped, overrides, t) - full)
    assert coarse.mean() < other.mean()
    assert (coarse.max(-1) > 2).mean() < min(0.005, (other.max(-1) > 2).mean())
    assert coarse.mean() < 0.15  # of a level
