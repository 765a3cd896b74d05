"""Sampled sweeps: `--sample N` variants drawn from `--range` keys, stratified and seeded.

`--range sun.elevation=2:30` is uniform between its ends, `balloons.count=10:1000:log` log-uniform
(counts, distances), an integer key (`seed`, `balloons.count`) draws integers, ends included, and
`--range terrain.textures=[a.png,b.png],[c.png,d.png]` picks from a list. The N draws are a Latin
hypercube: each key's range is cut into N equal strata and every stratum is drawn once, in an
order of its own per key, so N variants cover every key's range evenly (a list's choices come up
N/k times each, give or take one) where independent draws would bunch. The design is a function
of (ranges, N, seed) alone: `--list --json` gives the same N variants for the same seed.
"""

from __future__ import annotations

import dataclasses
import math
import re
from dataclasses import dataclass

import numpy as np

from renderer.batch.jobs import SceneSource
from renderer.batch.variants import scene_field, split_top_level
from renderer.errors import CappaError, SceneError

MAX_SAMPLES = 10_000  # as many as a matrix may have: each is loaded (validated) before rendering
_INTEGER = re.compile(r"[+-]?\d+")


@dataclass(frozen=True)
class Range:
    key: str
    text: str  # as given, for messages
    low: float = 0.0
    high: float = 0.0
    log: bool = False
    integer: bool = False  # the key's value is an integer: so are the draws, ends included
    choices: tuple[str, ...] = ()  # a list to pick from (then low/high are unused)
    integers: bool = False  # both ends are written as integers

    @property
    def ends(self) -> tuple[str, ...]:
        """The values every draw lies between (or is one of): each is checked as an override."""
        if self.choices:
            return self.choices
        return tuple(_number(v, self.integer) for v in (self.low, self.high))

    def value(self, u: float) -> str:
        """The draw at u in [0, 1), as the override's text."""
        if self.choices:
            return self.choices[min(int(u * len(self.choices)), len(self.choices) - 1)]
        low, high = self.low, self.high + (1 if self.integer else 0)  # integers: [low, high]
        if self.log:
            x = math.exp(math.log(low) + u * (math.log(high) - math.log(low)))
        else:
            x = low + u * (high - low)
        if self.integer:
            return str(min(int(math.floor(x)), int(self.high)))
        text = f"{x:.6g}"  # short names; a rounding past an end is the end itself
        return text if self.low <= float(text) <= self.high else repr(min(max(x, low), high))


def _number(value: float, integer: bool) -> str:
    return str(int(value)) if integer else repr(value)


def parse_range(text: str) -> Range:
    key, sep, rest = text.partition("=")
    key, rest = key.strip(), rest.strip()
    usage = f"--range {text}: expected key.path=LOW:HIGH, LOW:HIGH:log or a list v1,v2,…"
    if not sep or not key or not rest:
        raise SceneError(usage)
    if ":" not in rest or rest.startswith("["):
        choices = tuple(v.strip() for v in split_top_level(rest))
        if len(choices) < 2 or any(not c for c in choices):
            raise SceneError(f"{usage} (a list needs two values or more, none empty)")
        if len(set(choices)) != len(choices):
            raise SceneError(f"--range {text}: a value is listed twice")
        return Range(key, text, choices=choices)
    parts = [p.strip() for p in rest.split(":")]
    log = len(parts) == 3 and parts[2] == "log"
    if len(parts) not in (2, 3) or (len(parts) == 3 and not log):
        raise SceneError(usage)
    try:
        low, high = (float(p) for p in parts[:2])
    except ValueError:
        raise SceneError(f"{usage} ('{parts[0]}' and '{parts[1]}' are not both numbers)") from None
    if not (math.isfinite(low) and math.isfinite(high)):
        raise SceneError(f"--range {text}: the ends must be finite numbers")
    if not low < high:
        raise SceneError(f"--range {text}: LOW must be below HIGH")
    if log and low <= 0:
        raise SceneError(f"--range {text}: a log range is of positive numbers")
    return Range(key, text, low, high, log, integers=all(_INTEGER.fullmatch(p) for p in parts[:2]))


def typed(source: SceneSource, ranges: list[Range]) -> list[Range]:
    """The ranges with their keys' kinds (an integer key draws integers), each range's ends (or
    each of its choices) checked as a value its key takes: or one line naming the range and what
    the scene says of the value, before anything is drawn or rendered."""
    scene = source.load()
    kinds = []
    for r in ranges:
        try:
            current = scene_field(scene, r.key)
        except KeyError:
            current = None  # an optional key unset (or none at all: its ends say so below)
        integer = isinstance(current, int) and not isinstance(current, bool) and not r.choices
        if integer and not r.integers:
            raise SceneError(f"--range {r.text}: {r.key} is an integer; so must its ends be")
        kinds.append(dataclasses.replace(r, integer=integer))
    for r in kinds:
        for end in r.ends:
            try:
                source.with_overrides([f"{r.key}={end}"]).load()
            except CappaError as exc:
                raise SceneError(f"--range {r.text}: {exc}") from None
    return kinds


def sample(ranges: list[Range], count: int, seed: int) -> list[dict[str, str]]:
    """`count` variants' values, a Latin hypercube over the ranges, seeded by `seed`."""
    keys = [r.key for r in ranges]
    repeated = sorted({k for k in keys if keys.count(k) > 1})
    if repeated:
        raise SceneError(f"--range: key '{repeated[0]}' is given twice")
    if not 1 <= count <= MAX_SAMPLES:
        raise SceneError(f"--sample {count}: from 1 to {MAX_SAMPLES}")
    rng = np.random.default_rng([seed, count])
    strata = np.array([rng.permutation(count) for _ in ranges]).reshape(len(ranges), count)
    units = (strata + rng.random(strata.shape)) / count
    return [
        {r.key: r.value(float(units[d, i])) for d, r in enumerate(ranges)} for i in range(count)
    ]
