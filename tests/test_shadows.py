"""Sun shadows and sky light: the bakes against brute force in numpy, the shadow map's fit, and
the passes that show them."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from PIL import Image

from renderer.frame.bakes import (
    OCCLUSION_DIRECTIONS,
    OCCLUSION_REACH,
    disc_above,
    shadow_heights,
    sky_visibility,
    sun_visibility,
    terrain_light,
)
from renderer.frame.camera import direction_from_angles
from renderer.frame.state import frame_state
from renderer.frame.sun_view import (
    CASTER_CELL,
    MAX_PENUMBRA,
    balloon_spheres,
    fit_sun_view,
    nearest_casters,
    terrain_corners,
)
from renderer.frame.terrain_data import HeightField, height_field
from renderer.gl import shadow_map
from renderer.gl.renderer import Renderer
from tests.conftest import tiny

SUN_RADIUS = np.radians(0.5)


def column_field(dim=64, size=64.0, top=0.25, y_offset=0.5):
    """A flat map with one 2×2-texel column at its centre (world height size·y_offset·top)."""
    heights = np.zeros((dim, dim), np.float32)
    heights[dim // 2 - 1 : dim // 2 + 1, dim // 2 - 1 : dim // 2 + 1] = top
    return HeightField(heights, size, y_offset)


def test_disc_above_the_horizon_is_the_circles_area_fraction():
    assert disc_above(np.array(0.0), 0.1) == pytest.approx(0.5)
    assert disc_above(np.array(-0.1), 0.1) == 0.0 and disc_above(np.array(0.1), 0.1) == 1.0
    # A chord at half the radius: the segment's area by the textbook formula.
    t = 0.5
    segment = (np.arccos(t) - t * np.sqrt(1 - t * t)) / np.pi
    assert disc_above(np.array(0.05), 0.1) == pytest.approx(1 - segment, abs=1e-9)


@pytest.mark.parametrize("elevation", [10.0, 30.0])
def test_a_column_shadows_the_ground_behind_it_as_far_as_its_height_says(elevation):
    field = column_field()
    towards_sun = direction_from_angles(0.0, elevation)  # the sun towards +z (rows increasing)
    seen = sun_visibility(field, towards_sun, SUN_RADIUS)
    dim, cell = 64, 1.0
    height = field.size * field.y_offset * 0.25
    reach = height / np.tan(np.radians(elevation))  # the shadow's length, world units
    column = dim // 2 - 1  # a line of texels through the column, away from the sun (-z)
    behind = np.arange(dim // 2 - 2, -1, -1)
    distance = (dim // 2 - 1 - behind) * cell  # from the column's first row of texels
    for row, d in zip(behind, distance, strict=True):
        if d < 0.9 * reach:
            assert seen[row, column] < 0.05, (row, d, reach)
        elif d > 1.1 * reach + 2:
            assert seen[row, column] > 0.95, (row, d, reach)
    # Beside the column, and in front of it (towards the sun): nothing hides the sun.
    assert seen[:, : dim // 2 - 4].min() > 0.95
    assert seen[dim // 2 + 1 :, column].min() > 0.95


def test_the_penumbra_widens_with_the_suns_disc():
    field = column_field()
    towards_sun = direction_from_angles(0.0, 20.0)
    sharp = sun_visibility(field, towards_sun, np.radians(0.1))
    soft = sun_visibility(field, towards_sun, np.radians(3.0))
    partial = lambda v: ((v > 0.05) & (v < 0.95)).sum()  # noqa: E731
    assert partial(soft) > 3 * max(partial(sharp), 1)


def brute_shadow_height(field, towards_sun, elevation, rows, cols, step=0.05):
    """S at texel centres by a fine march of the terrain's own bilinear sampler, within the map."""
    dim, size = field.dim, field.size
    across = np.hypot(towards_sun[0], towards_sun[2])
    d = np.array([towards_sun[0], towards_sun[2]]) / across
    cell = size / dim
    x = ((cols + 0.5) / dim - 0.5) * size
    z = ((rows + 0.5) / dim - 0.5) * size
    best = field.world_height(x, z)
    for t in np.arange(step, 1.5 * size, step * cell):
        px, pz = x + t * d[0], z + t * d[1]
        inside = (np.abs(px) <= 0.5 * size - 0.5 * cell) & (np.abs(pz) <= 0.5 * size - 0.5 * cell)
        ahead = field.world_height(px, pz) - t * np.tan(elevation)
        best = np.where(inside, np.maximum(best, ahead), best)
    return best


