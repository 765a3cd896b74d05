"""The land drawn once per view (gl/static_layer.py), and its still light kept (gl/drawables.py's
Lighting): a frame built on them is the frame drawn whole, byte for byte, in every pass; a camera
that moves never builds on them."""

from __future__ import annotations

from dataclasses import replace

import moderngl
import numpy as np
import pytest

from renderer.frame.state import frame_state
from renderer.gl.renderer import PASSES, Renderer
from renderer.gl.static_layer import bytes_per_pixel, fits
from tests.conftest import tiny
from tests.test_golden import flat_map

TIMES = (0.0, 1.5, 4.5)  # the first frame draws whole, the second draws the layer, the third reuses


def frames_alike(ctx, scene, pass_name="beauty", states=None):
    """Each state's frame from one renderer that keeps the layer, against a fresh renderer's;
    returns how many frames were built on the layer."""
    kept = Renderer(ctx, scene, pass_name)
    states = states or [frame_state(scene, t, i) for i, t in enumerate(TIMES)]
    for state in states:
        reused = kept.render(state)
        fresh = Renderer(ctx, scene, pass_name).render(state)
        assert np.array_equal(reused, fresh), f"t={state.time}: {(reused != fresh).any(2).sum()} px"
    assert kept.static_layer is not None
    return kept.static_layer.reused


@pytest.mark.slow
@pytest.mark.parametrize("pass_name", PASSES)
def test_a_frame_on_the_layer_is_the_frame_drawn_whole_in_every_pass(ctx, pass_name):
    assert frames_alike(ctx, tiny(), pass_name) == len(TIMES) - 1


@pytest.mark.parametrize(
    "overrides",
    [
        ("output.fxaa=true",),
        ("balloons.count=100",),
        ("output.samples=4",),
        tuple(f"look.{key}=false" for key in ("chimneys", "horizon", "balloon_shadows")),
    ],
    ids=["fxaa", "100-balloons", "msaa-debug-view", "look-off"],
)
def test_a_frame_on_the_layer_is_the_frame_drawn_whole(ctx, overrides):
    # MSAA shades the land as it is drawn: only its debug views have a layer.
    pass_name = "albedo" if "output.samples=4" in overrides else "beauty"
    assert frames_alike(ctx, tiny(*overrides), pass_name) == len(TIMES) - 1


def test_a_flat_map_on_the_layer_is_drawn_whole(ctx, tmp_path):
    scene = tiny(f"terrain.heightmap={flat_map(tmp_path)}", "sun.elevation=25")
    assert frames_alike(ctx, scene) == len(TIMES) - 1


def test_balloons_at_equal_depth_keep_the_one_drawn_first(ctx):
    # The last balloon moved onto the first, in another colour: every fragment of one ties with
    # the other's, and drawing them whole keeps the one drawn first; so must drawing them over
    # the land.
    scene = tiny("balloons.count=4")
    states = []
    for i, t in enumerate(TIMES):
        s = frame_state(scene, t, i)
        twin = {k: getattr(s, k).copy() for k in ("positions", "yaw", "size", "texture")}
        for column in twin.values():
            column[-1] = column[0]
        twin["texture"][-1] = (s.texture[0] + 1) % 3
        states.append(replace(s, **twin))
    assert frames_alike(ctx, scene, states=states) == len(TIMES) - 1


def test_balloons_sunk_into_the_land_keep_their_pixels_at_equal_depth(ctx):
    # A hundred balloons cut through the ground: along the cuts a balloon's fragment can tie the
    # land's depth, and drawing them whole keeps the balloon there (the land, drawn after them,
    # fails). Here one pixel at t=2 ties: drawn over the land testing '<' instead, it is land.
    scene = tiny("balloons.count=100", "output.width=480", "output.height=270")
    states = []
    for i, t in enumerate((0.0, 1.0, 2.0, 3.0)):
        s = frame_state(scene, t, i)
        positions = s.positions.copy()
        positions[:, 1] = 2.0
        states.append(replace(s, positions=positions))
    assert frames_alike(ctx, scene, "albedo", states) == 3


def test_a_moving_camera_draws_every_frame_whole(ctx):
    scene = tiny("camera.orbit={radius: 70, height: 6, speed: 6}")
    assert frames_alike(ctx, scene) == 0


