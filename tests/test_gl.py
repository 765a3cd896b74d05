"""GL tier: tiny frames on the EGL context, and shaders checked against numpy formulas."""

from __future__ import annotations

import hashlib

import moderngl
import numpy as np
import pytest
from PIL import Image

from renderer.frame import geometry
from renderer.frame.exposure import exposure
from renderer.frame.passes import PASSES
from renderer.frame.state import frame_state
from renderer.frame.terrain_data import grid_quads, height_field
from renderer.gl.renderer import Renderer
from renderer.gl.shaders import build_program, set_uniforms
from renderer.gl.textures import height_texture
from tests.conftest import tiny


def render(ctx, scene, pass_name="beauty", t=2.0):
    return Renderer(ctx, scene, pass_name).render(frame_state(scene, t, 0)).copy()


def numpy_terrain_normals(heights: np.ndarray, uv: np.ndarray, y_offset: float, size: float):
    """The spec's finite differences, independently in numpy (Model = uniform scale by size)."""
    from renderer.frame.terrain_data import HeightField

    field = HeightField(heights, size, y_offset)
    texel = 1.0 / heights.shape[0]
    h = field.sample_uv(uv[:, 0], uv[:, 1])
    h_right = field.sample_uv(uv[:, 0] + 2 * texel, uv[:, 1])
    h_up = field.sample_uv(uv[:, 0], uv[:, 1] + 2 * texel)
    tangent = np.stack([np.full_like(h, texel), (h_right - h) * y_offset, np.zeros_like(h)], 1)
    bitangent = np.stack([np.zeros_like(h), (h_up - h) * y_offset, np.full_like(h, texel)], 1)
    n = np.cross(bitangent * size, tangent * size)
    return n / np.linalg.norm(n, axis=1, keepdims=True), h


def capture_terrain(ctx, heights, y_offset=0.5, size=80.0, quads=32):
    """Run the real terrain vertex shader with transform feedback: normals and heights."""
    program = build_program(ctx, "terrain.vert", varyings=("v_normal", "v_height", "v_world"))
    program["u_model"].write(np.diag([size, size, size, 1.0]).T.astype("f4").tobytes())
    program["u_y_offset"].value = y_offset
    program["u_texel_size"].value = 1.0 / heights.shape[0]
    program["u_view_projection"].write(np.identity(4, dtype="f4").tobytes())
    texture = height_texture(ctx, heights)
    texture.use(0)
    program["u_height_map"].value = 0
    mesh = geometry.grid(quads)
    vbo = ctx.buffer(mesh.vertices.tobytes())
    vao = ctx.vertex_array(program, [(vbo, "2f", "in_uv")])
    out = ctx.buffer(reserve=len(mesh.vertices) * 7 * 4)
    ctx.simple_framebuffer((4, 4)).use()
    vao.transform(out, moderngl.POINTS, vertices=len(mesh.vertices))
    data = np.frombuffer(out.read(), dtype="f4").reshape(-1, 7)
    for thing in (vao, vbo, out, texture, program):
        thing.release()
    return mesh.vertices.astype(np.float64), data[:, :3], data[:, 3], data[:, 4:7]


def test_terrain_normals_match_numpy_finite_differences(ctx):
    scene = tiny()
    heights = height_field(scene.terrain, scene.seed).heights
    uv, normals, h, world = capture_terrain(ctx, heights)
    expected, expected_h = numpy_terrain_normals(heights, uv, 0.5, 80.0)
    assert np.allclose(h, expected_h, atol=2e-3)
    assert np.max(np.linalg.norm(normals - expected, axis=1)) < 0.02
    assert np.std(normals[:, 1]) > 0.01  # a real relief, not a flat plane
    # Displacement happens in the vertex shader: the buffer's grid is flat, the output is not.
    assert np.allclose(world[:, 1], 80.0 * 0.5 * expected_h, atol=0.1)


