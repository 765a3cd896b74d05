"""Meshes and the envelope formula (numpy side; the GL tests compare the shaders with these)."""

from __future__ import annotations

import numpy as np

from renderer.frame import geometry


def test_terrain_grid_is_flat_and_has_the_quad_count():
    mesh = geometry.grid(256)
    assert mesh.layout == ("in_uv:2",)  # only uv: the buffer cannot hold a height
    assert mesh.vertices.shape == (257 * 257, 2)
    assert len(mesh.indices) == 256 * 256 * 6
    assert mesh.vertices.min() == 0 and mesh.vertices.max() == 1


def test_sphere_is_the_unit_sphere_at_the_origin():
    mesh = geometry.sphere()
    assert np.allclose(np.linalg.norm(mesh.vertices[:, :3], axis=1), 1, atol=1e-6)


def test_envelope_drop_is_zero_above_the_equator_and_continuous_below():
    s = 0.55
    y = np.linspace(-1, 1, 4001)
    drop = geometry.envelope_drop(y, s)
    assert np.all(drop[y >= 0] == 0)
    assert np.all(drop[y < 0] < 0)
    assert np.max(np.abs(np.diff(drop))) < 0.01  # no jump anywhere: the mesh never tears
    band = (y <= 0) & (y >= -0.5)
    assert len(np.unique(np.round(drop[band], 9))) > 100  # depends on y, not one constant shift
    deformed_y = y + drop
    assert np.all(np.diff(deformed_y) > 0)  # order is kept: no fold


def test_envelope_narrows_towards_its_mouth():
    y = np.linspace(-1, 0, 50)
    assert np.all(np.diff(geometry.envelope_taper(y)) >= 0)
    assert geometry.mouth_y(0.55) < -1.5


def test_rigging_reaches_from_basket_to_envelope():
    mesh = geometry.basket_and_rigging(0.55)
    ys = mesh.vertices[:, 1]
    assert ys.min() < geometry.mouth_y(0.55) - 0.4  # basket hangs below the mouth
    assert ys.max() > geometry.mouth_y(0.55)  # connectors reach up into the envelope's throat


def _face_normals(positions: np.ndarray, indices: np.ndarray) -> np.ndarray:
    tri = positions[indices.reshape(-1, 3)]
    return np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])


def test_balloon_meshes_face_outwards_counter_clockwise():
    """The renderer culls back faces of balloons: every triangle must wind CCW seen from outside."""
    sphere = geometry.sphere(24, 16)
    normals = _face_normals(sphere.vertices[:, :3], sphere.indices)
    centres = sphere.vertices[sphere.indices.reshape(-1, 3), :3].mean(axis=1)
    area = np.linalg.norm(normals, axis=1)
    solid = area > 1e-9  # the poles' degenerate triangles
    assert solid.sum() > 0.9 * len(area)
    assert np.all(np.sum(normals[solid] * centres[solid], axis=1) > 0)
    rig = geometry.basket_and_rigging(0.55)
    normals = _face_normals(rig.vertices[:, :3], rig.indices)
    vertex_normals = rig.vertices[rig.indices.reshape(-1, 3)[:, 0], 3:6]
    assert np.all(np.sum(normals * vertex_normals, axis=1) > 0)
