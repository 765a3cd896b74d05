"""The chimneys' shadows and the sky they hide (gl/chimney_light.py): the texture the GPU draws
agrees with the same closed form in numpy, and behaves as a column in front of the sun's disc."""

from __future__ import annotations

import numpy as np
import pytest

from renderer.frame.camera import direction_from_angles
from renderer.frame.chimney_casters import SILHOUETTE, TOP
from renderer.frame.chimneys import Chimneys
from renderer.frame.sun import sun_angular_radius
from renderer.frame.terrain_data import HeightField
from renderer.gl.chimney_light import SIDE, ChimneyLight
from renderer.gl.renderer import _scene_uniforms
from renderer.gl.textures import TextureUnits, height_texture
from tests.conftest import tiny
from tests.test_textures import fetched


def disc_below(t, radius):
    x = np.clip(t / radius, -1, 1)
    return 0.5 + (x * np.sqrt(1 - x * x) + np.arcsin(x)) / np.pi


def expected(columns, x, z, y, towards_sun, radius):
    """The shader's closed form, written again: (sun, sky) left at ground points (x, y, z)."""
    level = np.hypot(towards_sun[0], towards_sun[2])
    d = np.array([towards_sun[0], towards_sun[2]]) / level
    elevation = np.arctan2(towards_sun[1], level)
    sun, sky = np.ones_like(x), np.ones_like(x)
    for cx, cz, top, r in columns:
        qx, qz = cx - x, cz - z
        ahead, aside = qx * d[0] + qz * d[1], qz * d[0] - qx * d[1]
        far = np.maximum(ahead, r)
        centre, half = np.arctan2(aside, far), np.arctan2(r, far)
        across = disc_below(centre + half, radius) - disc_below(centre - half, radius)
        below = disc_below(np.arctan2(top - y, far) - elevation, radius)
        sun *= 1 - (ahead > r) * across * below
        dist = np.maximum(np.hypot(qx, qz), r)
        rise = np.sin(np.arctan2(np.maximum(top - y, 0), dist))
        sky *= 1 - np.arcsin(r / dist) / np.pi * rise**2
    return sun, sky


def chimney_light(ctx) -> ChimneyLight:
    """Two chimneys on flat ground, a low sun from +x."""
    scene = tiny("sun.elevation=6", "sun.azimuth=90")
    t = scene.terrain
    field = HeightField(np.full((64, 64), 0.3, np.float32), t.size, t.y_offset)
    ground = 0.3 * t.y_offset * t.size
    base = np.array([[0.0, ground, 0.0], [20.0, ground, -15.0]])
    columns = Chimneys(base, np.array([5.0, 3.0]), np.array([1.0, 0.6]), np.zeros(2))
    height_map = height_texture(ctx, field.heights)
    towards = direction_from_angles(scene.sun.azimuth, scene.sun.elevation)
    uniforms = _scene_uniforms(scene, field, 0) | TextureUnits().of("u_height_map")
    light = ChimneyLight(
        ctx, columns, field, height_map, towards, sun_angular_radius(scene), uniforms
    )
    light.scene, light.field, light.columns = scene, field, columns
    return light


@pytest.fixture
def drawn(ctx):
    """chimney_light's texture read back, with what it was drawn from."""
    light = chimney_light(ctx)
    texels = np.frombuffer(light.texture.read(), np.float16).reshape(SIDE, SIDE, 2)
    return light.scene, light.field, light.columns, texels.astype(np.float64)


def test_its_mip_levels_kept_with_the_bake_are_the_gls_own(ctx):
    first, kept = chimney_light(ctx), chimney_light(ctx)  # drawn, then read from the cache
    fresh = ctx.texture((SIDE, SIDE), 2, first.texture.read(), dtype="f2")
    fresh.build_mipmaps()
    for level in range(SIDE.bit_length()):
        size = SIDE >> level
        want = fetched(ctx, fresh, level, size, dtype="f4")
        for light in (first, kept):
            assert np.array_equal(fetched(ctx, light.texture, level, size, dtype="f4"), want)