def test_flat_height_map_gives_straight_up_normals(ctx):
    _, normals, _, world = capture_terrain(ctx, np.full((64, 64), 0.3, dtype=np.float32))
    assert np.allclose(normals, [0, 1, 0], atol=1e-6)
    assert np.allclose(world[:, 1], 80 * 0.5 * 0.3, atol=1e-3)


def test_envelope_deformation_matches_the_formula(ctx):
    program = build_program(
        ctx, "balloon.vert", defines={"ENVELOPE": None}, varyings=("v_object", "v_normal")
    )
    stretch = 0.55
    set_uniforms(
        [program], {"u_stretch": stretch, "u_view_projection": np.identity(4, dtype="f4").tobytes()}
    )
    mesh = geometry.sphere(24, 32)
    vbo = ctx.buffer(mesh.vertices.tobytes())
    inst = ctx.buffer(np.array([0, 0, 0, 1, 0, 0], dtype="f4").tobytes())
    vao = ctx.vertex_array(
        program, [(vbo, "3f 2x4", "in_position"), (inst, "4f 2f/i", "in_placement", "in_look")]
    )
    out = ctx.buffer(reserve=len(mesh.vertices) * 6 * 4)
    ctx.simple_framebuffer((4, 4)).use()
    vao.transform(out, moderngl.POINTS, vertices=len(mesh.vertices))
    data = np.frombuffer(out.read(), dtype="f4").reshape(-1, 6)
    p = mesh.vertices[:, :3].astype(np.float64)
    upper = p[:, 1] > 0
    assert np.allclose(data[upper, :3], p[upper], atol=1e-6)  # y > 0: unchanged
    assert np.allclose(data[:, :3], geometry.deform_envelope(p, stretch), atol=1e-5)
    # Normals stay perpendicular to the stretched surface: check against mesh edges.
    deformed = geometry.deform_envelope(p, stretch)
    grid = deformed.reshape(33, 25, 3)
    normals = data[:, 3:].reshape(33, 25, 3)
    along_lat = grid[5:-5, 2:, :] - grid[5:-5, :-2, :]
    along_lon = grid[6:-4, 1:-1, :] - grid[4:-6, 1:-1, :]
    n = normals[5:-5, 1:-1, :]
    assert np.max(np.abs(np.sum(n * along_lat, -1) / np.linalg.norm(along_lat, axis=-1))) < 0.02
    assert np.max(np.abs(np.sum(n * along_lon, -1) / np.linalg.norm(along_lon, axis=-1))) < 0.05
    for thing in (vao, vbo, inst, out, program):
        thing.release()


PHONG_TEST_SHADER = """
#include "phong.glsl"
in vec3 in_n; in vec3 in_l; in vec3 in_v; in vec3 in_color; in vec3 in_albedo; in vec3 in_light;
out vec3 v_result;
out float v_attenuation;
void main() {
    Material m = Material(in_albedo, 0.3, 27);
    v_result = phong(normalize(in_n), normalize(in_v), normalize(in_l), in_color, m);
    // in_light: distance, range, falloff
    v_attenuation = attenuation(in_light.x * in_light.x, 1.0 / (in_light.y * in_light.y),
                                1.0 / (in_light.z * in_light.z));
}
"""


