"""The sky, the haze and the land to the horizon: GLSL against numpy, and the frames that show
them."""

from __future__ import annotations

import colorsys

import moderngl
import numpy as np
import pytest

from renderer.frame import horizon
from renderer.frame.camera import direction_from_angles
from renderer.frame.sky_colours import DAWN_ELEVATION, DAY_ELEVATION, day_share
from renderer.frame.state import frame_state
from renderer.frame.terrain_data import height_field
from renderer.gl.renderer import Renderer
from renderer.gl.shaders import build_program, set_uniforms
from renderer.gl.textures import height_texture
from tests.conftest import tiny

PROBE = """
#include "atmosphere.glsl"
in vec3 in_a;
in vec3 in_b;
out vec4 v_out;
void main() {
#ifdef SKY
    v_out = vec4(sky_color(normalize(in_a)), 0.0);
#else
    v_out = vec4(haze_depth(in_a), 0.0, 0.0, 0.0);
#endif
}
"""


@pytest.fixture
def probe(glsl_probe):
    """Runs the atmosphere chunk's functions on the GPU for rows of input."""
    return lambda inputs, uniforms, defines=None: glsl_probe(PROBE, inputs, uniforms, defines)


def test_haze_depth_is_the_integral_of_the_valleys_density(probe):
    camera = np.array([3.0, 40.0, -90.0])
    rng = np.random.default_rng(2)
    points = np.c_[rng.uniform(-80, 80, 64), rng.uniform(0, 45, 64), rng.uniform(-80, 80, 64)]
    points[0] = camera + [50.0, 0.0, 0.0]  # a level ray: the closed form's limit
    haze, valley, height = 0.002, 0.01, 4.0
    got = probe(
        points,
        {
            "u_camera_position": tuple(camera),
            "u_haze": haze,
            "u_valley_haze": valley,
            "u_haze_height": height,
        },
    )[:, 0]
    s = np.linspace(0, 1, 20001)[None, :, None]
    path = camera + s * (points - camera)[:, None, :]  # (points, samples, 3)
    density = haze + valley * np.exp(-path[..., 1] / height)
    length = np.linalg.norm(points - camera, axis=1)
    expected = np.trapezoid(density, s[0, :, 0], axis=1) * length
    assert np.allclose(got, expected, rtol=2e-3)
    # The valley's own haze: a ray down into the valley meets far more of it than one as long
    # across the tops.
    low, high = probe(
        np.array([camera + [0, -38, 60], camera + [0, 0, 71.0]]),
        {
            "u_camera_position": tuple(camera),
            "u_haze": 0.0,
            "u_valley_haze": valley,
            "u_haze_height": height,
        },
    )[:, 0]
    assert low > 10 * high


def test_the_sky_has_no_kink_at_the_horizon(probe):
    """The sky's colour against elevation has one slope at the horizon, from either side, where
    the old sky's slope jumped (a visible crease across the frame)."""
    away = 180.0  # looking away from the sun: the horizon band without the glow
    elevations = np.linspace(-2.0, 2.0, 81)
    dirs = np.array([direction_from_angles(away, e) for e in elevations])
    uniforms = {
        "u_camera_position": (0.0, 30.0, 0.0),
        "u_sun_position": tuple(np.array([0, 30, 0]) + 400 * direction_from_angles(0, 4.5)),
        "u_sky_zenith": (0.03, 0.04, 0.12),
        "u_sky_horizon": (0.9, 0.3, 0.1),
        "u_sky_glow": (2.0, 0.7, 0.15),
    }
    color = probe(dirs, uniforms, {"SKY": None})[:, :3].sum(1)
    slopes = np.diff(color) / np.diff(elevations)
    jumps = np.abs(np.diff(slopes))
    assert jumps.max() < 0.1 * np.abs(slopes).max() + 1e-4
    # ... and the sky still darkens upwards from the horizon.
    high = probe(np.array([direction_from_angles(away, 40.0)]), uniforms, {"SKY": None})
    assert high[0, :3].sum() < color[40] * 0.7


def render(ctx, scene, pass_name="beauty", t=4.5):
    return Renderer(ctx, scene, pass_name).render(frame_state(scene, t, 0)).copy()


@pytest.mark.slow
def test_the_sun_disc_is_brighter_than_its_glow(ctx):
    scene = tiny("output.width=320", "output.height=180")
    pixels = render(ctx, scene)[..., :3].astype(float).sum(-1)
    state = frame_state(scene, 4.5)
    x, y, _ = state.camera.project(state.sun.position[None], 320, 180)[0]
    radius_px = 180 / 2 / np.tan(np.radians(state.camera.fov) / 2) * state.sun.angular_radius
    rows, cols = np.mgrid[0:180, 0:320]
    r = np.hypot(cols + 0.5 - x, rows + 0.5 - y) / radius_px
    disc, glow = pixels[r < 0.6], pixels[(r > 1.3) & (r < 2.0)]
    assert len(disc) and len(glow)
    assert disc.min() > glow.max() + 10


