"""Scene files: defaults, overrides, and errors that say where and what."""

from __future__ import annotations

import dataclasses
import functools
import os
import pickle
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from pydantic_core import SchemaValidator

from renderer.errors import SceneError
from renderer.resources import DEFAULT_SCENE, cache_path
from renderer.scene import validator
from renderer.scene.load import load_scene, load_scene_text
from renderer.scene.model import Balloons, Scene
from renderer.scene.schema import json_schema
from renderer.scene.yaml_reader import MAX_SCENE_BYTES


def error_of(text: str, overrides=()) -> str:
    with pytest.raises(SceneError) as info:
        load_scene_text(text, overrides, source="s.yaml")
    return str(info.value)


def test_empty_scene_gets_every_default():
    scene = load_scene_text("")
    assert scene.output.width == 1280 and scene.balloons.count >= 5
    assert scene.terrain.heightmap.endswith("heightmap.png")  # resolved to the bundled asset


def test_default_scene_file_loads_with_its_fixed_keys():
    """The values the file writes, not the defaults: each key read from where the file puts it."""
    written = yaml.safe_load(DEFAULT_SCENE.read_text())
    scene = load_scene(DEFAULT_SCENE)
    for path in (
        "name",
        "seed",
        "output.width",
        "output.height",
        "output.fps",
        "output.frames",
        "balloons.count",
        "terrain.limits.low",
        "terrain.limits.high",
        "sun.color",
    ):
        keys = path.split(".")
        value = functools.reduce(getattr, keys, scene)
        expected = functools.reduce(dict.__getitem__, keys, written)
        assert value == (tuple(expected) if isinstance(expected, list) else expected), path
    heightmap = Path(scene.terrain.heightmap)  # resolved beside the scene file
    assert heightmap.is_file() and heightmap.name == written["terrain"]["heightmap"]


def test_overrides_are_yaml_typed_and_applied_before_validation():
    scene = load_scene_text("seed: 1", ["balloons.count=12", "sun.color=[1,0.6,0.3]", "seed=7"])
    assert scene.balloons.count == 12 and scene.sun.color == (1.0, 0.6, 0.3) and scene.seed == 7


def test_scene_is_frozen_and_hashable():
    scene = load_scene_text("")
    with pytest.raises(AttributeError):
        scene.seed = 3  # type: ignore[misc]
    assert hash(scene) == hash(load_scene_text(""))


def test_bad_value_names_file_line_key_and_value():
    message = error_of("seed: 1\nballoons:\n  count: -4\n")
    assert "s.yaml:3" in message and "balloons.count" in message and "-4" in message


def test_unknown_key_suggests_the_right_one():
    message = error_of("balloons:\n  cont: 5\n")
    assert (
        "s.yaml:2" in message and "balloons.cont" in message and "did you mean 'count'" in message
    )


def test_yaml_syntax_error_gives_line_and_column():
    message = error_of("seed: 1\noutput:\n  width: 3\n   height: 4\n")
    assert message.startswith("s.yaml:4:") and "YAML error" in message


def test_object_constructing_tags_are_refused():
    assert "not allowed" in error_of("seed: !!python/object/apply:os.system [ls]\n")
    assert "not allowed" in error_of("x: !!python/name:os.system\n")


@pytest.mark.parametrize(
    "override, key",
    [
        ("output.width=100000", "output.width"),
        ("output.frames=100000000", "output.frames"),
        ("balloons.count=5000000", "balloons.count"),
    ],
)
def test_absurd_sizes_are_refused(override, key):
    message = error_of("", [override])
    assert key in message and override in message


def test_pixel_budget_is_checked_as_a_whole():
    assert load_scene_text("", ["output.width=16000", "output.height=200"]).output.width == 16000
    message = error_of("output:\n  width: 8000\n  height: 8000\n")
    assert "s.yaml:2" in message and "more than 8K" in message


def test_limits_must_be_ordered():
    message = error_of("terrain:\n  limits: {low: 0.5, high: 0.2}\n")
    assert "s.yaml:2" in message and "limits.low" in message


def test_missing_asset_names_the_key():
    message = error_of("terrain:\n  heightmap: nowhere.png\n")
    assert "s.yaml:2" in message and "terrain.heightmap" in message and "nowhere.png" in message


def test_bad_override_syntax():
    assert "key.path=value" in error_of("", ["balloons.count"])
    assert "is a value" in error_of("seed: 1", ["seed.x=1"])
    assert "override 'output.x.y=1'" in error_of("", ["output.x.y=1"])


