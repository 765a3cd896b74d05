"""Sampled sweeps: `variants --sample N --range …` draws a seeded Latin hypercube over the ranges;
a bad range is one line before anything renders; a sampled sweep renders and resumes as a matrix."""

from __future__ import annotations

import json
import math
from collections import Counter

import numpy as np
import pytest

from renderer.batch.jobs import SceneSource
from renderer.batch.sampling import parse_range, sample, typed
from renderer.errors import SceneError
from renderer.resources import DEFAULT_SCENE
from tests.conftest import SMALL, cappa
from tests.test_surroundings import one_line_error

SOURCE = SceneSource.from_path(DEFAULT_SCENE)


def _draw(count: int, seed: int, *texts: str) -> list[dict[str, str]]:
    return sample(typed(SOURCE, [parse_range(t) for t in texts]), count, seed)


def _strata(values: list[float], low: float, high: float, log: bool = False) -> list[int]:
    """The stratum of each value when [low, high] (or its logarithms) is cut into len(values)."""
    f = np.log if log else np.asarray
    unit = (f(np.asarray(values)) - f(low)) / (f(high) - f(low))
    return sorted(np.minimum((unit * len(values)).astype(int), len(values) - 1).tolist())


def test_each_key_draws_every_one_of_n_strata_once():
    drawn = _draw(20, 7, "sun.elevation=2:30", "framing.azimuth=0:40", "sun.distance=200:20000:log")
    elevation = [float(d["sun.elevation"]) for d in drawn]
    assert _strata(elevation, 2, 30) == list(range(20))
    assert _strata([float(d["framing.azimuth"]) for d in drawn], 0, 40) == list(range(20))
    assert _strata([float(d["sun.distance"]) for d in drawn], 200, 20000, log=True) == list(
        range(20)
    )
    # independent draws would leave strata empty: 20 uniform draws fill all 20 one time in 10^7
    assert all(2 <= e <= 30 for e in elevation)
    # the keys' orders are their own (a diagonal would tie the sun to the camera)
    assert abs(np.corrcoef(elevation, [float(d["framing.azimuth"]) for d in drawn])[0, 1]) < 0.9


def test_the_same_seed_draws_the_same_variants_and_another_seed_others():
    ranges = ("sun.elevation=2:30", "balloons.count=5:500:log", "seed=1,2,3")
    assert _draw(12, 1, *ranges) == _draw(12, 1, *ranges)
    assert _draw(12, 1, *ranges) != _draw(12, 2, *ranges)


def test_an_integer_key_draws_integers_ends_included_and_a_list_is_picked_evenly():
    drawn = _draw(30, 3, "balloons.count=1:3", "sky.haze=0.1,0.2,0.4", "seed=1:1000:log")
    counts = Counter(d["balloons.count"] for d in drawn)
    assert set(counts) == {"1", "2", "3"} and max(counts.values()) - min(counts.values()) <= 1
    hazes = Counter(d["sky.haze"] for d in drawn)
    assert set(hazes) == {"0.1", "0.2", "0.4"} and set(hazes.values()) == {10}
    seeds = [int(d["seed"]) for d in drawn]
    assert all(1 <= s <= 1000 for s in seeds)
    assert sum(s < 32 for s in seeds) >= 12  # log-uniform: half the draws below sqrt(1000)


def test_a_float_is_written_short_and_within_its_range():
    for d in _draw(200, 5, "sun.elevation=2:2.000001", "sun.azimuth=0.1234567:0.1234568"):
        assert 2 <= float(d["sun.elevation"]) <= 2.000001
        assert 0.1234567 <= float(d["sun.azimuth"]) <= 0.1234568
        assert len(d["sun.elevation"]) <= 20 and math.isfinite(float(d["sun.azimuth"]))


