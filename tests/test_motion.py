"""Motion: circles, bobbing, waypoints, the physics balloon, and seeding per object."""

from __future__ import annotations

import numpy as np
import pytest

from renderer.frame.exposure import exposure
from renderer.frame.light_reach import MAX_RESPONSE, WINDOW_LOSS
from renderer.frame.motion import (
    CIRCLE,
    PHYSICS,
    STREAM_BALLOON,
    WAYPOINTS,
    BalloonDraws,
    CircleMotion,
    PhysicsMotion,
    WaypointMotion,
    balloon_positions,
    fleet,
)
from renderer.frame.state import frame_state
from renderer.frame.state_json import state_to_dict
from renderer.frame.tonemap import display
from renderer.scene.load import load_scene_text
from tests.conftest import tiny

TIMES = np.linspace(0, 60, 97)


def test_default_scene_has_every_kind_of_motion_also_with_12_balloons():
    for count in (9, 12, 5):
        kinds = set(fleet(tiny(f"balloons.count={count}")).kinds)
        assert kinds == {CIRCLE, WAYPOINTS, PHYSICS}, count


def test_circling_balloons_keep_their_radius_and_have_distinct_r_and_h():
    scene = tiny("balloons.count=40")
    c = fleet(scene).group(CircleMotion)
    circles = c.indices
    assert len(circles) >= 25
    cx, cz = scene.balloons.center
    for t in TIMES:
        pos = balloon_positions(scene, t)[circles]
        assert np.allclose(np.hypot(pos[:, 0] - cx, pos[:, 2] - cz), c.radius)
    assert len(np.unique(np.round(c.radius, 6))) == len(circles)
    assert len(np.unique(np.round(c.height, 6))) == len(circles)
    lo, hi = scene.balloons.radius
    assert np.all((c.radius >= lo) & (c.radius <= hi))


def test_bob_is_a_sine_of_its_own_omega():
    scene = tiny()
    c = fleet(scene).group(CircleMotion)
    i, amplitude, omega = c.indices[0], c.bob.amplitude[0], c.bob.omega[0]
    ys = np.array([balloon_positions(scene, t)[i, 1] for t in TIMES])
    assert np.allclose(ys, c.height[0] + amplitude * np.sin(omega * TIMES))
    assert 0 < amplitude < 2 and 0 < omega < 2  # gentle, like a real balloon


def test_circles_turn_at_their_omega():
    scene = tiny()
    c = fleet(scene).group(CircleMotion)
    i = c.indices[0]
    a, b = balloon_positions(scene, 0.0)[i], balloon_positions(scene, 1.0)[i]
    cx, cz = scene.balloons.center
    turned = np.arctan2(b[2] - cz, b[0] - cx) - np.arctan2(a[2] - cz, a[0] - cx)
    assert np.isclose((turned + np.pi) % (2 * np.pi) - np.pi, c.omega[0])


def test_waypoint_balloons_pass_through_their_waypoints():
    scene = tiny("balloons.bob_amplitude=[0,0]")
    w = fleet(scene).group(WaypointMotion)
    for i, path in zip(w.indices, w.paths, strict=True):
        for k, point in enumerate(path.points):
            assert np.allclose(balloon_positions(scene, path.times[k])[i], point)
        lap = path.times[-1]
        speeds = [
            np.linalg.norm(path.position(t + 0.01) - path.position(t)) / 0.01
            for t in np.linspace(0, lap, 50)
        ]
        assert 0.3 < np.median(speeds) < 6  # units per second: drifting, not racing


def test_physics_balloon_rises_after_a_burn_and_sinks_without():
    scene = tiny("balloons.physics.burner=[{at: 20, duration: 4, strength: 2}]")
    i = fleet(scene).kinds.index(PHYSICS)
    y = {t: balloon_positions(scene, t)[i, 1] for t in (8.0, 18.0, 20.0, 26.0)}
    assert y[18.0] < y[8.0]  # no burner: the balloon sinks
    assert y[26.0] > y[20.0] + 1  # after the burn it has climbed


def test_physics_frame_alone_equals_frame_after_stepping_from_zero():
    def make():
        return load_scene_text("seed: 7", ["balloons.physics.count=2"])

    fleet.cache_clear()
    alone = balloon_positions(make(), 11.9)
    fleet.cache_clear()
    scene = make()
    for t in np.arange(0, 11.9, 1 / 30):
        balloon_positions(scene, t)
    assert np.array_equal(alone, balloon_positions(scene, 11.9))


def test_physics_balloon_stays_in_a_sensible_volume():
    scene = tiny("balloons.physics.burner=[{at: 0, duration: 40, strength: 4}]")
    p = fleet(scene).group(PhysicsMotion)
    i, track = p.indices[0], p.tracks[0]
    for t in np.linspace(0, 240, 120):
        x, y, z = balloon_positions(scene, t)[i]
        assert y >= track.floor(x, z) - 1e-6
        assert y < scene.balloons.height[1] + 25
        assert np.hypot(x, z) < scene.balloons.radius[1] * 1.6