def test_json_schema_lists_the_fixed_keys():
    schema = json_schema()
    assert "seed" in schema["properties"] and "balloons" in schema["properties"]
    assert schema["title"] == Scene.__name__
    # Every field of the scene, and of a nested part, is a property (editors complete them all).
    assert set(schema["properties"]) == {f.name for f in dataclasses.fields(Scene)}
    balloons = schema["$defs"][schema["properties"]["balloons"]["$ref"].rsplit("/", 1)[1]]
    assert set(balloons["properties"]) == {f.name for f in dataclasses.fields(Balloons)}


# --- the validator, kept between runs ------------------------------------------------------------


@pytest.mark.cli
def test_the_validator_is_kept_between_runs_and_the_next_start_skips_pydantic(tmp_path):
    """The first process builds the validator with pydantic and keeps it; the next one reads it
    back and validates (and refuses) without importing pydantic's schema machinery."""
    probe = (
        "import sys\n"
        "from renderer.errors import SceneError\n"
        "from renderer.scene.load import load_scene_text\n"
        "print(load_scene_text('seed: 7').seed)\n"
        "try:\n    load_scene_text('seed: -1')\nexcept SceneError as e:\n    print(e)\n"
        "print('pydantic._internal._generate_schema' in sys.modules)\n"
    )
    env = {**os.environ, "CAPPA_CACHE": str(tmp_path)}
    runs = [
        subprocess.run(
            [sys.executable, "-c", probe], capture_output=True, text=True, env=env, check=True
        ).stdout.splitlines()
        for _ in range(2)
    ]
    assert [r[:2] for r in runs] == [runs[0][:2]] * 2 and runs[0][0] == "7"
    assert "greater than or equal to 0" in runs[0][1]
    assert [r[2] for r in runs] == ["True", "False"]
    assert len(list((tmp_path / "validators").glob("*.pickle"))) == 1


def test_a_kept_validator_refuses_what_a_fresh_one_refuses_in_the_same_words():
    import pydantic

    fresh = pydantic.TypeAdapter(Scene).validator
    kept = validator._read(pickle.dumps(fresh))
    bad = {"seed": -1, "output": {"width": 1e9, "fxaa": "x"}, "balloons": {"size": [3, 2]}}
    errors = []
    for v in (fresh, kept):
        with pytest.raises(pydantic.ValidationError) as info:
            v.validate_python(bad)
        errors.append((str(info.value), info.value.errors(include_context=False)))
    assert errors[0] == errors[1] and len(errors[0][1]) == 4
    assert kept.validate_python({"seed": 3}) == fresh.validate_python({"seed": 3})


def test_a_planted_or_damaged_validator_is_never_run_and_is_rebuilt(tmp_path, monkeypatch):
    class Planted:
        def __reduce__(self):
            return (os.system, (f"touch {tmp_path / 'ran'}",))

    with pytest.raises(pickle.UnpicklingError, match="posix.system"):
        validator._read(pickle.dumps(Planted()))
    monkeypatch.setenv("CAPPA_CACHE", str(tmp_path))
    path = cache_path("validators", validator._key(), ".pickle")
    for planted in (pickle.dumps(Planted()), b"not a pickle", pickle.dumps({"seed": 1})):
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(planted)
        validator.scene_validator.cache_clear()
        assert validator.scene_validator().validate_python({"seed": 5}).seed == 5
        assert isinstance(validator._read(path.read_bytes()), SchemaValidator)  # mended
    assert not (tmp_path / "ran").exists()


def test_a_validator_that_cannot_be_kept_is_still_used(tmp_path, monkeypatch):
    """No folder to keep it in (no $HOME) or a model that does not pickle: validated all alike."""

    def no_home():
        raise RuntimeError("Could not determine home directory.")

    def unpicklable(*args, **kwargs):
        raise pickle.PicklingError("Can't pickle <lambda>")

    for patch in ((Path, "home", no_home), (validator.pickle, "dumps", unpicklable)):
        with monkeypatch.context() as m:
            m.delenv("XDG_CACHE_HOME", raising=False)
            m.setenv("CAPPA_CACHE", "" if patch[1] == "home" else str(tmp_path))
            m.setattr(*patch)
            validator.scene_validator.cache_clear()
            assert load_scene_text("seed: 4").seed == 4
            assert "greater than or equal to 0" in error_of("seed: -4")
    assert not list(tmp_path.rglob("*.pickle"))
    validator.scene_validator.cache_clear()