def test_phong_and_attenuation_match_numpy(ctx, tmp_path, monkeypatch):
    import renderer.gl.shaders as shaders

    shader_dir = tmp_path / "glsl"
    shader_dir.mkdir()
    for f in shaders.GLSL_DIR.glob("*.glsl"):
        (shader_dir / f.name).write_text(f.read_text())
    (shader_dir / "phong_test.vert").write_text(PHONG_TEST_SHADER)
    monkeypatch.setattr(shaders, "GLSL_DIR", shader_dir)
    program = build_program(ctx, "phong_test.vert", varyings=("v_result", "v_attenuation"))
    rng = np.random.default_rng(5)
    n = 256
    normals = rng.normal(size=(n, 3))
    lights = rng.normal(size=(n, 3))
    views = rng.normal(size=(n, 3))
    colors = rng.uniform(0, 2, (n, 3))
    albedo = rng.uniform(0, 1, (n, 3))
    range_, falloff = rng.uniform(5, 30, n), rng.uniform(1, 10, n)
    dist = range_ * rng.uniform(0, 1.2, n)  # some beyond the range
    light = np.stack([dist, range_, falloff], 1)
    data = np.concatenate([normals, lights, views, colors, albedo, light], 1).astype("f4")
    vbo = ctx.buffer(data.tobytes())
    names = ("in_n", "in_l", "in_v", "in_color", "in_albedo", "in_light")
    vao = ctx.vertex_array(program, [(vbo, "3f 3f 3f 3f 3f 3f", *names)])
    out = ctx.buffer(reserve=n * 16)
    ctx.simple_framebuffer((4, 4)).use()
    vao.transform(out, moderngl.POINTS, vertices=n)
    result = np.frombuffer(out.read(), dtype="f4").reshape(n, 4)
    got, got_attenuation = result[:, :3], result[:, 3]

    def unit(a):
        return a / np.linalg.norm(a, axis=1, keepdims=True)

    N, L, V = unit(normals), unit(lights), unit(views)
    n_dot_l = np.sum(N * -L, 1)
    R = L - 2 * np.sum(N * L, 1, keepdims=True) * N
    spec = np.maximum(np.sum(R * V, 1), 0) ** 27
    expected = colors * (albedo * n_dot_l[:, None] + 0.3 * spec[:, None])
    expected[n_dot_l <= 0] = 0
    assert np.allclose(got, expected, atol=1e-4)
    # (1 - (d/range)^4)^2 / (1 + (d/falloff)^2), exactly 0 from the range on
    window = np.clip(1 - (dist / range_) ** 4, 0, 1) ** 2
    assert np.allclose(got_attenuation, window / (1 + (dist / falloff) ** 2), atol=1e-6)
    assert np.all(got_attenuation[dist >= range_] == 0) and np.any(dist >= range_)
    for thing in (vao, vbo, out, program):
        thing.release()


def test_beauty_frame_is_a_picture(ctx):
    pixels = render(ctx, tiny())
    assert pixels.shape == (90, 160, 4)
    rgb = pixels[..., :3].astype(float)
    assert 40 < rgb.mean() < 220  # neither black nor washed out
    assert rgb.std() > 12  # not flat
    assert np.all(pixels[..., 3] == 255)


@pytest.mark.slow
def test_same_seed_same_bytes_other_seed_other_terrain(ctx):
    a = render(ctx, tiny("seed=11"), "height")
    b = render(ctx, tiny("seed=11"), "height")
    c = render(ctx, tiny("seed=12"), "height")
    assert hashlib.sha256(a).hexdigest() == hashlib.sha256(b).hexdigest()
    assert not np.array_equal(a, c)


def test_noise_amplitude_zero_is_exactly_the_base_map():
    scene = tiny("terrain.noise.amplitude=0")
    from renderer.frame.terrain_data import read_heightmap

    assert np.array_equal(
        height_field(scene.terrain, 3).heights, read_heightmap(scene.terrain.heightmap)
    )
    assert np.array_equal(
        height_field(scene.terrain, 3).heights, height_field(scene.terrain, 4).heights
    )


def ramp_scene(tmp_path, *overrides):
    """A terrain whose height rises linearly with u, textured by two flat colours, from above."""
    ramp = np.tile(np.linspace(0, 1, 64), (64, 1))
    Image.fromarray((ramp * 65535).astype(np.uint16)).save(tmp_path / "ramp.png")
    Image.new("RGB", (8, 8), (200, 30, 20)).save(tmp_path / "low.png")
    Image.new("RGB", (8, 8), (20, 40, 210)).save(tmp_path / "high.png")
    text = """
terrain: {heightmap: ramp.png, textures: [low.png, high.png], size: 10, y_offset: 0.02,
          noise: {amplitude: 0}, limits: {low: 0.3, high: 0.7}}
camera: {position: [0, 30, 0.001], target: [0, 0, 0], fov: 16}
"""
    return tiny(*overrides, text=text, base_dir=tmp_path)


