"""Burners that fire: each balloon's light rises for a burst and falls back to a pilot glow.

The schedule is a pure function of (seed, balloon, t) and costs the same at any t: time is cut
into each balloon's own slots (its seeded period and phase), and each slot holds one burst, at a
place and of a length drawn from a counter-based hash of (seed, balloon, slot) rather than from a
generator walked from t = 0. A physics balloon fires when its scripted burner events say, the
same events that lift it. The assignment's seeded colour and intensity stay each light's base;
the bursts scale it between `pilot` and `strength`.
"""

from __future__ import annotations

import numpy as np

from renderer.frame.motion import fleet
from renderer.scene.model import Bursts, Scene

RISE_S = 0.3  # seconds a burst takes to flare up (at most a third of the burst)
FADE_S = 0.8  # seconds it takes to die down (at most half of it)
LONGEST = 0.7  # a burst's most, as a fraction of its balloon's period: bursts never overlap
STREAM_BURSTS = 6  # the hash's stream, beside motion.py's STREAM_*


def light_intensity(scene: Scene, t: float) -> np.ndarray:
    """(n,) each burner's intensity at t: its base, scaled by the bursts (steady if off)."""
    base = fleet(scene).light_intensity
    bursts = scene.balloons.light.bursts
    if not bursts.enabled:
        return base
    return np.asarray(base * burst_scale(bursts, burst_levels(scene, t)))


def burst_scale(bursts: Bursts, level: np.ndarray | float) -> np.ndarray | float:
    """What a burner's base intensity is multiplied by at a burst level (0: pilot, 1: height)."""
    return bursts.pilot + (bursts.strength - bursts.pilot) * level


def burst_levels(scene: Scene, t: float) -> np.ndarray:
    """(n,) how far each burner is into a burst at t: 0 at the pilot glow, 1 at its height."""
    f, b = fleet(scene), scene.balloons
    n = b.count
    if not b.light.bursts.enabled:
        return np.zeros(n)
    period, phase = f.burst_period, f.burst_phase
    slot = np.floor((t - phase) / period)
    u = _uniform(scene.seed, np.arange(n), slot, 2)
    low, high = b.light.bursts.length
    length = np.minimum(low + (high - low) * u[1], LONGEST * period)
    start = phase + slot * period + u[0] * (period - length)
    levels = _ramp(t, start, length)
    for i in range(min(b.physics.count, n)):  # flown by physics: its own burner events
        events = b.physics.burner
        levels[i] = max((_ramp(t, e.at, e.duration) for e in events), default=0.0)
    return levels


def _ramp(t: float, start: np.ndarray | float, length: np.ndarray | float) -> np.ndarray:
    """A burst of `length` from `start`: up over RISE_S, held, down over FADE_S, smoothly."""
    start, length = np.asarray(start, np.float64), np.asarray(length, np.float64)
    rise = np.minimum(RISE_S, length / 3)
    fade = np.minimum(FADE_S, length / 2)
    up = _smoothstep((t - start) / rise)
    down = _smoothstep((start + length - t) / fade)
    return np.asarray(np.minimum(up, down))


def _smoothstep(x: np.ndarray) -> np.ndarray:
    x = np.clip(x, 0.0, 1.0)
    return np.asarray(x * x * (3 - 2 * x))


def _uniform(seed: int, balloon: np.ndarray, slot: np.ndarray, count: int) -> np.ndarray:
    """(count, n) uniform draws in [0, 1) for each (balloon, slot): splitmix64 of the key."""
    key = (
        np.full(balloon.shape, seed, dtype=np.uint64) * np.uint64(0x9E3779B97F4A7C15)
        ^ balloon.astype(np.uint64) * np.uint64(0xBF58476D1CE4E5B9)
        ^ slot.astype(np.int64).view(np.uint64) * np.uint64(0x94D049BB133111EB)
        ^ np.uint64(STREAM_BURSTS)
    )
    draws = []
    for j in range(count):
        x = key + np.uint64(((j + 1) * 0x9E3779B97F4A7C15) & 0xFFFFFFFFFFFFFFFF)
        x = (x ^ (x >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
        x = (x ^ (x >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
        x = x ^ (x >> np.uint64(31))
        draws.append((x >> np.uint64(11)).astype(np.float64) / float(1 << 53))
    return np.array(draws)
