"""The physics balloon: any time reached in bounded steps and flat memory, with the same states
as the original integrator (one numpy step at a time from t = 0, every step kept)."""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest

from renderer.frame.motion import (
    CEILING_GAIN,
    CHECKPOINT_STEPS,
    EDGE_PULL,
    PHYSICS_DT,
    PILOT_GAIN,
    PILOT_MARGIN,
    VERTICAL_DAMPING,
    PhysicsMotion,
    PhysicsTrack,
    fleet,
)
from renderer.scene.load import load_scene_text


class ReferenceTrack:
    """The integrator stepped one numpy step at a time, every state kept: the oracle of the
    bounded seek (same constants, none of its shortcuts)."""

    def __init__(self, track: PhysicsTrack):
        self.t = track
        self.states = [np.array(track.checkpoints[0])]

    def wind(self, t: float) -> np.ndarray:
        tr = self.t
        waves = tr.wind_weight * np.sin(2 * np.pi * tr.wind_freq * t + tr.wind_phase)
        w = tr.params.wind * waves.sum(axis=1)
        return np.array([w[0], 0.0, w[1]])

    def burner(self, t: float) -> float:
        return sum(e.strength for e in self.t.params.burner if e.at <= t < e.at + e.duration)

    def floor(self, x: float, z: float) -> float:
        return float(self.t.field.world_height(x, z)) + self.t.floor_clearance

    def _step(self, state: np.ndarray, t: float) -> np.ndarray:
        tr, p = self.t, self.t.params
        pos, vel = state[:3], state[3:]
        acc = p.drag * (self.wind(t) - vel)
        acc[1] = p.buoyancy - p.gravity + self.burner(t) - VERTICAL_DAMPING * vel[1]
        floor = self.floor(pos[0], pos[2])
        if pos[1] < floor + PILOT_MARGIN:
            acc[1] += PILOT_GAIN * (floor + PILOT_MARGIN - pos[1])
        if pos[1] > tr.ceiling:
            acc[1] -= CEILING_GAIN * (pos[1] - tr.ceiling)
        offset = pos[[0, 2]] - tr.center
        distance = np.hypot(*offset)
        if distance > tr.max_radius:
            pull = -EDGE_PULL * (distance - tr.max_radius) * offset / distance
            acc[[0, 2]] += pull
        vel = vel + acc * PHYSICS_DT
        pos = pos + vel * PHYSICS_DT
        floor = self.floor(pos[0], pos[2])
        if pos[1] < floor:
            pos[1], vel[1] = floor, max(vel[1], 0.0)
        return np.concatenate([pos, vel])

    def state(self, t: float) -> np.ndarray:
        step = max(0.0, t) / PHYSICS_DT
        k = int(np.floor(step))
        while len(self.states) <= k + 1:
            n = len(self.states)
            self.states.append(self._step(self.states[-1], (n - 1) * PHYSICS_DT))
        a, b = self.states[k], self.states[k + 1]
        return a + (b - a) * (step - k)


SCENES = {
    "default": [],
    # low and windy over rough ground: the floor, the pilot's burn and the edge pull all act
    "ground": [
        "balloons.physics.count=3",
        "balloons.physics.wind=12",
        "balloons.physics.buoyancy=5",
        "balloons.radius=[2,4]",
        "terrain.noise.amplitude=0.5",
        "balloons.physics.burner=[{at: 3, duration: 1, strength: 9},"
        " {at: 3.5, duration: 9, strength: 7}]",
    ],
    # climbing to the ceiling from a given start
    "ceiling": ["balloons.physics.start=[5, 30, -4]", "balloons.physics.buoyancy=14"],
}
TIMES = [0.0, 1 / 240, 1.0, 3.4999, 7.3, 10.0, 19.99, 35.0, 61.0, 123.456]


def tracks(overrides) -> list[PhysicsTrack]:
    scene = load_scene_text("seed: 5", overrides)
    fleet.cache_clear()
    return fleet(scene).group(PhysicsMotion).tracks


@pytest.mark.slow
@pytest.mark.parametrize("name", SCENES)
def test_states_equal_the_original_integrator_bit_for_bit(name):
    for track, fresh in zip(tracks(SCENES[name]), tracks(SCENES[name]), strict=True):
        reference = ReferenceTrack(track)
        in_order = [track.state(t) for t in TIMES]
        for t, got in zip(TIMES, in_order, strict=True):
            assert np.array_equal(got, reference.state(t)), (name, t)
        for t, expected in reversed(list(zip(TIMES, in_order, strict=True))):
            assert np.array_equal(fresh.state(t), expected), (name, t)  # from checkpoints


@pytest.mark.slow
def test_seeking_costs_steps_from_the_nearest_checkpoint_only():
    track = tracks([])[0]
    far = 3000.0
    track.state(far)
    first = track.steps_taken
    assert first <= far / PHYSICS_DT + 2  # every step once, never twice
    for t in (far - 0.5, 2500.25, 17.0, far + 1 / 30):
        before = track.steps_taken
        track.state(t)
        assert track.steps_taken - before <= CHECKPOINT_STEPS + 1, t
    assert len(track.checkpoints) == int(far / PHYSICS_DT) // CHECKPOINT_STEPS + 1


@pytest.mark.slow
def test_memory_stays_flat_however_far_the_time():
    def peak(t: float) -> int:
        track = tracks([])[0]
        tracemalloc.start()
        track.state(t)
        used = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        return used

    near, far = peak(20.0), peak(200.0)
    assert far < near + 100_000  # 10x the time: a few checkpoints more, not 24,000 states


def test_the_scalar_height_lookup_is_world_height_to_the_bit():
    """HeightField.height_at (plain floats, for the physics step) is world_height's arithmetic:
    inside, on the edges, past them and between texels."""
    scene = load_scene_text("terrain: {noise: {amplitude: 0.3}}", ["output.width=160"])
    field = fleet(scene).group(PhysicsMotion).tracks[0].field
    half = field.size / 2
    rng = np.random.default_rng(3)
    points = np.concatenate(
        [rng.uniform(-1.2 * half, 1.2 * half, (500, 2)), [[-half, half], [half, -half], [0, 0]]]
    )
    height_at = field.height_at()
    assert [height_at(x, z) for x, z in points] == field.world_height(*points.T).tolist()
