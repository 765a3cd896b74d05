"""Burners that fire: a seeded schedule that is a pure function of (seed, balloon, t), the
assignment's intensity as each light's base, the physics balloon's events driving its light, and
bursts that light the ground under their balloon."""

from __future__ import annotations

import json

import numpy as np
import pytest

from renderer.frame import geometry
from renderer.frame.burners import FADE_S, LONGEST, RISE_S, burst_levels, light_intensity
from renderer.frame.motion import fleet
from renderer.frame.state import frame_state
from renderer.gl.drawables import flame_rows
from renderer.gl.renderer import Renderer
from tests.conftest import SMALL, cappa, tiny

TIMES = np.arange(0.0, 120.0, 0.05)


def levels_over(scene, times=TIMES) -> np.ndarray:
    return np.array([burst_levels(scene, t) for t in times])


def test_bursts_off_are_todays_steady_lights_and_no_flames():
    scene = tiny("balloons.light.bursts.enabled=false")
    for t in (0.0, 4.5, 300.0):
        assert light_intensity(scene, t).tolist() == fleet(scene).light_intensity.tolist()
        state = frame_state(scene, t)
        assert not state.burst.any() and len(flame_rows(state, 0.55)) == 0


def test_the_schedule_is_a_function_of_t_alone_in_any_order():
    scene = tiny("balloons.count=40")
    forwards = levels_over(scene, TIMES[:400])
    shuffled = np.random.default_rng(1).permutation(400)
    backwards = np.array([burst_levels(scene, TIMES[i]) for i in shuffled])
    assert np.array_equal(backwards, forwards[shuffled])
    again = levels_over(tiny("balloons.count=40"), TIMES[:400])
    assert np.array_equal(again, forwards)
    other = levels_over(tiny("balloons.count=40", "seed=8"), TIMES[:400])
    assert not np.array_equal(other, forwards)


def test_each_burner_bursts_at_its_rate_for_its_length_within_the_schema():
    scene = tiny("balloons.count=30", "balloons.physics.count=0")
    b = scene.balloons.light.bursts
    levels = levels_over(scene)
    f = fleet(scene)
    assert np.all((f.burst_period >= b.every[0]) & (f.burst_period <= b.every[1]))
    for i in range(30):
        on = levels[:, i] > 0
        starts = np.flatnonzero(on[1:] & ~on[:-1])
        ends = np.flatnonzero(~on[1:] & on[:-1])
        # one burst a period (a slot), the time between starts within two periods
        assert abs(len(starts) - TIMES[-1] / f.burst_period[i]) <= 2
        assert np.all(np.diff(starts) * 0.05 <= 2 * f.burst_period[i] + 0.1)
        spans = (ends[ends > starts[0]][: len(starts) - 1] - starts[: len(starts) - 1]) * 0.05
        assert np.all(spans <= min(b.length[1], LONGEST * f.burst_period[i]) + 0.1)
        assert np.all(spans >= min(b.length[0], LONGEST * f.burst_period[i]) - 0.1)
    assert levels.max() == 1.0 and levels.min() == 0.0


def test_a_burst_ramps_with_no_jump_between_frames():
    """From pilot to full within RISE_S and back within FADE_S, smoothly: at 30 fps no frame
    jumps by more than a ramp's steepest step."""
    scene = tiny("balloons.count=20")
    times = np.arange(0.0, 60.0, 1 / 30)
    steps = np.abs(np.diff(levels_over(scene, times), axis=0))
    steepest = 1.5 / (30 * min(RISE_S, FADE_S, 1.5 / 3))  # smoothstep's slope is at most 1.5
    assert steps.max() <= steepest + 1e-9


def test_the_physics_balloon_fires_when_its_burner_events_say():
    scene = tiny("balloons.physics.count=1")
    events = scene.balloons.physics.burner
    levels = levels_over(scene, TIMES[:400])[:, 0]
    during = [
        any(e.at + RISE_S <= t <= e.at + e.duration - FADE_S for e in events) for t in TIMES[:400]
    ]
    outside = [not any(e.at <= t <= e.at + e.duration for e in events) for t in TIMES[:400]]
    assert np.all(levels[during] == 1.0) and np.all(levels[outside] == 0.0)


def test_a_burst_scales_the_seeded_base_between_pilot_and_strength():
    scene = tiny("balloons.light.bursts={pilot: 0.25, strength: 2.0}", "balloons.count=12")
    base = fleet(scene).light_intensity
    for t in (0.0, 3.3, 17.0):
        level = burst_levels(scene, t)
        assert np.allclose(light_intensity(scene, t), base * (0.25 + 1.75 * level))


@pytest.mark.gl
def test_the_ground_under_a_bursting_balloon_is_brighter_in_the_points_only_pass(ctx):
    scene = tiny("balloons.physics.count=1", "balloons.count=1", "balloons.height=[9, 9]")
    event = scene.balloons.physics.burner[0]
    before, during = event.at - 0.6, event.at + event.duration / 2
    assert burst_levels(scene, before)[0] == 0 and burst_levels(scene, during)[0] == 1
    renderer = Renderer(ctx, scene, "points-only")
    shown = []
    for t in (before, during):
        state = frame_state(scene, t)
        x, y, _ = state.camera.project(state.light_position - [0, 8, 0], 160, 90)[0]
        pixels = renderer.render(state).astype(float)
        box = pixels[max(0, int(y) - 6) : int(y) + 6, max(0, int(x) - 10) : int(x) + 10, :3]
        shown.append(box.mean())
    assert shown[1] > 1.5 * shown[0], shown


@pytest.mark.cli
def test_cappa_state_shows_a_bursts_intensity():
    args = ["scenes/cappadocia.yaml", *SMALL, "balloons.physics.count=1"]
    pilot, burst = (
        json.loads(cappa("state", *args, "--time", t).stdout)["balloons"][0]["light"]["intensity"]
        for t in ("0.2", "2.0")
    )
    scene = tiny("balloons.physics.count=1")
    base = float(fleet(scene).light_intensity[0])
    b = scene.balloons.light.bursts
    assert pilot == pytest.approx(base * b.pilot, abs=1e-6)
    assert burst == pytest.approx(base * b.strength, abs=1e-6)


@pytest.mark.gl
def test_a_flame_shows_at_the_mouth_during_a_burst_and_not_before(ctx):
    """Seen from the side and a little below, the gap between basket and mouth: warm and bright
    while the balloon bursts, the sky behind it before."""
    overrides = ("balloons.physics.count=1", "balloons.count=1", "output.width=320",
                 "output.height=180", "balloons.light.bursts.pilot=0")  # fmt: skip
    scene = tiny(*overrides)
    event = scene.balloons.physics.burner[0]
    during = event.at + event.duration / 2
    here = frame_state(scene, during)
    centre, size = here.positions[0], here.size[0]
    foot = centre + [0, (geometry.mouth_y(scene.balloons.stretch) - 0.2) * size, 0]
    eye = foot + [-5 * size, -0.5 * size, -5 * size]
    camera = f"camera={{position: {eye.tolist()}, target: {foot.tolist()}, fov: 20}}"
    scene = tiny(*overrides, camera)
    renderer = Renderer(ctx, scene)
    shown = []
    for t in (event.at - 0.5, during):
        pixels = renderer.render(frame_state(scene, t)).astype(int)
        shown.append(pixels[88:93, 158:163, :3].mean(axis=(0, 1)))  # the frame's centre
    before, lit = shown
    assert lit.sum() > before.sum() + 60 and lit[0] >= lit[2], shown  # brighter, and warm