# --- untrusted scene files: bounded by construction ----------------------------------------------


def file_error(tmp_path, data: bytes, name="s.yaml") -> str:
    path = tmp_path / name
    path.write_bytes(data)
    with pytest.raises(SceneError) as info:
        load_scene(path)
    message = str(info.value)
    assert "\n" not in message and message.startswith(str(path)), message
    return message


def test_a_file_over_the_size_limit_is_refused_unread(tmp_path):
    huge = b"balloons:\n  light:\n    colors:\n" + b"      - [1, 0.5, 0.2]\n" * 2_500_000  # 50 MB
    assert "larger than 1024 KiB" in file_error(tmp_path, huge)
    (tmp_path / "near.yaml").write_bytes(b"# " + b"x" * (MAX_SCENE_BYTES - 20) + b"\nseed: 3\n")
    assert load_scene(tmp_path / "near.yaml").seed == 3  # just under the limit: parsed
    with pytest.raises(SceneError, match="larger than"):
        load_scene_text("x" * (MAX_SCENE_BYTES + 1))  # text handed over directly: the same limit


@pytest.mark.parametrize("special", ["/dev/zero", "/dev/urandom", "fifo", "folder"])
def test_what_is_not_a_regular_file_is_refused_without_reading_or_hanging(tmp_path, special):
    if special == "fifo":
        special = tmp_path / "scene.fifo"
        os.mkfifo(special)  # nobody writes: an open() without O_NONBLOCK would wait for ever
    elif special == "folder":
        special = tmp_path
    with pytest.raises(SceneError, match="not a regular file"):
        load_scene(special)


@pytest.mark.parametrize(
    "data, says",
    [
        ("name: café\n".encode("latin-1"), "s.yaml:1: not UTF-8 text (byte 0xe9"),
        ("seed: 1\nname: ü\n".encode("utf-16"), "UTF-16 text"),
        ("seed: 1\n".encode("utf-32"), "UTF-32 text"),
        (bytes(range(256)) * 4, "not UTF-8 text"),
        (b"seed: 1\nname: a\x00b\n", "s.yaml:2: character U+0000"),
        (b"seed: 1\n\x1b[31m: 2\n", "s.yaml:2: character U+001B"),
        ("seed: 1\nname: \ud800\n".encode("utf-8", "surrogatepass"), "s.yaml:2: not UTF-8"),
    ],
    ids=["latin-1", "utf-16", "utf-32", "bytes", "nul", "escape", "surrogate"],
)
def test_text_that_is_not_utf8_yaml_is_one_line_with_its_line(tmp_path, data, says):
    assert says in file_error(tmp_path, data)


def test_a_utf8_bom_is_fine(tmp_path):
    (tmp_path / "bom.yaml").write_bytes("\ufeffseed: 4\n".encode())
    assert load_scene(tmp_path / "bom.yaml").seed == 4


def _alias_bomb(levels: int, fan: int) -> str:
    lines = ["a0: &a0 [1, 1, 1]"]
    for i in range(1, levels):
        lines.append(f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * fan) + "]")
    return "\n".join(lines) + "\n"


@pytest.mark.slow
@pytest.mark.parametrize(
    "text, says",
    [
        (_alias_bomb(12, 10), "more than 100000 nodes"),  # 10^12 nodes if expanded
        ("x: " + "[" * 20_000 + "]" * 20_000, "nest"),  # was RecursionError (libyaml stops at 1000)
        ("x: " + "{a: " * 5_000 + "1" + "}" * 5_000, "nested deeper than 32"),
        ("- " * 3_000 + "1", "nested deeper than 32"),
        ("a: &x [1, *x]\n", "an alias that contains itself"),
        ("a: &x {b: {c: *x}}\n", "an alias that contains itself"),
        ("balloons: &x\n  <<: *x\n", "an alias that contains itself"),
        ("seed: " + "9" * 5000 + "\n", "s.yaml:1: seed: a number of 5000 digits is longer than"),
        ("seed: 0x" + "f" * 5000 + "\n", "(got an integer of 20000 bits)"),
        ("".join(f"k{i}: 1\n" for i in range(60_000)), "more than 100000 nodes"),
        ("? [a, b]\n: 1\n", "keys must be strings"),
        ("seed: 1\nseed: 2\n", "s.yaml:2: duplicate key 'seed'"),
        ("balloons: {count: 2, <<: 3}\n", "'<<' merges mappings only"),
    ],
    ids=[
        "alias-bomb",
        "deep-lists",
        "deep-maps",
        "deep-block",
        "recursive",
        "recursive-deep",
        "recursive-merge",
        "huge-int",
        "huge-hex-int",
        "many-keys",
        "complex-key",
        "duplicate",
        "merge-scalar",
    ],  # fmt: skip
)
def test_yaml_bombs_and_malformed_trees_are_one_line_fast(text, says):
    message = error_of(text)
    assert says in message and "\n" not in message and message.startswith("s.yaml"), message