def test_the_drawn_texture_is_the_closed_form(drawn):
    scene, field, columns, texels = drawn
    rng = np.random.default_rng(3)
    rows, cols = rng.integers(0, SIDE, (2, 400))
    u, v = (cols + 0.5) / SIDE, (rows + 0.5) / SIDE
    x, z = (u - 0.5) * field.size, (v - 0.5) * field.size
    y = field.sample_uv(u, v) * field.y_offset * field.size
    rows_c = np.column_stack([columns.base[:, 0], columns.base[:, 2],
                              columns.base[:, 1] + TOP * columns.height,
                              SILHOUETTE[columns.kinds] * columns.foot])  # fmt: skip
    towards = direction_from_angles(scene.sun.azimuth, scene.sun.elevation)
    sun, sky = expected(rows_c, x, z, y, towards, sun_angular_radius(scene))
    assert np.abs(texels[rows, cols, 0] - sun).max() < 2e-3  # half floats
    assert np.abs(texels[rows, cols, 1] - sky).max() < 2e-3


def test_a_column_shades_a_long_soft_streak_away_from_the_sun(drawn):
    scene, field, columns, texels = drawn

    def at(x, z):
        col = int((x / field.size + 0.5) * SIDE)
        row = int((z / field.size + 0.5) * SIDE)
        return texels[row, col]

    # The sun is towards +x, 6 degrees up: the first chimney's shadow runs along -x.
    assert at(-3.0, 0.0)[0] < 0.05  # right behind: the whole disc hidden
    assert 0.2 < at(-40.0, 0.0)[0] < 0.9  # past the umbra (r / disc radius), a penumbra
    assert at(-40.0, 0.0)[0] > at(-20.0, 0.0)[0]  # fading with the distance
    assert at(-80.0, 0.0)[0] > 0.95  # beyond its top's reach over the disc
    assert at(-10.0, 4.0)[0] > 0.99  # beside the streak
    assert at(3.0, 0.0)[0] == 1.0  # on the sun's side
    # The sky: a little darker at the foot, all of it far off.
    assert 0.8 < at(1.5, 0.0)[1] < 0.99 and at(60.0, 50.0)[1] > 0.999


@pytest.mark.slow
def test_the_land_behind_the_chimneys_loses_the_sun(ctx):
    # Sun-only, the chimneys on against off: off the chimneys themselves, the land only darkens,
    # along their shadows.
    from renderer.frame.state import frame_state
    from renderer.gl.renderer import Renderer

    w, h = 320, 180
    size = [f"output.width={w}", f"output.height={h}", "sun.elevation=20", "sun.azimuth=70"]
    on, off = tiny(*size), tiny(*size, "look.chimneys=false")
    state = frame_state(on, 4.0)
    with_them = Renderer(ctx, on, "sun-only")
    lit = with_them.render(state)[..., :3].astype(int)
    kinds = np.frombuffer(with_them.canvas.gbuffer.textures[0].read(), "f4").reshape(h, w, 4)[
        ..., 3
    ]
    without = Renderer(ctx, off, "sun-only").render(frame_state(off, 4.0))[..., :3].astype(int)
    land = kinds == 1
    change = (lit - without).sum(axis=2)[land]
    assert (change > 3).mean() < 0.001  # nothing brighter
    assert (change < -6).mean() > 0.01  # their shadows