@pytest.mark.parametrize(
    "text, says",
    [
        ("sun.elevation=30:2", "LOW must be below HIGH"),
        ("sun.elevation=2:200", "less than or equal to 90"),
        ("balloons.count=1.5:10", "balloons.count is an integer"),
        ("balloons.count=0:10", "greater than or equal to 1"),
        ("sun.elevation=a:b", "not both numbers"),
        ("sun.elevation=0:inf", "finite"),
        ("balloons.count=0:10:log", "log range is of positive numbers"),
        ("sun.elevation=2:30:cubic", "LOW:HIGH:log"),
        ("terrain.heightmap=1:5", "terrain.heightmap"),
        ("nothing.here=1:2", "unknown key"),
        ("seed=1,1", "listed twice"),
        ("sun.elevation=5", "two values or more"),
        ("=1:2", "expected key.path"),
    ],
)
def test_a_bad_range_is_one_line_naming_it(text, says):
    with pytest.raises(SceneError) as info:
        typed(SOURCE, [parse_range(text)])
    message = str(info.value)
    assert message.startswith(f"--range {text}") and says in message and "\n" not in message


def test_a_key_ranged_twice_or_a_count_beyond_bounds_is_refused():
    with pytest.raises(SceneError, match="given twice"):
        _draw(3, 0, "seed=1:5", "seed=2:9")
    with pytest.raises(SceneError, match="--sample 0"):
        _draw(0, 0, "seed=1:5")


@pytest.mark.cli
def test_a_sampled_sweep_lists_the_same_variants_for_its_seed_and_renders_and_resumes(tmp_path):
    def listing(seed: int) -> list[dict]:
        done = cappa(
            "variants", DEFAULT_SCENE, "--sample", 20, "--range", "sun.elevation=2:30",
            "--range", "balloons.count=1:50:log", "--sample-seed", seed,
            "-o", tmp_path / "s" / "e{sun.elevation}-n{balloons.count}.mp4", "--list", "--json",
        )  # fmt: skip
        assert done.returncode == 0, done.stderr
        return json.loads(done.stdout)

    first = listing(1)
    assert len(first) == 20 and first == listing(1) and first != listing(2)
    entry = first[4]
    assert entry["output"].endswith(
        f"e{entry['values']['sun.elevation']}-n{entry['values']['balloons.count']}.mp4"
    )
    # a small sweep renders, says its drawn values in each manifest, and resumes
    out = tmp_path / "r" / "e{sun.elevation}.mp4"
    args = ["variants", DEFAULT_SCENE, *SMALL, "--frames", 2, "--sample", 2,
            "--range", "sun.elevation=3:20", "-o", out, "--json"]  # fmt: skip
    done = cappa(*args)
    assert done.returncode == 0, done.stderr
    rows = json.loads(done.stdout)["variants"]
    assert [r["status"] for r in rows] == ["ok", "ok"]
    records = list((tmp_path / "r").glob("*.mp4.json"))
    assert len(records) == 2
    for path in records:
        record = json.loads(path.read_text())
        elevation = path.name[1:].removesuffix(".mp4.json")
        assert f"sun.elevation={elevation}" in record["overrides"]
        assert record["scene"]["sun"]["elevation"] == pytest.approx(float(elevation))
    again = cappa(*args, "--resume")
    assert again.returncode == 0, again.stderr
    assert [r["status"] for r in json.loads(again.stdout)["variants"]] == ["skipped"] * 2


@pytest.mark.cli
def test_a_bad_range_refuses_the_sweep_before_anything_renders(tmp_path):
    done = cappa("variants", DEFAULT_SCENE, "--sample", 4, "--range", "sun.elevation=2:200",
                 "-o", tmp_path / "{index}.png")  # fmt: skip
    assert done.returncode == 2
    one_line_error(done, "--range sun.elevation=2:200", "90")
    assert list(tmp_path.iterdir()) == []
    alone = cappa("variants", DEFAULT_SCENE, "--sample", 4, "-o", tmp_path / "{index}.png")
    assert alone.returncode == 2
    one_line_error(alone, "--range")