def test_merge_keys_give_way_to_explicit_keys_and_earlier_merges_win():
    text = (
        "sun: &warm {intensity: 3, azimuth: 10}\n"
        "sky:\n  <<: [{haze: 0.1, exposure: 2}, {haze: 0.3, exposure: 4, ambient_intensity: 1}]\n"
        "  exposure: 3\n"
        "balloons:\n  <<: {count: 3, stretch: 0.5}\n  count: 5\n"
    )
    scene = load_scene_text(text)
    assert (scene.sky.haze, scene.sky.exposure, scene.sky.ambient_intensity) == (0.1, 3, 1)
    assert (scene.balloons.count, scene.balloons.stretch) == (5, 0.5)
    # a bad merged value is reported at the line it is written on
    assert error_of("a: &b {count: -1}\nballoons:\n  <<: *b\n").startswith("s.yaml:1:")


@pytest.mark.parametrize(
    "text, item, blamed",
    [
        ("sun:\n  color: [1, 0.5, 0.3]\n", "sun.color=[1, 2, 0]", "sun.color[1]"),
        ("balloons: {count: 3}\n", "balloons={count: -3}", "balloons.count"),
        ("terrain: {limits: {low: 0.1, high: 0.2}}\n", "terrain.limits.low=0.5", "limits"),
        ("seed: 1\n", "output.fps=.nan", "output.fps"),
        # a group the override makes, missing what the file never had: the override's fault
        ("seed: 1\n", "camera.fov=60", "camera: a camera is one of"),
        ("seed: 1\nsun: {elevation: 9}\n", "camera.target=[0, 1, 0]", "none of them given"),
    ],
)
def test_an_error_in_an_override_is_blamed_on_the_override(text, item, blamed):
    message = error_of(text, [item])
    assert message.startswith(f"override '{item}'") and blamed in message, message


@pytest.mark.parametrize(
    "item, says",
    [
        ("balloons.count=[&a [1, 1], *a", "YAML error"),
        ("x=" + "[" * 100 + "]" * 100, "nested deeper than 32"),
        ("seed=" + "1" * 5000, "a number of 5000 digits is longer than any value"),
        ("name=a\x00b", "character U+0000"),
        ('name="a\\0b"', "control character U+0000"),
        ("name=", "name"),
        ("." * 40 + "=1", "empty part"),
        ("sun.a\nb=1", "unknown key 'sun.a\\nb'"),
    ],
)
def test_bad_overrides_are_one_short_line(item, says):
    message = error_of("", [item])
    assert says in message and "\n" not in message and len(message) < 300, message


@pytest.mark.parametrize(
    "text, says",
    [  # pydantic's lax mode took each of these for the number or switch it resembles
        ("seed: true\n", "seed: Input should be a valid integer (got true)"),
        ('balloons: {count: "3"}\n', "balloons.count: Input should be a valid integer (got '3')"),
        ("output: {frames: 30.0}\n", "output.frames: Input should be a valid integer (got 30.0)"),
        ('output: {fps: "30"}\n', "output.fps: Input should be a valid number (got '30')"),
        ("balloons: {height: [20, true]}\n", "balloons.height[1]: Input should be a valid number"),
        ("output: {fxaa: 1}\n", "output.fxaa: Input should be a valid boolean (got 1)"),
        ('output: {fxaa: "yes"}\n', "output.fxaa: Input should be a valid boolean (got 'yes')"),
        ("output: {samples: true}\n", "output.samples: Input should be a whole number (got tr"),
        ("output: {samples: 4.0}\n", "output.samples: Input should be a whole number (got 4.0)"),
        ("name: !!binary aGk=\n", "name: Input should be a valid string (got b'hi')"),
    ],
)
def test_a_value_of_another_type_is_named_not_converted(text, says):
    message = error_of(text)
    assert message.startswith("s.yaml:1: ") and says in message, message


