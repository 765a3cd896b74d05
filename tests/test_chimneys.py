"""Fairy chimneys: the column-and-cap mesh and where the seed stands them (numpy), and in frame."""

from __future__ import annotations

import numpy as np

from renderer.frame.chimneys import (
    FOOT,
    HEIGHT,
    LOWER_SLOPES,
    SLOPE,
    SPACING,
    _slope,
    chimney_mesh,
    place_chimneys,
)
from renderer.frame.state import frame_state
from renderer.frame.terrain_data import height_field
from renderer.gl.renderer import Renderer
from tests.conftest import tiny


def test_the_mesh_is_a_column_under_a_wider_cap_with_outward_normals():
    mesh = chimney_mesh(16)
    p, n, cap = mesh.vertices[:, :3], mesh.vertices[:, 3:6], mesh.vertices[:, 6]
    radius = np.hypot(p[:, 0], p[:, 2])
    assert np.allclose(np.linalg.norm(n, axis=1), 1.0, atol=1e-5)
    # Outward: away from the axis on the sides, up on the dome, down under the cap's overhang.
    side = radius > 1e-3
    outward = (n[side, 0] * p[side, 0] + n[side, 2] * p[side, 2]) / radius[side]
    assert (outward > -1e-6).all() and (n[:, 1][cap == 1].max() > 0.95)
    # The cap overhangs the column's neck and sits on top of it; the foot is sunk.
    neck = radius[(cap == 0) & (p[:, 1] > 0.8)].max()
    assert radius[cap == 1].max() > 1.7 * neck
    assert p[cap == 1, 1].min() >= p[cap == 0, 1].max() - 1e-6
    assert p[:, 1].min() < 0 and p[:, 1].max() > 1.0
    # Triangles wound counter-clockwise from outside: their normals agree with the vertices'.
    tri = mesh.indices.reshape(-1, 3)
    a, b, c = (p[tri[:, k]] for k in range(3))
    face = np.cross(b - a, c - a)
    keep = np.linalg.norm(face, axis=1) > 1e-9
    assert (np.sum(face[keep] * n[tri[keep, 0]], axis=1) > 0).all()


def test_chimneys_stand_on_the_lower_slopes_apart_and_seeded():
    scene = tiny()
    field = height_field(scene.terrain, scene.seed)
    c = place_chimneys(field, 7, 50)
    assert len(c.height) == 50
    x, z = c.base[:, 0], c.base[:, 2]
    ground = field.world_height(x, z)
    world = field.heights * field.size * field.y_offset
    low, high = np.quantile(world, LOWER_SLOPES)
    assert ((ground >= low) & (ground <= high)).all()
    slope = _slope(field, x, z)
    assert ((slope >= SLOPE[0]) & (slope <= SLOPE[1])).all()
    assert (c.base[:, 1] <= ground + 1e-9).all()  # on the lowest ground under its foot
    assert (c.height >= HEIGHT[0] * field.size).all() and (c.height <= HEIGHT[1] * field.size).all()
    assert ((c.foot >= FOOT[0] * c.height) & (c.foot <= FOOT[1] * c.height)).all()
    apart = np.hypot(x[:, None] - x[None], z[:, None] - z[None])
    np.fill_diagonal(apart, np.inf)
    assert (apart >= SPACING * (c.foot[:, None] + c.foot[None])).all()
    again, other = place_chimneys(field, 7, 50), place_chimneys(field, 8, 50)
    assert np.array_equal(again.base, c.base) and not np.array_equal(other.base, c.base)


def test_the_default_valley_shows_its_chimneys_and_a_draft_drops_them(ctx):
    scene = tiny("output.width=320", "output.height=180")
    state = frame_state(scene, 4.5, 0)
    normals = Renderer(ctx, scene, "normals").render(state)[..., :3].astype(int)
    bare = tiny("output.width=320", "output.height=180", "look.chimneys=false")
    without = Renderer(ctx, bare, "normals").render(state)[..., :3].astype(int)
    chimney = np.abs(normals - without).max(-1) > 2
    assert 0.005 < chimney.mean() < 0.1  # a few percent of the frame
    # Columns: most of their pixels face sideways (the normal's y near 0, as colour ~128).
    up = normals[chimney, 1] / 255 * 2 - 1
    assert np.mean(np.abs(up) < 0.5) > 0.5
    beauty = Renderer(ctx, scene, "beauty").render(state)
    assert beauty[chimney, :3].mean() > 40  # lit, not black