def test_height_pass_shows_the_clamped_blend_factor(ctx, tmp_path):
    scene = ramp_scene(tmp_path, "output.width=160", "output.height=160")
    pixels = render(ctx, scene, "height")[..., 0].astype(float) / 255
    state = frame_state(scene, 0.0)
    row = 80
    for u in np.linspace(0.1, 0.9, 9):
        x = (u - 0.5) * 10
        px = state.camera.project(np.array([[x, 0.1, 0.0]]), 160, 160)[0]
        expected = np.clip((u - 0.3) / 0.4, 0, 1)
        got = pixels[row, int(px[0])]
        assert abs(got - expected) < 0.04, (u, got, expected)


def test_albedo_below_low_is_first_texture_above_high_second(ctx, tmp_path):
    scene = ramp_scene(tmp_path, "output.width=160", "output.height=160")
    pixels = render(ctx, scene, "albedo")[..., :3].astype(int)
    state = frame_state(scene, 0.0)
    for u, colour in ((0.15, (200, 30, 20)), (0.85, (20, 40, 210))):
        px = state.camera.project(np.array([[(u - 0.5) * 10, 0.1, 0.0]]), 160, 160)[0]
        assert np.all(np.abs(pixels[80, int(px[0])] - colour) <= 2)


def test_sun_is_drawn_where_its_projection_says_in_its_colour(ctx):
    scene = tiny("sun.color=[1.0,0.5,0.2]", "output.width=320", "output.height=180")
    state = frame_state(scene, 0.0)
    x, y, _ = state.camera.project(state.sun.position[None], 320, 180)[0]
    pixels = render(ctx, scene, "albedo", t=0.0)
    centre = pixels[int(y), int(x), :3].astype(int)
    assert np.all(np.abs(centre - (255, 128, 51)) <= 2)
    disc = np.all(np.abs(pixels[..., :3].astype(int) - (255, 128, 51)) <= 2, axis=-1)
    ys, xs = np.nonzero(disc)
    assert abs(xs.mean() - x) < 2 and abs(ys.mean() - y) < 2


def test_sun_only_is_black_without_the_sun(ctx):
    dark = render(ctx, tiny("sun.intensity=0"), "sun-only")
    assert dark[..., :3].max() <= 3
    lit = render(ctx, tiny(), "sun-only")
    # Sunlit slopes in the same view: the ridge tops (the ridges hide the rest from a low sun).
    assert (lit[..., :3].max(-1) > 40).mean() > 0.02


def test_terrain_facing_the_sun_is_brighter(ctx, tmp_path):
    # A ridge: one slope faces the sun (at +Z), the other faces away.
    v = np.linspace(0, 1, 64)
    ridge = np.tile((1 - np.abs(v - 0.5) * 2)[:, None], (1, 64))
    Image.fromarray((ridge * 65535).astype(np.uint16)).save(tmp_path / "ridge.png")
    Image.new("RGB", (8, 8), (180, 180, 180)).save(tmp_path / "grey.png")
    text = """
terrain: {heightmap: ridge.png, textures: [grey.png, grey.png], size: 10, y_offset: 0.1,
          noise: {amplitude: 0}}
sun: {azimuth: 0, elevation: 30}
camera: {position: [0, 30, 0.001], target: [0, 0, 0], fov: 16}
balloons: {count: 1, height: [500, 500], physics: {count: 0}, waypoints: {every: 0}}
"""
    scene = tiny("output.width=120", "output.height=120", text=text, base_dir=tmp_path)
    pixels = render(ctx, scene, "sun-only")[..., :3].astype(float).mean(-1)
    state = frame_state(scene, 0.0)
    facing = state.camera.project(np.array([[0, 0.5, 2.5]]), 120, 120)[0]  # z > 0: towards sun
    away = state.camera.project(np.array([[0, 0.5, -2.5]]), 120, 120)[0]
    assert pixels[int(facing[1]), int(facing[0])] > pixels[int(away[1]), int(away[0])] + 20


