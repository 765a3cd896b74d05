"""The balloons' motion: each balloon's kind (circle, waypoints, physics), its seeded draws, and
where it is at time t. Pure numpy; no GL, no clock.

Each kind is one class of the `Motion` protocol (where its balloons are at t, and each one's
whole path for framing), and `motion_of` is the one place that chooses a balloon's kind: a new
kind of motion is a class and a line there.

Randomness is seeded per object (numpy.random.default_rng([seed, stream, index])), so adding a
balloon never reshuffles the others. The physics balloons are integrated with a fixed step from
t = 0, so a frame is the same whether rendered alone, in a shard or in a full run.
"""

from __future__ import annotations

import colorsys
import functools
from dataclasses import dataclass
from typing import Any, ClassVar, NamedTuple, Protocol, TypeVar

import numpy as np

from renderer.frame.geometry import mouth_y
from renderer.frame.terrain_data import HeightField, height_field
from renderer.scene.model import Scene

CIRCLE, WAYPOINTS, PHYSICS = "circle", "waypoints", "physics"
STREAM_BALLOON, STREAM_WAYPOINTS, STREAM_PHYSICS, STREAM_FLEET, STREAM_LIGHT = 1, 2, 3, 4, 5
PHYSICS_DT = 1.0 / 120.0
CHECKPOINT_STEPS = 1200  # one kept state per 10 s: seeking back costs at most this many steps
# The physics balloon's flying, beyond the scene's gravity, buoyancy, drag, wind and burners:
VERTICAL_DAMPING = 0.5  # 1/s: the air's drag on rising and sinking
PILOT_MARGIN = 3.0  # world units above the floor under which the pilot burns
PILOT_GAIN = 1.2  # 1/s²: the pilot's burn per unit below that margin (a short burn, no landing)
CEILING_ABOVE = 6.0  # world units over balloons.height's top where the ceiling is
CEILING_GAIN = 1.0  # 1/s²: the push down per unit above the ceiling
EDGE_PULL = 0.3  # 1/s²: the pull back per unit outside balloons.radius's outer edge
FLOOR_MARGIN = 1.0  # world units of air between the basket and the ground at the lowest
WIND_FREQUENCY = (0.4, 1.6)  # each wind wave's frequency, in units of physics.wind_change
_GOLDEN = (np.sqrt(5.0) - 1) / 2  # low-discrepancy spreads: every radius and height distinct
_SILVER = np.sqrt(2.0) - 1


# --- the static part of the fleet ----------------------------------------------------------------


@dataclass(frozen=True)
class WaypointPath:
    points: np.ndarray  # (k, 3) world positions the balloon passes through
    times: np.ndarray  # (k + 1,) time at each waypoint within one lap (last = lap time)

    def position(self, t: float) -> np.ndarray:
        """Closed uniform Catmull–Rom through the points; segment time ∝ chord length."""
        lap = self.times[-1]
        s = t % lap
        k = int(np.searchsorted(self.times, s, side="right") - 1)
        k = min(k, len(self.points) - 1)
        u = (s - self.times[k]) / (self.times[k + 1] - self.times[k])
        n = len(self.points)
        p0, p1, p2, p3 = (self.points[(k + j) % n] for j in (-1, 0, 1, 2))
        u2, u3 = u * u, u * u * u
        position: np.ndarray = 0.5 * (
            2 * p1
            + (-p0 + p2) * u
            + (2 * p0 - 5 * p1 + 4 * p2 - p3) * u2
            + (-p0 + 3 * p1 - 3 * p2 + p3) * u3
        )
        return position


