"""Fairy chimneys: the column-and-cap mesh and where the seed stands them (numpy), and in frame."""

from __future__ import annotations

import numpy as np
import pytest

from renderer.frame.chimneys import (
    FOOT,
    HEIGHT,
    KINDS,
    LOWER_SLOPES,
    SLOPE,
    SPACING,
    Chimneys,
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


@pytest.mark.slow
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


def test_chimneys_stand_in_clusters_of_every_shape_from_short_to_over_four_times_taller():
    for seed in (7, 8, 21):
        scene = tiny(f"seed={seed}")
        field = height_field(scene.terrain, seed)
        c = place_chimneys(field, seed)
        assert len(c.height) >= 40
        assert c.height.max() >= 4 * c.height.min()  # a few units to several times that
        shares = np.bincount(c.kinds, minlength=len(KINDS)) / len(c.height)
        assert (shares > 0.1).all(), shares  # cones, capped columns and mushrooms
        # Clustered: their nearest neighbours are much closer than those of as many points
        # spread evenly at random over the same ground (Clark-Evans: R = 1 random, < 1 clumped).
        x, z = c.base[:, 0], c.base[:, 2]
        apart = np.hypot(x[:, None] - x[None], z[:, None] - z[None])
        np.fill_diagonal(apart, np.inf)
        nearest = apart.min(axis=1).mean()
        rng = np.random.default_rng(seed)
        u = rng.uniform(-0.46, 0.46, (2, 20000)) * field.size
        world = field.heights * field.size * field.y_offset
        low, high = np.quantile(world, LOWER_SLOPES)
        g, s = field.world_height(*u), _slope(field, *u)
        fits = (g >= low) & (g <= high) & (s >= SLOPE[0]) & (s <= SLOPE[1])
        area = fits.mean() * (0.92 * field.size) ** 2  # the ground they may stand on
        random_nearest = 0.5 * np.sqrt(area / len(x))
        assert nearest < 0.7 * random_nearest, (nearest, random_nearest)


@pytest.mark.slow
def test_each_shape_is_drawn_as_its_kind(ctx):
    # One chimney of each kind alone, seen level from the side: the cone narrows to a point, the
    # mushroom's cap overhangs its stem wider than the column's does (the widths of its
    # silhouette by rows, where the normals pass differs from the valley without it).
    import renderer.gl.drawables as drawables

    field = height_field(tiny().terrain, tiny().seed)
    y = float(field.world_height(np.array([0.0]), np.array([0.0]))[0])
    view = ("output.width=160", "output.height=160", "balloons.count=1", "look.horizon=false",
            f"camera.position=[0,{y + 4},-24]", f"camera.target=[0,{y + 4},0]",
            "camera.fov=40")  # fmt: skip
    scene, bare = tiny(*view), tiny(*view, "look.chimneys=false")
    without = Renderer(ctx, bare, "normals").render(frame_state(bare, 0.0))[..., :3].astype(int)
    widths = {}
    for kind, name in enumerate(KINDS):
        one = Chimneys(np.array([[0.0, y, 0.0]]), np.array([8.0]), np.array([1.6]),
                       np.zeros(1), np.array([kind]))  # fmt: skip
        original = drawables.place_chimneys
        drawables.place_chimneys = lambda *_args, one=one: one
        try:
            normals = Renderer(ctx, scene, "normals").render(frame_state(scene, 0.0))[..., :3]
        finally:
            drawables.place_chimneys = original
        mask = np.abs(normals.astype(int) - without).max(-1) > 2
        rows = np.flatnonzero(mask.any(1))
        assert rows.min() > 0 and len(rows) > 40, name  # all of it in the frame
        widths[name] = mask.sum(1)[rows]  # from its top down

    def top(w):  # the widest of its top fifth
        return w[: len(w) // 5].max()

    def low(w):  # the middle of its lower half
        return np.median(w[len(w) // 2 :])

    cone, column, mushroom = widths["cone"], widths["column"], widths["mushroom"]
    assert cone[0] <= 4 and top(cone) < 0.5 * low(cone)  # a point over a broad foot
    assert top(mushroom) > 1.8 * low(mushroom)  # a broad cap on a slender stem
    assert top(mushroom) / low(mushroom) > top(column) / low(column)
    assert top(column) > 1.3 * column[len(column) // 5 : len(column) // 2].min()  # cap over neck