@pytest.mark.slow
@pytest.mark.parametrize("azimuth, elevation", [(0.0, 4.5), (35.0, 8.0), (200.0, 15.0)])
def test_the_shadow_height_matches_a_ray_march_above_the_terrain(azimuth, elevation):
    scene = tiny("terrain.noise.amplitude=0.06")
    field = height_field(scene.terrain, scene.seed)
    towards_sun = direction_from_angles(azimuth, elevation)
    (baked,) = shadow_heights(field, towards_sun, (np.radians(elevation),))
    rng = np.random.default_rng(2)
    rows, cols = rng.integers(0, field.dim, (2, 400))
    true = brute_shadow_height(field, towards_sun, np.radians(elevation), rows, cols)
    got = baked[rows, cols]
    ground = field.heights[rows, cols] * field.size * field.y_offset
    assert (got >= ground - 1e-4).all()
    shadowed = true > ground + 0.5  # a ridge towards the sun rises over these
    assert shadowed.mean() > 0.1 if elevation < 10 else True
    # Points above the terrain: lit or not as the march says, but within a sliver of the edge.
    heights = ground + rng.uniform(0.0, 15.0, 400)
    clear = np.abs(heights - true) > 0.02 * field.size * field.y_offset
    assert ((heights < got) == (heights < true))[clear].mean() > 0.99
    assert np.median(np.abs(got - true)) < 0.05


def test_sky_visibility_is_one_on_a_plain_and_less_in_a_pit():
    flat = HeightField(np.full((48, 48), 0.3, np.float32), 48.0, 0.5)
    assert np.allclose(sky_visibility(flat), 1.0, atol=1e-6)
    r2 = ((np.arange(48) - 24.0) ** 2)[:, None] + ((np.arange(48) - 24.0) ** 2)[None, :]
    heights = (0.3 - 0.2 * np.exp(-r2 / 25.0)).astype(np.float32)  # a round pit, 4.8 deep
    pit = sky_visibility(HeightField(heights, 48.0, 0.5))
    assert pit[24, 24] < 0.8
    assert pit[2, 2] == pytest.approx(1.0, abs=1e-6)
    # Brute force: a fine march with the terrain's own bilinear sampler, the horizon's cos²
    # around the circle (the floor is level, so the horizon is measured from the horizontal).
    field = HeightField(heights, 48.0, 0.5)
    reach = OCCLUSION_REACH * 48
    u0 = (24 + 0.5) / 48
    shares = []
    for k in range(OCCLUSION_DIRECTIONS):
        angle = 2 * np.pi * (k + 0.5) / OCCLUSION_DIRECTIONS
        s = np.arange(0.05, reach, 0.05)
        rise = field.world_height(
            (u0 + s * np.cos(angle) / 48 - 0.5) * 48.0, (u0 + s * np.sin(angle) / 48 - 0.5) * 48.0
        ) - field.world_height(np.array(0.5), np.array(0.5))
        shares.append(np.cos(np.arctan(max((rise / s).max(), 0.0))) ** 2)
    assert pit[24, 24] == pytest.approx(np.mean(shares), abs=0.03)


def test_the_sun_view_holds_every_balloon_and_reaches_the_ground():
    rng = np.random.default_rng(3)
    positions = rng.uniform([-40, 20, -40], [40, 36, 40], (30, 3))
    size = rng.uniform(1.7, 2.2, 30)
    centres, radii = balloon_spheres(positions, size, 0.55)
    ground = terrain_corners(170.0, 30.0)
    view = fit_sun_view(direction_from_angles(30.0, 12.0), centres, radii, ground, 1024)
    # The extremes of every sphere across the map and along the rays lie inside [-1, 1].
    m = view.matrix
    for axis in range(3):
        for sign in (-1, 1):
            offset = sign * m[axis, :3] / np.linalg.norm(m[axis, :3])  # the farthest that way
            p = np.c_[centres + radii[:, None] * offset, np.ones(30)] @ m.T
            assert np.abs(p[:, axis]).max() <= 1.0 + 1e-9
    depth = (np.c_[ground, np.ones(8)] @ m.T)[:, 2]
    assert depth.max() <= 1.0
    assert view.texel == pytest.approx(2 / (np.linalg.norm(m[0, :3]) * 1024))