class PhysicsTrack:
    """A balloon flown by gravity, buoyancy, wind and burner events, stepped from t = 0.

    The k-th step is always computed from the (k-1)-th the same way, so a state is identical
    whether reached in one go, frame by frame, or from a checkpoint. Seeking costs one pass of
    plain float arithmetic per step (the wind and burners, which depend on t alone, are evaluated
    with numpy for a block of steps at once) and memory stays flat: only a checkpoint every
    CHECKPOINT_STEPS steps and the last state reached are kept.
    """

    def __init__(self, scene: Scene, index: int, field: HeightField, size: float):
        b, p = scene.balloons, scene.balloons.physics
        rng = np.random.default_rng([scene.seed, STREAM_PHYSICS, index])
        self.params = p
        self.center = np.array([b.center[0], b.center[1]])
        self.max_radius = b.radius[1]
        self.floor_clearance = size * (1 - mouth_y(b.stretch)) + FLOOR_MARGIN
        self.ceiling = b.height[1] + CEILING_ABOVE
        self.field = field
        # Wind: a few slow sinusoids per axis with seeded frequencies and phases: smooth, random.
        self.wind_freq = p.wind_change * rng.uniform(*WIND_FREQUENCY, (2, 3))
        self.wind_phase = rng.uniform(0, 2 * np.pi, (2, 3))
        self.wind_weight = rng.uniform(0.5, 1.0, (2, 3))
        self.wind_weight /= self.wind_weight.sum(axis=1, keepdims=True)
        if p.start is not None:
            start = np.array(p.start, dtype=np.float64)
        else:
            angle = rng.uniform(0, 2 * np.pi)
            r = rng.uniform(0.3, 0.6) * self.max_radius
            start = np.array(
                [
                    self.center[0] + r * np.cos(angle),
                    np.mean(b.height),
                    self.center[1] + r * np.sin(angle),
                ]
            )
        first = tuple(float(v) for v in np.concatenate([start, np.zeros(3)]))
        # The seek cache, the track's only mutable part (a Fleet is shared per scene: fleet()):
        self.checkpoints: list[tuple[float, ...]] = [first]  # state at step j * CHECKPOINT_STEPS
        self.last = (0, first)  # the last step reached and its state
        self.steps_taken = 0  # integration steps done so far (seeking cost, for tests)
        self._height_at = field.height_at()

    def wind(self, t: float | np.ndarray) -> np.ndarray:
        """The wind at t (a scalar) or at each of the times t (an array): (..., 3)."""
        t = np.asarray(t, dtype=np.float64)[..., None, None]
        waves = self.wind_weight * np.sin(2 * np.pi * self.wind_freq * t + self.wind_phase)
        w = self.params.wind * waves.sum(axis=-1)
        return np.stack([w[..., 0], np.zeros_like(w[..., 0]), w[..., 1]], axis=-1)

    def burner(self, t: float | np.ndarray) -> np.ndarray:
        """The burners' extra lift at t (a scalar) or at each of the times t (an array)."""
        t = np.asarray(t, dtype=np.float64)
        lift = np.zeros_like(t)
        for e in self.params.burner:  # in order, adding 0.0 for the idle ones: the same sums
            lift = lift + np.where((e.at <= t) & (t < e.at + e.duration), e.strength, 0.0)
        return lift

    def floor(self, x: float, z: float) -> float:
        """The lowest the balloon may fly above (x, z)."""
        return self._height_at(x, z) + float(self.floor_clearance)

    def _advance(self, k0: int, state: tuple[float, ...], k1: int) -> tuple[float, ...]:
        """The state at step k1 from the one at step k0, keeping a checkpoint at each multiple of
        CHECKPOINT_STEPS passed that is not kept yet."""
        p, dt, ceiling = self.params, PHYSICS_DT, self.ceiling
        height_at, clearance = self._height_at, float(self.floor_clearance)
        drag, lift = p.drag, p.buoyancy - p.gravity
        cx, cz, radius = float(self.center[0]), float(self.center[1]), float(self.max_radius)
        near_edge = radius * radius * (1 - 1e-9)  # inside this, hypot cannot exceed the radius
        # No floor is higher than this (a bilinear sample is a mix of its texels): above it the
        # floor tests below are false whatever the floor, so it need not be computed.
        highest = self.field.top * (1 + 1e-9) + self.floor_clearance + 1e-9
        px, py, pz, vx, vy, vz = state
        k = k0
        while k < k1:
            stop = min(k1, (k // CHECKPOINT_STEPS + 1) * CHECKPOINT_STEPS)
            times = np.arange(k, stop) * dt
            wind = self.wind(times)
            lifts = self.burner(times).tolist()
            for wx, wz, burn in zip(wind[:, 0].tolist(), wind[:, 2].tolist(), lifts, strict=True):
                ax = drag * (wx - vx)
                az = drag * (wz - vz)
                ay = lift + burn - VERTICAL_DAMPING * vy
                if py < highest + PILOT_MARGIN:
                    floor = height_at(px, pz) + clearance
                    if py < floor + PILOT_MARGIN:  # the pilot's instinct: a short burn
                        ay += PILOT_GAIN * (floor + PILOT_MARGIN - py)
                if py > ceiling:
                    ay -= CEILING_GAIN * (py - ceiling)
                ox, oz = px - cx, pz - cz
                if ox * ox + oz * oz > near_edge:  # stay over the valley, inside the frame
                    distance = float(np.hypot(ox, oz))
                    if distance > radius:
                        pull = -EDGE_PULL * (distance - radius)
                        ax += pull * ox / distance
                        az += pull * oz / distance
                vx, vy, vz = vx + ax * dt, vy + ay * dt, vz + az * dt
                px, py, pz = px + vx * dt, py + vy * dt, pz + vz * dt
                if py < highest:
                    floor = height_at(px, pz) + clearance
                    if py < floor:
                        py, vy = floor, max(vy, 0.0)
            self.steps_taken += stop - k
            k = stop
            if k % CHECKPOINT_STEPS == 0 and k // CHECKPOINT_STEPS == len(self.checkpoints):
                self.checkpoints.append((px, py, pz, vx, vy, vz))
        return px, py, pz, vx, vy, vz

    def _state_at_step(self, k: int) -> tuple[float, ...]:
        """From the checkpoint before k, or from the last state reached if that is nearer."""
        j = min(k // CHECKPOINT_STEPS, len(self.checkpoints) - 1)
        start = (j * CHECKPOINT_STEPS, self.checkpoints[j])
        if start[0] <= self.last[0] <= k:
            start = self.last
        state = self._advance(*start, k)
        self.last = (k, state)
        return state

    def state(self, t: float) -> np.ndarray:
        """Position and velocity at time t (linear between the two fixed steps around it)."""
        step = max(0.0, t) / PHYSICS_DT
        k = int(np.floor(step))
        a = np.array(self._state_at_step(k))
        b = np.array(self._state_at_step(k + 1))
        state: np.ndarray = a + (b - a) * (step - k)
        return state


# --- each balloon's own draws --------------------------------------------------------------------


class BalloonDraws(NamedTuple):
    """Each balloon's own uniform draws in [0, 1), one (n,) column a field: balloon i's are drawn
    from default_rng([seed, STREAM_BALLOON, i]) in the order of these fields. The order is the
    contract that keeps every balloon as it was when balloons are added or kinds change: a new
    draw goes at the end, never between."""

    size: np.ndarray  # envelope radius within balloons.size
    texture: np.ndarray  # which of balloons.envelope_textures
    yaw: np.ndarray  # starting yaw, a fraction of a turn
    yaw_rate: np.ndarray  # yaw rate within ±0.05 rad/s
    light_color: np.ndarray  # a pick from balloons.light.colors
    light_intensity: np.ndarray  # within balloons.light.intensity
    omega: np.ndarray  # a circle's angular speed within balloons.omega
    phase: np.ndarray  # a circle's starting angle, a fraction of a turn
    bob_amplitude: np.ndarray  # within balloons.bob_amplitude
    bob_omega: np.ndarray  # within balloons.bob_omega
    burst_period: np.ndarray  # within balloons.light.bursts.every
    burst_phase: np.ndarray  # where its first slot of bursts starts, a fraction of its period

    @classmethod
    def draw(cls, seed: int, count: int) -> BalloonDraws:
        width = len(cls._fields)
        rows = [
            np.random.default_rng([seed, STREAM_BALLOON, i]).uniform(0, 1, width)
            for i in range(count)
        ]
        return cls(*np.array(rows).reshape(count, width).T)


def _lerp(bounds: tuple[float, float], u: float | np.ndarray) -> np.ndarray:
    return np.asarray(bounds[0] + (bounds[1] - bounds[0]) * np.asarray(u))


@dataclass(frozen=True)
class Bob:
    """The spec's Δy = A·sin(ω_b·t), for each of a group of balloons."""

    amplitude: np.ndarray
    omega: np.ndarray

    @classmethod
    def drawn(cls, scene: Scene, draws: BalloonDraws, indices: np.ndarray) -> Bob:
        b = scene.balloons
        return cls(
            _lerp(b.bob_amplitude, draws.bob_amplitude[indices]),
            _lerp(b.bob_omega, draws.bob_omega[indices]),
        )

    def at(self, t: float) -> np.ndarray:
        return np.asarray(self.amplitude * np.sin(self.omega * t))


# --- the kinds of motion -------------------------------------------------------------------------


class Extent(NamedTuple):
    """Where a balloon can be, for framing: points along its whole path (its envelope's centre)
    and the most it rises or falls off them."""

    path: np.ndarray  # (k, 3)
    lift: float


class Motion(Protocol):
    """How the balloons of one kind move, as a group (so a kind can move them all at once)."""

    kind: ClassVar[str]  # its name in the frame state and `cappa state`
    indices: np.ndarray  # the fleet's balloons that move this way, ascending

    def __init__(self, scene: Scene, indices: np.ndarray, draws: BalloonDraws, size: np.ndarray):
        """`draws` and `size` (the envelope radii) are the whole fleet's."""

    def positions(self, t: float) -> np.ndarray:
        """(len(indices), 3): each one's envelope centre at time t."""
        ...

    def extent(self, index: int) -> Extent:
        """Balloon `index`'s whole path, not its position now: the camera depends on no time."""
        ...

    def describe(self, index: int) -> dict[str, Any] | None:
        """What `cappa state` shows of balloon `index`'s motion beyond its position, if anything."""
        ...


class CircleMotion(Motion):
    """The spec's motion: round balloons.center at its own radius and height, bobbing. Radii and
    heights are spread by low-discrepancy sequences over the fleet's index, so all differ."""

    kind = CIRCLE

    def __init__(self, scene: Scene, indices: np.ndarray, draws: BalloonDraws, size: np.ndarray):
        b = scene.balloons
        offsets = np.random.default_rng([scene.seed, STREAM_FLEET]).uniform(0, 1, 2)
        self.indices = indices
        self.center = b.center
        self.radius = _lerp(b.radius, (offsets[0] + indices * _GOLDEN) % 1.0)
        self.height = _lerp(b.height, (offsets[1] + indices * _SILVER) % 1.0)
        self.omega = _lerp(b.omega, draws.omega[indices])
        self.phase = draws.phase[indices] * 2 * np.pi
        self.bob = Bob.drawn(scene, draws, indices)
        self._row = {int(i): k for k, i in enumerate(indices)}

    def positions(self, t: float) -> np.ndarray:
        (cx, cz), angle = self.center, self.phase + self.omega * t
        return np.stack(
            [
                cx + self.radius * np.cos(angle),
                self.height + self.bob.at(t),
                cz + self.radius * np.sin(angle),
            ],
            1,
        )

    def extent(self, index: int) -> Extent:
        k, angles = self._row[index], np.linspace(0, 2 * np.pi, 24, endpoint=False)
        ring = np.stack(
            [
                self.center[0] + self.radius[k] * np.cos(angles),
                np.full(24, self.height[k]),
                self.center[1] + self.radius[k] * np.sin(angles),
            ],
            1,
        )
        return Extent(ring, self.bob.amplitude[k])

    def describe(self, index: int) -> dict[str, Any]:
        k, (cx, cz) = self._row[index], self.center
        return {
            "center": [round(float(x), 6) for x in (cx, self.height[k], cz)],
            "radius": float(self.radius[k]),
            "omega": float(self.omega[k]),
            "bob": {"amplitude": float(self.bob.amplitude[k]), "omega": float(self.bob.omega[k])},
        }


class WaypointMotion(Motion):
    """A closed spline through seeded points around the centre, at a seeded speed, bobbing."""

    kind = WAYPOINTS

    def __init__(self, scene: Scene, indices: np.ndarray, draws: BalloonDraws, size: np.ndarray):
        self.indices = indices
        self.paths = [_waypoint_path(scene, int(i)) for i in indices]
        self.bob = Bob.drawn(scene, draws, indices)
        self._row = {int(i): k for k, i in enumerate(indices)}

    def positions(self, t: float) -> np.ndarray:
        positions = np.array([path.position(t) for path in self.paths]).reshape(-1, 3)
        positions[:, 1] += self.bob.at(t)
        return positions

    def extent(self, index: int) -> Extent:
        k = self._row[index]
        path = self.paths[k]
        ring = np.array([path.position(t) for t in np.linspace(0, path.times[-1], 48)])
        return Extent(ring, self.bob.amplitude[k])

    def describe(self, index: int) -> None:
        return None


class PhysicsMotion(Motion):
    """Flown by gravity, buoyancy, wind and burner events (PhysicsTrack), within the fleet's area
    and between the ground and a ceiling."""

    kind = PHYSICS

    def __init__(self, scene: Scene, indices: np.ndarray, draws: BalloonDraws, size: np.ndarray):
        field = height_field(scene.terrain, scene.seed)
        self.indices = indices
        self.top = scene.balloons.height[1]
        self.tracks = [PhysicsTrack(scene, int(i), field, size[i]) for i in indices]
        self._row = {int(i): k for k, i in enumerate(indices)}

    def positions(self, t: float) -> np.ndarray:
        return np.array([track.state(t)[:3] for track in self.tracks]).reshape(-1, 3)

    def extent(self, index: int) -> Extent:
        track, angles = self.tracks[self._row[index]], np.linspace(0, 2 * np.pi, 24, endpoint=False)
        r = track.max_radius
        ring = np.stack(
            [
                track.center[0] + r * np.cos(angles),
                np.full(24, self.top),
                track.center[1] + r * np.sin(angles),
            ],
            1,
        )
        return Extent(ring, 0.0)

    def describe(self, index: int) -> None:
        return None


def motion_of(scene: Scene, index: int) -> type[Motion]:
    """The one place a balloon's kind is chosen: the first balloons.physics.count fly by physics,
    then every balloons.waypoints.every-th follows waypoints, and the rest circle."""
    b = scene.balloons
    if index < b.physics.count:
        return PhysicsMotion
    every = b.waypoints.every
    if every and (index - b.physics.count) % every == every - 1:
        return WaypointMotion
    return CircleMotion


def motion_kind(scene: Scene, index: int) -> str:
    return motion_of(scene, index).kind


# --- the fleet -----------------------------------------------------------------------------------

M = TypeVar("M", bound=Motion)


@dataclass(frozen=True)
class Fleet:
    """The static part of the fleet: how each balloon looks and how it moves."""

    groups: tuple[Motion, ...]  # one per kind present, each moving its own balloons
    of_balloon: tuple[Motion, ...]  # (n,) the group each balloon moves with
    size: np.ndarray  # (n,) envelope radius
    texture: np.ndarray  # (n,) index into balloons.envelope_textures
    spin: np.ndarray  # (n, 2) yaw phase and rate (radians, radians/s)
    light_color: np.ndarray  # (n, 3) display colour
    light_intensity: np.ndarray  # (n,) the assignment's seeded intensity: the bursts' base
    burst_period: np.ndarray  # (n,) seconds from one burst's start to the next (burners.py)
    burst_phase: np.ndarray  # (n,) seconds: where its slots of bursts start

    @property
    def kinds(self) -> tuple[str, ...]:
        return tuple(m.kind for m in self.of_balloon)

    def positions(self, t: float) -> np.ndarray:
        """(n, 3) envelope centres at time t."""
        positions = np.empty((len(self.of_balloon), 3))
        for motion in self.groups:
            positions[motion.indices] = motion.positions(t)
        return positions

    def position_of(self, index: int, t: float) -> np.ndarray:
        """(3,) balloon `index`'s envelope centre at time t (its group alone is moved)."""
        motion = self.of_balloon[index]
        row = int(np.searchsorted(motion.indices, index))
        return np.asarray(motion.positions(t)[row])

    def group(self, kind: type[M]) -> M:
        """The motion of the balloons of one kind (KeyError if there are none)."""
        found = next((m for m in self.groups if isinstance(m, kind)), None)
        if found is None:
            raise KeyError(kind.kind)
        return found


@functools.lru_cache(maxsize=16)
def fleet(scene: Scene) -> Fleet:
    """The scene's fleet, one per scene in a process and shared on purpose: its physics tracks
    keep their seek caches (PhysicsTrack.checkpoints, .last) from frame to frame, which changes
    no state they return (a state is the same however it is reached)."""
    b = scene.balloons
    n = b.count
    draws = BalloonDraws.draw(scene.seed, n)
    size = _lerp(b.size, draws.size)
    chosen = [motion_of(scene, i) for i in range(n)]
    groups = tuple(
        cls(scene, np.flatnonzero([c is cls for c in chosen]), draws, size)
        for cls in dict.fromkeys(chosen)
    )
    by_kind = {type(m): m for m in groups}
    return Fleet(
        groups=groups,
        of_balloon=tuple(by_kind[c] for c in chosen),
        size=size,
        texture=np.minimum(
            (draws.texture * len(b.envelope_textures)).astype(int), len(b.envelope_textures) - 1
        ),
        spin=np.stack([draws.yaw * 2 * np.pi, (draws.yaw_rate - 0.5) * 0.1], axis=1),
        light_color=_light_colors(scene, draws.light_color),
        light_intensity=_lerp(b.light.intensity, draws.light_intensity),
        burst_period=(period := _lerp(b.light.bursts.every, draws.burst_period)),
        burst_phase=draws.burst_phase * period,
    )


def _light_colors(scene: Scene, pick: np.ndarray) -> np.ndarray:
    """Each balloon's light colour (display values): from the palette by its draw `pick`, or
    (no palette) a random hue with saturation and value in the scene's ranges, from its own
    seeded stream."""
    light = scene.balloons.light
    if light.colors is not None:
        palette = np.asarray(light.colors, dtype=np.float64)
        picked: np.ndarray = palette[
            np.minimum((pick * len(palette)).astype(int), len(palette) - 1)
        ]
        return picked
    colors = []
    for i in range(len(pick)):
        hue, s, v = np.random.default_rng([scene.seed, STREAM_LIGHT, i]).uniform(0, 1, 3)
        saturation, value = float(_lerp(light.saturation, s)), float(_lerp(light.value, v))
        colors.append(colorsys.hsv_to_rgb(hue, saturation, value))
    return np.array(colors, dtype=np.float64).reshape(-1, 3)


def _waypoint_path(scene: Scene, index: int) -> WaypointPath:
    b, w = scene.balloons, scene.balloons.waypoints
    rng = np.random.default_rng([scene.seed, STREAM_WAYPOINTS, index])
    # Random points around the centre, sorted by angle so the loop does not cross itself.
    angles = np.sort(rng.uniform(0, 2 * np.pi, w.points))
    radii = _lerp(b.radius, rng.uniform(0.15, 1.0, w.points))
    heights = _lerp(b.height, rng.uniform(0, 1, w.points))
    points = np.stack(
        [b.center[0] + radii * np.cos(angles), heights, b.center[1] + radii * np.sin(angles)],
        axis=1,
    )
    chords = np.linalg.norm(np.roll(points, -1, axis=0) - points, axis=1)
    speed = _lerp(w.speed, rng.uniform())
    return WaypointPath(points, np.concatenate([[0.0], np.cumsum(chords) / speed]))


def balloon_positions(scene: Scene, t: float) -> np.ndarray:
    return fleet(scene).positions(t)
