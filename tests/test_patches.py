"""The terrain and the land beyond it are drawn patch by patch, only the patches in view: the
same triangles reach the pixels, so the same picture, for less vertex work."""

from __future__ import annotations

import numpy as np
import pytest

import renderer.gl.drawables as drawables
from renderer.frame import geometry, horizon
from renderer.frame.patches import horizon_patches, in_view, quad_patches, runs, terrain_patches
from renderer.frame.state import frame_state
from renderer.frame.terrain_data import height_field
from renderer.gl.renderer import Renderer
from tests.conftest import tiny


def test_patches_hold_every_triangle_once_and_box_its_vertices():
    rows, cols = 5, 7
    mesh = geometry.grid(7)  # 8 x 8 vertices; use 5 of its 7 rows of quads
    indices = mesh.indices[: rows * cols * 6]
    world = np.random.default_rng(1).normal(size=(len(mesh.vertices), 3))
    p = quad_patches(indices, rows, cols, (2, 3), world, world)
    assert len(p.starts) - 1 == 3 * 3
    key = lambda ix: sorted(map(tuple, ix.reshape(-1, 3)))  # noqa: E731
    assert key(p.indices) == key(indices)
    for i in range(len(p.starts) - 1):
        v = world[p.indices[p.starts[i] : p.starts[i + 1]]]
        assert np.allclose(p.lo[i], v.min(axis=0)) and np.allclose(p.hi[i], v.max(axis=0))


def test_runs_merge_neighbouring_visible_patches():
    p = quad_patches(geometry.grid(4).indices, 4, 4, (1, 1), np.zeros((25, 3)), np.zeros((25, 3)))
    visible = np.array([1, 1, 0, 1] + [0] * 11 + [1], bool)
    assert runs(p, visible) == [(0, 12), (18, 6), (90, 6)]


def _placed(mesh, field, ring: bool) -> np.ndarray:
    """Each vertex as the shaders place it (the land beyond: its height taken at the edge's)."""
    uv = mesh.vertices[:, :2].astype(float)
    xz = (uv - 0.5) * field.size
    if ring:
        xz += xz / np.linalg.norm(xz, axis=1, keepdims=True) * mesh.vertices[:, 2:3]
    y = field.sample_uv(uv[:, 0], uv[:, 1]) * field.y_offset * field.size
    return np.c_[xz[:, 0], y, xz[:, 1]]


@pytest.mark.parametrize("overrides", [[], ["framing.azimuth=-80", "framing.pitch=-30"]])
def test_no_triangle_in_view_is_left_out(overrides):
    # Each triangle with a vertex inside the frustum must lie in a patch that is drawn, and a good
    # share of the mesh is not drawn.
    scene = tiny(*overrides)
    field = height_field(scene.terrain, scene.seed)
    camera = frame_state(scene, 2.0).camera
    clip = camera.projection @ camera.view
    grid = geometry.grid(field.dim)
    ring = horizon.horizon_ring(field.dim, field.size)
    for p, mesh, is_ring in (
        (terrain_patches(grid, field, field.dim), grid, False),
        (horizon_patches(ring, field), ring, True),
    ):
        visible = in_view(p, clip)
        h = np.c_[_placed(mesh, field, is_ring), np.ones(len(mesh.vertices))] @ clip.T
        seen = (np.abs(h[:, :3]) <= h[:, 3:]).all(axis=1)  # each vertex: inside the frustum
        patch_of_index = np.repeat(np.arange(len(visible)), np.diff(p.starts))
        needed = np.unique(patch_of_index[seen[p.indices]])
        assert len(needed) and visible[needed].all()
        drawn = np.diff(p.starts)[visible].sum() / len(p.indices)
        assert 0.05 < drawn < 0.75


@pytest.mark.slow
def test_the_culled_frame_is_the_frame_with_everything_drawn(ctx, monkeypatch):
    scene = tiny("output.width=320", "output.height=180", "balloons.count=20")
    state = frame_state(scene, 3.0)
    culled = Renderer(ctx, scene).render(state).copy()
    monkeypatch.setattr(drawables, "in_view", lambda p, clip: np.ones(len(p.lo), bool))
    everything = Renderer(ctx, scene).render(state)
    assert np.array_equal(culled, everything)