@pytest.mark.slow
def test_points_only_lights_take_their_colour_and_fade_with_distance(ctx, tmp_path):
    Image.new("RGB", (8, 8), (230, 230, 230)).save(tmp_path / "white.png")
    Image.new("L", (16, 16), 0).save(tmp_path / "flat.png")
    text = """
terrain: {heightmap: flat.png, textures: [white.png, white.png], size: 40, noise: {amplitude: 0}}
camera: {position: [0, 60, 0.001], target: [0, 0, 0], fov: 40}
balloons:
  count: 1
  height: [6, 6]
  radius: [0.001, 0.001]
  bob_amplitude: [0, 0]
  physics: {count: 0}
  waypoints: {every: 0}
  light: {colors: [[1.0, 0.2, 0.1]], intensity: [6, 6], range: 18}
"""
    scene = tiny("output.width=128", "output.height=128", text=text, base_dir=tmp_path)
    pixels = render(ctx, scene, "points-only", t=0.0)[..., :3].astype(float)
    state = frame_state(scene, 0.0)
    lx, lz = state.light_position[0, 0], state.light_position[0, 2]

    def at(dx):
        x, y, _ = state.camera.project(np.array([[lx + dx, 0.0, lz]]), 128, 128)[0]
        return pixels[int(y), int(x)]

    near, mid, far = at(3.0), at(9.0), at(19.0)
    assert near[0] > near[1] * 2 and near[0] > near[2] * 2  # the light's red-orange colour
    assert near[0] > mid[0] > far[0]
    assert far.max() <= 2  # beyond its range: nothing
    size = ("output.width=128", "output.height=128", "balloons.count=2")
    more = tiny(*size, text=text, base_dir=tmp_path)
    # At the same exposure: a second light meters the frame down (frame/exposure.py).
    same = f"sky.exposure={exposure(scene) / exposure(more)}"
    more = tiny(*size, same, text=text, base_dir=tmp_path)
    assert exposure(more) == pytest.approx(exposure(scene))
    assert render(ctx, more, "points-only", t=0.0)[..., :3].sum() > pixels.sum() * 1.2


@pytest.mark.slow
def test_msaa_smooths_edges(ctx):
    hard = render(ctx, tiny(), "albedo")
    smooth = render(ctx, tiny("output.samples=4"), "albedo")
    # Antialiasing adds in-between colours along edges: more distinct values.
    assert len(np.unique(smooth.reshape(-1, 4), axis=0)) > len(
        np.unique(hard.reshape(-1, 4), axis=0)
    )


@pytest.mark.slow
def test_fxaa_blends_only_across_contrasty_edges(ctx):
    scene = tiny("output.width=192", "output.height=108")
    plain = render(ctx, scene)[..., :3].astype(int)
    smoothed = render(ctx, tiny("output.width=192", "output.height=108", "output.fxaa=true"))
    changed = np.abs(smoothed[..., :3].astype(int) - plain).max(-1) > 0
    luma = plain @ np.array([0.299, 0.587, 0.114])
    window = np.stack(  # each pixel's contrast with its 8 neighbours (as FXAA measures it)
        [np.roll(luma, (dy, dx), (0, 1)) for dy in (-1, 0, 1) for dx in (-1, 0, 1)]
    )
    contrast = (window.max(0) - window.min(0))[1:-1, 1:-1]
    changed = changed[1:-1, 1:-1]
    assert 0.005 < changed.mean() < 0.3  # some pixels, not the whole picture
    assert np.all(contrast[changed] >= 255 / 16 - 1)  # only where FXAA saw an edge
    # The debug passes are never touched.
    albedo = tiny("output.width=192", "output.height=108", "output.fxaa=true")
    assert np.array_equal(render(ctx, albedo, "albedo"), render(ctx, scene, "albedo"))


@pytest.mark.slow
@pytest.mark.parametrize("pass_name", PASSES)
def test_every_pass_renders(ctx, pass_name):
    pixels = render(ctx, tiny(), pass_name)
    assert pixels[..., :3].max() > 20