def test_the_casters_grid_holds_the_nearest_sphere_within_the_filters_reach():
    rng = np.random.default_rng(5)
    positions = rng.uniform([-40, 20, -40], [40, 36, 40], (12, 3))
    centres, radii = balloon_spheres(positions, rng.uniform(1.7, 2.2, 12), 0.55)
    side = 1024
    ground = terrain_corners(170, 30)
    view = fit_sun_view(direction_from_angles(30.0, 12.0), centres, radii, ground, side)
    to_map = np.diag([0.5, 0.5, 0.5, 1.0]) @ view.matrix
    to_map[:3, 3] += 0.5
    grid = nearest_casters(to_map, view, centres, radii, side)
    # Brute force, texel by texel: every sphere whose footprint comes within the filter's reach
    # (its widest disc plus a bilinear tap's texel) of the texel's centre.
    uv = (np.arange(side) + 0.5) / side
    mapped = np.c_[centres, np.ones(12)] @ to_map.T
    footprint = radii / (view.texel * side)
    near_depth = mapped[:, 2] - radii / view.depth
    brute = np.full((side, side), np.inf)
    for (u, v, _, _), r, d in zip(mapped, footprint, near_depth, strict=True):
        du, dv = np.abs(uv[None, :] - u), np.abs(uv[:, None] - v)
        within = np.hypot(du, dv) <= r + (MAX_PENUMBRA + 1) / side
        brute[within] = np.minimum(brute[within], d)
    cells = np.repeat(np.repeat(grid, CASTER_CELL, 0), CASTER_CELL, 1)[:side, :side]
    assert (cells <= brute + 1e-6).all()  # never more than the nearest caster that could be found
    assert np.isinf(cells).mean() > 0.5  # ... and most of the map has none near it
    assert np.isfinite(brute).sum() > 0.2 * np.isfinite(cells).sum()  # a tight cover


@pytest.mark.slow
@pytest.mark.parametrize("crowd", [(), ("balloons.count=60", "sun.elevation=25")])
def test_skipping_the_filter_where_no_caster_is_near_changes_no_pixel(ctx, crowd, monkeypatch):
    scene = tiny(*crowd, "output.width=320", "output.height=180")
    state = frame_state(scene, 4.5, 0)
    skipped = Renderer(ctx, scene, "sun-only").render(state).copy()
    grid = shadow_map.nearest_casters
    monkeypatch.setattr(shadow_map, "nearest_casters", lambda *a: np.full_like(grid(*a), -1.0))
    searched = Renderer(ctx, scene, "sun-only").render(state)  # every point searches the map
    assert np.array_equal(skipped, searched)
    assert luminance(skipped).mean() > 5


def render(ctx, scene, pass_name, t=4.5):
    return Renderer(ctx, scene, pass_name).render(frame_state(scene, t, 0)).copy()


def luminance(pixels):
    return pixels[..., :3].astype(float).mean(-1)


@pytest.fixture(scope="module")
def flat_map(tmp_path_factory):
    folder = tmp_path_factory.mktemp("flat")
    Image.fromarray(np.full((64, 64), 40, np.uint8)).save(folder / "flat.png")
    Image.new("RGB", (8, 8), (190, 190, 190)).save(folder / "grey.png")
    return folder


def test_balloons_shadow_a_measurable_share_of_a_flat_ground(ctx, flat_map):
    crowd = [
        f"terrain.heightmap={flat_map / 'flat.png'}",
        f"terrain.textures=[{flat_map / 'grey.png'},{flat_map / 'grey.png'}]",
        "terrain.noise.amplitude=0",
        "balloons.count=60",
        "sun.elevation=25",
        "camera.position=[0,110,-110]",
        "camera.target=[0,0,-25]",
        "camera.fov=50",
        "output.width=240",
        "output.height=136",
    ]
    lit = luminance(render(ctx, tiny(*crowd), "sun-only"))
    bare = luminance(render(ctx, tiny(*crowd, "look.balloon_shadows=false"), "sun-only"))
    ground = bare > 0  # the ground: what the sun lights without shadows (balloons too)
    darker = lit < 0.6 * bare
    assert darker[ground].mean() > 0.03  # a measurable share of the ground lies in shadow
    # ... and nothing is lit more, and the ground away from the balloons is untouched (no acne).
    assert (lit <= bare + 1).all()
    assert (np.abs(lit - bare)[ground] <= 1).mean() > 0.6