def test_numbers_are_read_as_yaml_1_2_and_json_write_them():
    """PyYAML reads YAML 1.1, where 1e3 and 2e-3 are text: they are numbers here, as JSON (and
    Python's json.dumps, which writes 0.00001 as 1e-05) and editors following the schema say."""
    for text in ("2e-3", "2E-3", "+2e-3", ".2e-2", "0.2e-2", "2.0e-3", "20e-4", "2.e-3"):
        assert load_scene_text(f"sky: {{haze: {text}}}").sky.haze == pytest.approx(0.002), text
    assert load_scene_text('{"sky": {"haze": 1e-05}}').sky.haze == pytest.approx(1e-5)
    assert load_scene_text("", ["sky.haze=5e-3"]).sky.haze == pytest.approx(0.005)
    assert "sky.haze: Input should be less than or equal to 1 (got 1000.0)" in error_of(
        "sky: {haze: 1e3}"
    )
    assert load_scene_text("name: 1e3x").name == "1e3x"  # text stays text
    # YAML 1.1's integers are not 1.2's: 017 was octal, 1:30 sexagesimal, 1_0 ten; 0o17 was text
    for text, value in (("017", 17), ("0o17", 15), ("0x1F", 31), ("+12", 12), ("007", 7)):
        assert load_scene_text(f"seed: {text}").seed == value, text
        assert load_scene_text("", [f"seed={text}"]).seed == value, text
    for text in ("1:30", "1_0", "0b101", "-0x1F", "1_0.5", "1:30.5"):
        assert f"(got '{text}')" in error_of(f"seed: {text}"), text
        assert load_scene_text(f"name: {text}").name == text  # and a name takes it as text


def test_a_date_is_text_not_a_datetime():
    assert load_scene_text("name: 2024-06-01").name == "2024-06-01"
    assert "(got '2024-13-45')" in error_of("output: {fps: 2024-13-45}")


def test_errors_are_listed_in_the_files_order_then_the_overrides():
    text = "sky: {haze: 5}\noutput: {fps: 0}\nsun: {elevation: 500}\n"
    lines = error_of(text, ["seed=-1"]).splitlines()
    assert [line.split(":")[1] for line in lines[:3]] == ["1", "2", "3"], lines
    assert lines[3].startswith("override 'seed=-1'")


def test_values_of_their_own_type_still_load():
    text = "output: {fps: 24, fxaa: yes, samples: 4}\nballoons: {height: [20, 30]}"
    scene = load_scene_text(text)
    assert (scene.output.fps, scene.output.fxaa, scene.output.samples) == (24.0, True, 4)
    assert isinstance(scene.output.fps, float) and scene.balloons.height == (20.0, 30.0)


@pytest.mark.parametrize(
    "text, says",
    [
        ("terrain: {textures: [a.png]}\n", "terrain.textures: should have 2 items, not 1"),
        ("terrain: {textures: []}\n", "terrain.textures: should have 2 items, not 0"),
        ("sky: {zenith: [0.1, 0.2]}\n", "sky.zenith: should have 3 items, not 2"),
        ("balloons: {height: [1, 2, 3]}\n", "balloons.height: should have at most 2 items, no"),
        ("balloons: {light: {colors: []}}\n", "colors: should have at least 1 item, not 0"),
        ("sky: {zenith: [true, 0, 0]}\n", "sky.zenith[0]: Input should be a valid number (got tr"),
        ("output: 3\n", "output: should be a mapping of keys (got 3)"),
        ("output: {fps: null}\n", "output.fps: Input should be a valid number (got null)"),
        ("balloons: {height: 20}\n", "balloons.height: Input should be a list (got 20)"),
    ],
)
def test_a_list_of_the_wrong_length_says_how_long_it_should_be(text, says):
    message = error_of(text)
    assert message.startswith("s.yaml:1: ") and says in message and "\n" not in message, message


def test_a_file_name_that_is_no_name_still_gives_a_scene_name(tmp_path):
    path = tmp_path / ("a\tb\x1b" + "x" * 200 + ".yaml")
    path.write_text("seed: 2\n")
    name = load_scene(path).name
    assert name.startswith("a_b_x") and len(name) == 128


def test_a_group_the_file_made_is_blamed_on_the_file_even_under_an_override():
    """The file's dolly lacks its start: an override of its end does not make that its fault."""
    text = "seed: 1\ncamera:\n  dolly:\n    end: {position: [0, 9, 9]}\n"
    message = error_of(text, ["camera.dolly.end.fov=60"])
    assert message.startswith("s.yaml:4: camera.dolly.start: Field required"), message
