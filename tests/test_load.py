"""Scene files: defaults, overrides, and errors that say where and what."""

from __future__ import annotations

import pytest

from renderer.errors import SceneError
from renderer.load import json_schema, load_scene, load_scene_text
from renderer.resources import DEFAULT_SCENE
from renderer.scene import Scene


def error_of(text: str, overrides=()) -> str:
    with pytest.raises(SceneError) as info:
        load_scene_text(text, overrides, source="s.yaml")
    return str(info.value)


def test_empty_scene_gets_every_default():
    scene = load_scene_text("")
    assert scene.output.width == 1280 and scene.balloons.count >= 5
    assert scene.terrain.heightmap.endswith("heightmap.png")  # resolved to the bundled asset


def test_default_scene_file_loads_with_its_fixed_keys():
    scene = load_scene(DEFAULT_SCENE)
    assert scene.name == "cappadocia"
    for value in (
        scene.seed,
        scene.output.width,
        scene.output.height,
        scene.output.fps,
        scene.output.frames,
        scene.balloons.count,
        scene.terrain.heightmap,
        scene.terrain.limits.low,
        scene.terrain.limits.high,
        scene.sun.color,
    ):
        assert value is not None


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
    assert Scene.__name__ in schema.get("title", "Scene")