def sun_facing_share_in_shadow(ctx, *overrides):
    scene = tiny(*overrides, "output.width=320", "output.height=180", "balloons.count=1")
    sun = luminance(render(ctx, scene, "sun-only"))
    normals = render(ctx, scene, "normals")[..., :3].astype(float) / 255 * 2 - 1
    towards_sun = -frame_state(scene, 4.5).sun.direction
    facing = normals @ towards_sun > 0.25  # slopes the sun lights head on, unless hidden
    facing &= np.linalg.norm(normals, axis=-1) > 0.9  # terrain or balloon, not the black sky
    return (sun[facing] < 8).mean()


@pytest.mark.slow
def test_ridges_shadow_sun_facing_slopes_at_the_default_low_sun(ctx):
    assert sun_facing_share_in_shadow(ctx) > 0.08
    assert sun_facing_share_in_shadow(ctx, "look.terrain_shadows=false") < 0.01


def test_a_bake_is_kept_on_disk_and_read_back(tmp_path, monkeypatch):
    monkeypatch.setenv("CAPPA_CACHE", str(tmp_path))
    scene = tiny("terrain.noise.amplitude=0.05")
    args = (scene.terrain, 5, tuple(direction_from_angles(0, 8.0)), 0.02, True, True)
    first = terrain_light.__wrapped__(*args)
    (path,) = (tmp_path / "bakes").glob("*.npy")
    assert np.array_equal(np.load(path), first)
    path.write_bytes(b"not a bake")  # a damaged cache is baked again, and mended
    assert np.array_equal(terrain_light.__wrapped__(*args), first)
    assert np.array_equal(np.load(path), first)
    other = terrain_light.__wrapped__(scene.terrain, 5, args[2], 0.02, True, False)
    assert len(list((tmp_path / "bakes").glob("*.npy"))) == 2 and not np.array_equal(other, first)


@pytest.mark.slow
def test_a_balloon_low_behind_a_ridge_loses_the_sun(ctx, tmp_path):
    """A wall across a flat map between a low balloon and a low sun: the balloon is dark in the
    sun-only pass, and lit when the ridges cast no shadows or when it flies above the shadow."""
    heights = np.zeros((64, 64), np.uint8)
    heights[44:48] = 255  # a wall 34 units high at z ≈ 33, between the balloon and the sun (+z)
    Image.fromarray(heights).save(tmp_path / "wall.png")

    def balloon_light(y, *extra):
        scene = tiny(
            f"terrain.heightmap={tmp_path / 'wall.png'}",
            "terrain.noise.amplitude=0",
            "balloons.count=1",
            "sun.elevation=10",
            "sun.azimuth=0",
            f"camera.position=[-18,{y + 1},-4]",  # from the side: its sunlit half in view
            f"camera.target=[0,{y},0]",
            *extra,
        )
        state = frame_state(scene, 0.0, 0)
        placed = lambda p: dataclasses.replace(  # noqa: E731
            state, positions=np.array([p]), light_position=np.array([p]) + [0, -3, 0]
        )
        away = Renderer(ctx, scene, "albedo").render(placed([0.0, -500.0, 0.0])).copy()
        here = Renderer(ctx, scene, "albedo").render(placed([0.0, y, 0.0])).copy()
        balloon = np.abs(here.astype(int) - away.astype(int)).max(-1) > 0
        assert balloon.mean() > 0.02  # the balloon is in view
        return luminance(Renderer(ctx, scene, "sun-only").render(placed([0.0, y, 0.0])))[balloon]

    shadowed = balloon_light(12.0)
    unshadowed = balloon_light(12.0, "look.terrain_shadows=false")
    high = balloon_light(70.0)  # 70 - 33·tan 10° is well above the wall's top
    assert unshadowed.mean() > 20 and high.mean() > 20
    assert shadowed.mean() < 0.1 * unshadowed.mean()