def test_the_land_runs_on_to_the_horizon_without_a_seam(ctx):
    scene = tiny()
    t = scene.terrain
    field = height_field(t, scene.seed)
    texture = height_texture(ctx, field.heights)
    texture.use(0)
    model = np.diag([t.size, t.size, t.size, 1.0]).T.astype("f4").tobytes()
    common = {
        "u_model": model,
        "u_y_offset": t.y_offset,
        "u_texel_size": 1.0 / field.dim,
        "u_view_projection": np.identity(4, dtype="f4").tobytes(),
        "u_height_map": 0,
        "u_flat_normals": False,
    }
    edge = horizon.edge_uvs(8) * 1.0  # a coarse grid's edge: the same k / quads
    ring = build_program(ctx, "horizon.vert", varyings=("v_world", "v_normal"))
    land = build_program(ctx, "terrain.vert", varyings=("v_world", "v_normal"))
    set_uniforms([ring, land], common)
    set_uniforms([ring], horizon.horizon_uniforms(field))

    def capture(program, rows, layout, names):
        vbo = ctx.buffer(np.asarray(rows, "f4").tobytes())
        vao = ctx.vertex_array(program, [(vbo, layout, *names)])
        out = ctx.buffer(reserve=len(rows) * 24)
        vao.transform(out, moderngl.POINTS, vertices=len(rows))
        data = np.frombuffer(out.read(), dtype="f4").reshape(-1, 6).copy()
        for thing in (vao, vbo, out):
            thing.release()
        return data

    at_edge = capture(ring, np.c_[edge, np.zeros(len(edge))], "2f 1f", ("in_uv", "in_distance"))
    terrain = capture(land, edge, "2f", ("in_uv",))
    assert np.array_equal(at_edge, terrain)  # the same bits: positions and normals
    far = capture(ring, np.c_[edge, np.full(len(edge), 2000.0)], "2f 1f", ("in_uv", "in_distance"))
    assert (np.hypot(far[:, 0], far[:, 2]) > 2000).all()
    plain = horizon.horizon_uniforms(field)
    top = t.size * t.y_offset * (plain["u_plain_height"] + plain["u_hills"])
    assert (np.abs(far[:, 1]) <= top + 1e-3).all()
    for thing in (ring, land, texture):
        thing.release()


def test_with_the_horizon_the_view_shows_land_up_to_it(ctx):
    scene = tiny("output.width=320", "output.height=180")
    state = frame_state(scene, 4.5)
    # Sea level straight ahead, far beyond the height map but short of the far plane.
    ahead = state.camera.target - state.camera.position
    ahead[1] = 0
    point = state.camera.position + 0.8 * state.camera.far * ahead / np.linalg.norm(ahead)
    point[1] = 0.0
    x, y, _ = state.camera.project(point[None], 320, 180)[0]
    with_land = render(ctx, scene, "albedo")[int(y), :, :3].max(-1)
    without = render(
        ctx, tiny("output.width=320", "output.height=180", "look.horizon=false"), "albedo"
    )[int(y), :, :3].max(-1)
    assert (with_land > 0).mean() > 0.95  # land all across the frame below the horizon
    assert (without == 0).mean() > 0.5  # where the map's own land had ended


def sky_hue(ctx, elevation):
    """The mean hue (degrees) and colour of the sky in a frame: the pixels the albedo pass leaves
    black (nothing drawn), away from the sun's glow."""
    scene = tiny("output.width=320", "output.height=180", f"sun.elevation={elevation}")
    state = frame_state(scene, 0.0)
    sky = render(ctx, scene, "albedo", t=0.0)[..., :3].max(-1) == 0
    x, y, _ = state.camera.project(state.sun.position[None], 320, 180)[0]
    rows, cols = np.mgrid[0:180, 0:320]
    sky &= np.hypot(cols - x, rows - y) > 60
    mean = render(ctx, scene, t=0.0)[..., :3][sky].astype(float).mean(0) / 255
    assert sky.mean() > 0.2
    return 360 * colorsys.rgb_to_hsv(*mean)[0], mean


@pytest.mark.slow
def test_the_sky_turns_from_dawn_to_day_as_the_sun_climbs(ctx):
    hues = {e: sky_hue(ctx, e) for e in (4.5, 45)}
    blue = 215.0  # a clear day sky's hue
    dawn, day = (abs(((hues[e][0] - blue) + 180) % 360 - 180) for e in (4.5, 45))
    assert day < 25 < dawn  # bluer by hue at 45 degrees than at 4.5
    r, g, b = hues[45][1]
    assert b > g > r  # a day sky: blue over green over red


def test_the_day_share_climbs_from_the_scenes_dawn_colours_to_a_day_sky():
    shares = [day_share(e) for e in np.linspace(-5, 90, 200)]
    assert day_share(DAWN_ELEVATION) == 0.0 and day_share(0) == 0.0
    assert day_share(DAY_ELEVATION) == pytest.approx(1.0) and day_share(90) == 1.0
    assert np.all(np.diff(shares) >= 0)
    assert 0.2 < day_share(15) < day_share(45) < 1.0