def test_a_sun_that_moves_draws_every_frame_whole(ctx):
    # The sun is the scene's today; a frame whose sun is elsewhere is another view all the same.
    scene = tiny()
    states = []
    for i, t in enumerate(TIMES):
        s = frame_state(scene, t, i)
        towards = np.array([np.cos(0.1 * i), 0.2, np.sin(0.1 * i)])
        towards /= np.linalg.norm(towards)
        states.append(replace(s, sun=replace(s.sun, direction=-towards)))
    assert frames_alike(ctx, scene, states=states) == 0


def test_a_camera_that_stops_builds_on_the_layer_from_its_second_still_frame(ctx):
    # Held at its end pose after the span: frames at 2.5 s and after share one view.
    dolly = (
        "camera.dolly={start: {position: [-60, 80, -140], target: [0, 20, 0], fov: 40},"
        " end: {position: [-20, 30, -60], target: [5, 28, 10], fov: 45}, span: [0, 2]}"
    )
    scene = tiny(dolly)
    states = [frame_state(scene, t, i) for i, t in enumerate((0.0, 1.0, 2.5, 3.0, 4.5))]
    assert frames_alike(ctx, scene, states=states) == 2


def test_a_still_view_shades_its_land_from_the_kept_light(ctx):
    scene = tiny()
    renderer = Renderer(ctx, scene)
    frames = [renderer.render(frame_state(scene, t, i)).copy() for i, t in enumerate(TIMES)]
    assert renderer.lighting is not None and renderer.static_layer is not None
    assert renderer.lighting.still_key == renderer.static_layer.key
    # The kept light is what the land is shaded from: without it, the land is another picture.
    assert renderer.lighting.kept is not None
    for texture in renderer.lighting.kept.textures:
        texture.write(bytes(texture.width * texture.height * 16))
    again = renderer.render(frame_state(scene, TIMES[-1], len(TIMES)))
    assert (again != frames[-1]).any(axis=2).mean() > 0.3


def test_a_still_view_writes_its_kept_sky_back(ctx):
    scene = tiny()
    renderer = Renderer(ctx, scene)
    frames = [renderer.render(frame_state(scene, t, i)).copy() for i, t in enumerate(TIMES)]
    assert renderer.sky.kept is not None and renderer.sky.key is not None
    texture = renderer.sky.kept[0]
    texture.write(bytes(texture.width * texture.height * 4))
    again = renderer.render(frame_state(scene, TIMES[-1], len(TIMES)))
    sky = (frames[-1] != again).any(axis=2)
    assert sky.mean() > 0.2 and (again[sky][:, :3] == 0).all()  # the sky, black now


def test_the_layer_is_not_kept_where_the_land_is_shaded_as_drawn(ctx):
    assert Renderer(ctx, tiny("output.samples=4")).static_layer is None


def test_a_layer_and_its_kept_light_take_what_the_gbuffer_may(ctx):
    renderer = Renderer(ctx, tiny())
    target, _ = renderer.canvas.surfaces
    # The G-buffer's three RGBA32F and a depth, the kept light's three RGBA32F, the sky's RGBA8.
    assert bytes_per_pixel(target, kept_light=True) == 104
    assert fits(2560 * 1440, 104) and not fits(3840 * 2160, 104)
    assert bytes_per_pixel(Renderer(ctx, tiny(), "albedo").canvas.surfaces[0], False) == 12


def test_what_a_still_view_keeps_is_drawn_whatever_culling_the_draws_before_left(ctx):
    # The kept light and the kept sky are full-screen triangles drawn when a view is kept; a
    # renderer sharing the context (or a draw of its own) may have left faces culled.
    scene = tiny()
    states = [frame_state(scene, t, i) for i, t in enumerate(TIMES)]
    kept = Renderer(ctx, scene)
    for state in states[:2]:
        kept.render(state)
    assert kept.lighting is not None
    kept.lighting.still_key = kept.sky.key = None  # the next frame keeps them again
    original = kept.shadow_map.draw

    def culling_left(*args):
        uniforms = original(*args)
        ctx.enable(moderngl.CULL_FACE)
        ctx.cull_face = "front_and_back"  # every triangle culled, whichever way it faces
        return uniforms

    kept.shadow_map.draw = culling_left
    reused = kept.render(states[2])
    assert np.array_equal(reused, Renderer(ctx, scene).render(states[2]))
