"""The chimneys' shadows and the sky they hide (gl/chimney_light.py): the texture the GPU draws
agrees with the same closed form in numpy, and behaves as a column in front of the sun's disc."""

from __future__ import annotations

import numpy as np
import pytest

from renderer.frame.camera import direction_from_angles
from renderer.frame.chimneys import Chimneys
from renderer.frame.sun import sun_angular_radius
from renderer.frame.terrain_data import HeightField
from renderer.gl.chimney_light import SIDE, SILHOUETTE, TOP, ChimneyLight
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