def test_normals_pass_shows_world_normals(ctx):
    pixels = (
        render(ctx, tiny("look.chimneys=false"), "normals")[..., :3].astype(float) / 255 * 2 - 1
    )
    bottom = pixels[-10:].reshape(-1, 3)  # terrain fills the bottom of the frame (no chimney)
    assert np.all(bottom[:, 1] > 0.3)  # pointing up, mostly
    assert np.allclose(np.linalg.norm(bottom, axis=1), 1, atol=0.08)


@pytest.mark.slow
def test_basket_and_connectors_share_one_texture_and_envelopes_their_own(ctx, tmp_path):
    Image.new("RGB", (8, 8), (255, 0, 255)).save(tmp_path / "magenta.png")
    text = """
balloons:
  count: 1
  height: [30, 30]
  radius: [0.001, 0.001]
  size: [2, 2]
  bob_amplitude: [0, 0]
  physics: {count: 0}
  waypoints: {every: 0}
  basket_texture: magenta.png
camera: {position: [0, 24, 9], target: [0, 26.5, 0], fov: 40}
"""
    scene = tiny("output.width=160", "output.height=160", text=text, base_dir=tmp_path)
    state = frame_state(scene, 0.0)
    pixels = render(ctx, scene, "albedo", t=0.0)[..., :3].astype(int)
    magenta = np.all(np.abs(pixels - (255, 0, 255)) <= 3, axis=-1)
    basket_y = state.positions[0, 1] + 2 * (geometry.mouth_y(0.55) - 0.57)
    bx, by, _ = state.camera.project(np.array([[0, basket_y, 0]]), 160, 160)[0]
    assert magenta[int(by), int(bx)]  # the basket is drawn with the shared texture
    ex, ey, _ = state.camera.project(state.positions[:1], 160, 160)[0]
    assert not magenta[int(ey), int(ex)]  # the envelope is not
    assert magenta.sum() > 40  # basket and the connectors


def test_a_cached_context_is_current_whenever_it_is_handed_out(ctx):
    """Two contexts in one thread (the session's and a job's): GL calls go to the current one, so
    the job's cached context must be made current again when handed out, after another was."""
    from renderer.batch.jobs import context_for

    mine = context_for(None)
    fbo = mine.simple_framebuffer((3, 5))
    fbo.use()
    ctx.__enter__()  # another context made current since (as the next GL test's fixture does)
    assert context_for(None) is mine
    # The framebuffer bound in the current context: the 3x5 one in mine, the session's 4x4 else.
    assert mine.detect_framebuffer().size == (3, 5)
    del fbo
    mine.gc()  # freed in mine (its objects are freed by gc(), in the thread it is current in)


@pytest.mark.slow
def test_a_1024_map_is_displaced_and_lit_texel_by_texel(ctx, tmp_path):
    """The finest map the terrain is meant for: its grid follows the map (terrain.quads null),
    one vertex per texel, displaced and given the spec's normals in the vertex shader."""
    dim = 1024
    y, x = np.mgrid[0:dim, 0:dim] / dim
    heights = 0.5 + 0.2 * np.sin(40 * x) * np.cos(31 * y) + 0.1 * np.sin(170 * (x + y))
    heights = heights.astype(np.float32)
    path = tmp_path / "fine.png"
    Image.fromarray(np.round(heights * 65535).astype(np.uint16)).save(path)
    scene = tiny(f"terrain.heightmap={path}", "terrain.noise.amplitude=0")
    field = height_field(scene.terrain, scene.seed)
    assert field.dim == dim and grid_quads(scene.terrain, field) == dim
    assert grid_quads(tiny("terrain.quads=64").terrain, field) == 64  # a scene's own count wins
    uv, normals, h, world = capture_terrain(ctx, field.heights, quads=dim)
    expected, expected_h = numpy_terrain_normals(field.heights, uv, 0.5, 80.0)
    assert len(uv) == (dim + 1) ** 2
    assert np.allclose(h, expected_h, atol=2e-3)
    assert np.percentile(np.linalg.norm(normals - expected, axis=1), 99.9) < 0.02
    assert np.std(normals[:, 0]) > 0.05  # the finest ripples (6 texels) tilt the normals