@pytest.mark.slow
@pytest.mark.parametrize("deferred", [True, False])
def test_a_chimney_in_anothers_shadow_loses_the_sun(ctx, tmp_path, monkeypatch, deferred):
    # Flat ground, a low sun from +x: chimney B stands 5 units behind a taller one (A), C is B's
    # twin 12 units aside, out of A's shadow. Seen from the side, sun-only: B's face towards the
    # sun is in A's shadow, C's is lit, at the same distance from the camera.
    from PIL import Image

    from renderer.frame.state import frame_state
    from renderer.gl import drawables
    from renderer.gl.renderer import Renderer

    Image.fromarray(np.full((64, 64), 40, np.uint8)).save(tmp_path / "flat.png")
    w, h = 320, 180
    flat = [
        f"terrain.heightmap={tmp_path / 'flat.png'}",
        "terrain.noise.amplitude=0",
        f"output.width={w}",
        f"output.height={h}",
        "sun.elevation=6",
        "sun.azimuth=90",
        "balloons.count=1",
        "balloons.height=[60,61]",
        "look.balloon_shadows=false",
    ]
    t = tiny(*flat).terrain
    ground = 40 / 255 * t.y_offset * t.size
    x = np.array([0.0, -5.0, -5.0])  # A, B, C
    z = np.array([0.0, 0.0, 12.0])
    placed = Chimneys(
        np.column_stack([x, np.full(3, ground - 0.5), z]),
        np.array([7.0, 4.0, 4.0]),
        np.array([1.0, 0.8, 0.8]),
        np.zeros(3),
        np.ones(3, int),  # capped columns
    )
    monkeypatch.setattr(drawables, "place_chimneys", lambda field, seed: placed)
    # From the sun's side and across, past A: B's and C's sunward faces in view.
    camera = [f"camera.position=[12,{ground + 3},26]", f"camera.target=[-5,{ground + 2},6]",
              "camera.fov=35"]  # fmt: skip
    scene = tiny(*flat, *camera)
    state = frame_state(scene, 2.0)
    gbuffer = Renderer(ctx, scene, "sun-only")
    gbuffer.render(state)
    g = [np.frombuffer(t.read(), "f4").reshape(h, w, 4) for t in gbuffer.canvas.gbuffer.textures]
    lit = Renderer(ctx, scene, "sun-only", deferred=deferred).render(state)
    lit = lit[..., :3].astype(float).mean(axis=2)
    on_chimney = g[0][..., 3] == 2
    nearest = np.argmin(np.hypot(g[0][..., :1] - x, g[0][..., 2:3] - z), axis=-1)
    facing = g[1][..., 0] > 0.5  # towards the sun (+x)
    b = lit[on_chimney & facing & (nearest == 1)]
    c = lit[on_chimney & facing & (nearest == 2)]
    assert len(b) > 30 and len(c) > 30  # both in view, their sunward faces seen
    assert c.mean() > 60  # C is in the sun
    assert b.mean() < 0.3 * c.mean()  # B, in A's shadow, is not


@pytest.mark.slow
@pytest.mark.parametrize(
    "elevation, azimuth", [(2.0, 0.0), (6.0, 90.0), (25.0, 200.0), (60.0, 300.0)]
)
def test_each_chimneys_casters_are_all_that_hide_the_sun_from_it_and_few(elevation, azimuth):
    # Points all over each chimney (within its widest radius, from its sunk foot to its top):
    # every other chimney that hides any of the disc from one of them is in its list.
    from renderer.frame.chimney_casters import WIDEST, casters, columns
    from renderer.frame.chimneys import place_chimneys
    from renderer.frame.terrain_data import height_field

    scene = tiny(f"sun.elevation={elevation}", f"sun.azimuth={azimuth}")
    placed = place_chimneys(height_field(scene.terrain, scene.seed), scene.seed)
    towards = direction_from_angles(azimuth, elevation)
    radius = sun_angular_radius(scene)
    found, cols = casters(placed, towards, radius), columns(placed)
    n, rng = len(cols), np.random.default_rng(5)
    for i in range(n):
        angle, out = rng.uniform(0, 2 * np.pi, 300), WIDEST[placed.kinds[i]] * placed.foot[i]
        x = cols[i, 0] + out * np.sqrt(rng.uniform(0, 1, 300)) * np.cos(angle)
        z = cols[i, 1] + out * np.sqrt(rng.uniform(0, 1, 300)) * np.sin(angle)
        y = rng.uniform(placed.base[i, 1], cols[i, 2] + 0.13 * placed.height[i], 300)
        first, count = found.spans[i].astype(int)
        listed = {tuple(row) for row in found.rows[first : first + count]}
        others = np.delete(np.arange(n), i)
        # Each other chimney alone: one row of the closed form per chimney (broadcast).
        one_each = [tuple(cols[others].T[:, :, None])]
        at = [np.broadcast_to(v, (len(others), len(v))).copy() for v in (x, z, y)]
        hides = 1 - expected(one_each, *at, towards, radius)[0]
        for j, most in zip(others, hides.max(axis=1), strict=True):
            assert most < 1e-4 or tuple(cols[j]) in listed, (i, j, most)
    assert len(found.rows) < 0.1 * n * (n - 1)  # a short list each, not every other chimney