PER_BALLOON = ("positions", "yaw", "size", "texture", "light_position", "light_color")
# (light_range is not one: it is where all the fleet's lights together stop showing, so it
# follows the count; test_a_light_reaches_as_far_as_the_picture_can_show_it holds it)
PER_BALLOON += ("light_intensity", "burst")


def test_adding_a_balloon_reshuffles_no_other():
    """Every kind, every per-balloon value: balloon i is the same in a fleet of 9 as of 30."""
    few, many = (tiny(f"balloons.count={n}", "balloons.waypoints.every=3") for n in (9, 30))
    assert {CIRCLE, WAYPOINTS, PHYSICS} <= set(fleet(few).kinds)
    for t in (0.0, 5.0, 33.3):
        a, b = frame_state(few, t), frame_state(many, t)
        assert a.kinds == b.kinds[:9]
        for name in PER_BALLOON:
            assert np.array_equal(getattr(a, name), getattr(b, name)[:9]), name


def test_a_balloon_looks_the_same_whatever_its_neighbours_kinds():
    """The kinds are chosen apart from the draws: changing which balloons fly waypoints or by
    physics changes no balloon's size, texture, yaw or light, and no circling balloon's circle."""
    base = tiny("balloons.count=20")
    other = tiny("balloons.count=20", "balloons.waypoints.every=2", "balloons.physics.count=3")
    a, b = fleet(base), fleet(other)
    assert a.kinds != b.kinds
    for name in ("size", "texture", "spin", "light_color", "light_intensity"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    both = [i for i in range(20) if a.kinds[i] == b.kinds[i] == CIRCLE]
    assert len(both) >= 5
    pa, pb = balloon_positions(base, 7.0), balloon_positions(other, 7.0)
    assert np.array_equal(pa[both], pb[both])


def test_the_draws_are_each_balloons_own_stream_in_field_order():
    """BalloonDraws' order is the contract: balloon i's k-th field is the k-th draw of its stream,
    and a fleet of any size draws the same values for it."""
    seed = 5
    small, large = BalloonDraws.draw(seed, 3), BalloonDraws.draw(seed, 12)
    for i in (0, 2):
        stream = np.random.default_rng([seed, STREAM_BALLOON, i]).uniform(0, 1, 64)
        assert [column[i] for column in small] == stream[: len(BalloonDraws._fields)].tolist()
        assert [column[i] for column in large] == [column[i] for column in small]


def test_seeds_give_different_fleets_and_are_reproducible():
    assert np.array_equal(
        balloon_positions(tiny("seed=3"), 2.0), balloon_positions(tiny("seed=3"), 2.0)
    )
    assert not np.allclose(
        balloon_positions(tiny("seed=3"), 2.0), balloon_positions(tiny("seed=4"), 2.0)
    )


def test_envelope_textures_vary_and_every_one_is_reachable():
    n = len(tiny().balloons.envelope_textures)
    assert n >= 5
    seen = set()
    for seed in range(6):
        textures = fleet(tiny(f"seed={seed}", "balloons.count=8")).texture
        assert len(set(textures)) > 1
        seen |= set(textures.tolist())
    assert seen == set(range(n))


def test_lights_ride_with_their_balloons():
    scene = tiny()
    for t in (0.0, 7.0):
        s = frame_state(scene, t)
        offset = s.light_position - s.positions
        assert np.allclose(offset[:, [0, 2]], 0)
        assert np.allclose(offset[:, 1], scene.balloons.light.offset * s.size)
    f = fleet(scene)
    lo, hi = scene.balloons.light.intensity
    assert np.all((f.light_intensity >= lo) & (f.light_intensity <= hi))
    assert len({tuple(c) for c in f.light_color}) > 1


def test_a_light_reaches_as_far_as_the_picture_can_show_it():
    scene = tiny("balloons.count=40")
    light = scene.balloons.light
    s = frame_state(scene, 0.0)
    # At its range, each of the n lights gives the brightest surface there is a radiance a; the
    # windows leave out at most WINDOW_LOSS a of each. All n together, added to any pixel (a
    # grid of backgrounds from black to white, at the scene's metered exposure), move it by at
    # most half an 8-bit step, and by very nearly that where the display curve is steepest.
    f2 = light.falloff**2
    at_range = s.light_intensity * MAX_RESPONSE * f2 / (f2 + s.light_range**2)
    left_out = len(at_range) * WINDOW_LOSS * at_range.max()
    shown = exposure(scene)
    background = np.geomspace(1e-6, 50.0, 200_000) / shown
    moved = (display(background + left_out, shown) - display(background, shown)) * 255
    assert moved.max() <= 0.5 + 1e-6
    assert moved.max() > 0.49
    assert np.allclose(at_range, at_range[0])  # each light gives the same radiance a at its range
    # Far beyond the balloons' height above the ground (they fly 20-36 units up).
    assert np.all(s.light_range > 2 * scene.balloons.height[1])
    fixed = frame_state(tiny("balloons.count=5", "balloons.light.range=30"), 0.0)
    assert np.all(fixed.light_range == 30)


def test_the_first_balloon_flies_by_physics_and_every_fourth_after_it_on_waypoints():
    """docs/drawn.md's pattern, read from how each balloon moves: a circling balloon keeps its
    distance from the centre; a balloon whose path follows the wind is the physics one; one whose
    path follows the waypoints' speed is on waypoints."""
    base = ["balloons.count=13", "balloons.physics.count=1", "balloons.waypoints.every=4"]
    times = TIMES[::8]

    def paths(*extra):
        scene = tiny(*base, *extra)
        return np.stack([balloon_positions(scene, t) for t in times], axis=1), scene

    path, scene = paths()
    windy, _ = paths("balloons.physics.wind=9")
    slow, _ = paths("balloons.waypoints.speed=[0.2,0.3]")
    cx, cz = scene.balloons.center
    distance = np.hypot(path[..., 0] - cx, path[..., 2] - cz)
    circles = np.ptp(distance, axis=1) < 1e-6
    physics = np.abs(windy - path).max(axis=(1, 2)) > 0.1
    waypoints = np.abs(slow - path).max(axis=(1, 2)) > 0.1
    seen = [
        {CIRCLE: c, PHYSICS: p, WAYPOINTS: w}
        for c, p, w in zip(circles, physics, waypoints, strict=True)
    ]
    assert all(sum(kinds.values()) == 1 for kinds in seen)  # each moves one way only
    kinds = [next(k for k, v in kinds.items() if v) for kinds in seen]
    assert kinds == [PHYSICS] + [CIRCLE, CIRCLE, CIRCLE, WAYPOINTS] * 3


def test_auto_camera_frames_balloons_and_sun():
    scene = tiny("balloons.count=12")
    w, h = scene.output.width, scene.output.height
    for t in (0.0, 10.0, 30.0):
        s = frame_state(scene, t)
        px = s.camera.project(s.positions, w, h)
        assert np.all((px[:, 0] > 0) & (px[:, 0] < w) & (px[:, 1] > 0) & (px[:, 1] < h))
        sun = s.camera.project(s.sun.position[None], w, h)[0]
        assert 0 < sun[0] < w and 0 < sun[1] < h and sun[2] > 0


@pytest.mark.slow
def test_sun_disc_is_drawn_where_its_light_comes_from_for_any_sun():
    # From `cappa state`'s data: the disc's centre seen from the camera within a quarter of its
    # angular radius of the direction the light arrives from, wherever the camera is.
    for elevation in (1, 4.5, 10, 25, 40, 60):
        for azimuth in (0, 75, 180, 290):
            for camera in ([], ["camera={position: [30, 12, -50], target: [0, 20, 0]}"]):
                sun = f"sun={{elevation: {elevation}, azimuth: {azimuth}}}"
                scene = tiny(sun, *camera)
                data = state_to_dict(scene, frame_state(scene, 3.0))
                seen = np.subtract(data["sun"]["position"], data["camera"]["position"])
                seen /= np.linalg.norm(seen)
                light = -np.asarray(data["sun"]["direction"])
                angle = np.degrees(np.arccos(np.clip(seen @ light, -1, 1)))
                assert angle < data["sun"]["angular_radius_deg"] / 4, (elevation, azimuth, camera)
                assert np.isclose(np.degrees(np.arcsin(light[1])), elevation, atol=1e-4)


def test_framing_keeps_the_sun_and_the_ground_for_sun_elevations_up_to_60():
    for elevation in (0, 7, 20, 35, 50, 60):
        scene = tiny(f"sun.elevation={elevation}", "sun.azimuth=40")
        s = frame_state(scene, 0.0)
        w, h, cam = scene.output.width, scene.output.height, s.camera
        # the whole disc inside the frame
        up = np.cross(np.cross(-s.sun.direction, [0, 1, 0]), -s.sun.direction)
        up /= np.linalg.norm(up)
        rim = s.sun.position + s.sun.radius * np.array([up, -up, [0, 0, 0]])
        px = cam.project(rim, w, h)
        assert np.all((px[:, 0] > 0) & (px[:, 0] < w) & (px[:, 1] > 0) & (px[:, 1] < h)), elevation
        # the horizon no lower than 40% of the frame's height above its bottom (the ground below
        # it), and every balloon in frame
        forward = cam.target - cam.position
        level = cam.position + 1e4 * np.array([forward[0], 0, forward[2]]) / np.hypot(
            *forward[[0, 2]]
        )
        assert cam.project(level[None], w, h)[0, 1] <= 0.6 * h + 0.5, elevation
        balloons = cam.project(s.positions, w, h)
        assert np.all((balloons[:, 0] > 0) & (balloons[:, 0] < w) & (balloons[:, 1] < h))
    low = frame_state(tiny("sun.elevation=7"), 0.0).camera
    assert low.fov == tiny().framing.fov  # a low sun keeps the framing's own view
