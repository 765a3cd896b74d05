"""Every number of the scene is bounded and finite, by the schema itself: the cases are generated
from `cappa schema`, so a field added later is covered without touching this file."""

from __future__ import annotations

import copy
import dataclasses
import math

import pytest
import yaml

from renderer.errors import SceneError
from renderer.scene import model
from renderer.scene.load import load_scene_text
from renderer.scene.model import MAX_TIME, check_time
from renderer.scene.schema import JSON_SCHEMA_DIALECT, attribute_docstrings, json_schema
from tests.conftest import cappa

SCHEMA = json_schema()
DEFS = SCHEMA["$defs"]
BOUNDS = ("minimum", "maximum", "exclusiveMinimum", "exclusiveMaximum")


def _resolve(prop: dict) -> dict:
    if "$ref" in prop:
        return DEFS[prop["$ref"].rsplit("/", 1)[1]]
    for option in prop.get("anyOf", []):
        if option.get("type") != "null":
            return _resolve(option)
    return prop


def example(prop: dict):
    """A valid value of a property: its default, else the simplest one its schema allows."""
    if prop.get("default") is not None:
        return copy.deepcopy(prop["default"])
    prop = _resolve(prop)
    kind = prop.get("type")
    if kind == "object":
        return {k: example(prop["properties"][k]) for k in prop.get("required", [])}
    if kind == "array":
        if "prefixItems" in prop:
            return [example(item) for item in prop["prefixItems"]]
        return [example(prop["items"]) for _ in range(max(1, prop.get("minItems", 1)))]
    if kind in ("number", "integer"):
        low = prop.get("minimum", prop.get("exclusiveMinimum", -math.inf))
        high = prop.get("maximum", prop.get("exclusiveMaximum", math.inf))
        return min(max(0, low + (1 if "exclusiveMinimum" in prop else 0)), high)
    return prop.get("enum", [None])[0]


def number_leaves(prop: dict, value, here=()):
    """(index path inside value, the number's schema) for every number in a field's value."""
    prop = _resolve(prop)
    kind = prop.get("type")
    if kind in ("number", "integer"):
        yield here, prop
    elif kind == "array":
        items = prop.get("prefixItems") or [prop.get("items", {})] * len(value)
        for i, (item, v) in enumerate(zip(items, value, strict=False)):
            yield from number_leaves(item, v, (*here, i))
    elif kind == "object" and isinstance(value, dict):
        for key, v in value.items():
            yield from number_leaves(prop["properties"][key], v, (*here, key))


def flow(value) -> str:
    """A value as one line of YAML (NaN and infinities as YAML writes them)."""
    if isinstance(value, float) and not math.isfinite(value):
        return ".nan" if math.isnan(value) else ("-.inf" if value < 0 else ".inf")
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(map(flow, value)) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k}: {flow(v)}" for k, v in value.items()) + "}"
    return yaml.safe_dump(value, default_flow_style=True).removesuffix("\n...\n").strip()


def override(path: str, value) -> str:
    return f"{path}={flow(value)}"


# Where the simplest value is not valid with the others' defaults: a camera at its target
# (0, 0, 0) looks nowhere.
EYE = [0.0, 60.0, 140.0]
EXAMPLES = {
    "camera.position": EYE,
    "camera.keyframes": [{"time": 0.0, "position": EYE}],
    **{f"camera.dolly.{end}": {"position": EYE} for end in ("start", "end")},
    **{f"camera.dolly.{end}.position": EYE for end in ("start", "end")},
}
# A fixed camera's other fields need its position: a camera is one kind, exactly.
NEEDS = {f"camera.{key}": (f"camera.position={EYE}",) for key in ("target", "fov")}


def example_at(path: str, prop: dict):
    return copy.deepcopy(EXAMPLES[path]) if path in EXAMPLES else example(prop)


def scene_fields(definition: dict, prefix: str = "", context: tuple[str, ...] = ()):
    """(dotted path, property, overrides its group needs) for every field, nested ones too: a
    group that is absent by default (camera) needs its required fields to be given."""
    for name, prop in definition["properties"].items():
        path, target = f"{prefix}{name}", _resolve(prop)
        if target is not prop and "properties" in target:
            needs = tuple(
                override(f"{path}.{key}", example_at(f"{path}.{key}", target["properties"][key]))
                for key in target.get("required", [])
            )
            yield from scene_fields(target, f"{path}.", context + needs)
        else:
            yield path, prop, context + NEEDS.get(path, ())


def _set(value, index, leaf):
    if not index:
        return leaf
    value = copy.deepcopy(value)
    node = value
    for part in index[:-1]:
        node = node[part]
    node[index[-1]] = leaf
    return value


NUMBER_CASES = [
    (path, index, prop, example_at(path, prop), context)
    for path, prop, context in scene_fields(SCHEMA)
    for index, _ in number_leaves(prop, example_at(path, prop))
]


def test_the_cases_cover_the_fields_that_were_unbounded():
    covered = {case[0] for case in NUMBER_CASES}
    for path in ("sun.azimuth", "camera.position", "camera.target", "balloons.center",
                 "sun.distance", "balloons.light.offset", "balloons.physics.start",
                 "balloons.physics.burner", "output.start", "balloons.light.colors"):  # fmt: skip
        assert path in covered, path
    assert len(NUMBER_CASES) > 80


def _id(case) -> str:
    return str(case)[:40]


@pytest.mark.parametrize("path, index, prop, value, context", NUMBER_CASES, ids=_id)
def test_every_number_refuses_nan_inf_and_huge_naming_the_override(
    path, index, prop, value, context
):
    leaf = _resolve(prop) if not index else None
    for bad in (math.nan, math.inf, -math.inf, 1e300, -1e300):
        item = override(path, _set(value, index, bad))
        with pytest.raises(SceneError) as info:
            load_scene_text("", [*context, item])
        message = str(info.value)
        assert message.startswith(f"override '{item[:77]}") and path in message, message
        assert "\n" not in message, message
    assert leaf is None or leaf.get("type") in ("number", "integer")


@pytest.mark.parametrize("path, index, prop, value, context", NUMBER_CASES, ids=_id)
def test_every_number_has_both_bounds_and_its_example_is_valid(path, index, prop, value, context):
    leaf = dict(number_leaves(prop, value))[index]
    if "enum" in leaf:
        return
    assert any(k in leaf for k in ("minimum", "exclusiveMinimum")), (path, index)
    assert any(k in leaf for k in ("maximum", "exclusiveMaximum")), (path, index)
    load_scene_text("", [*context, override(path, value)])  # the generator builds valid values


def test_every_field_has_a_one_line_description_with_its_range():
    assert SCHEMA["$schema"] == JSON_SCHEMA_DIALECT and SCHEMA["description"]
    for name, definition in [("Scene", SCHEMA), *DEFS.items()]:
        assert definition.get("description"), name
        for key, prop in definition["properties"].items():
            text = prop.get("description", "")
            assert text and "\n" not in text and len(text) < 160, (name, key, text)
            if any(k in prop for k in BOUNDS):
                assert "Range: " in text, (name, key, text)


def test_the_descriptions_are_the_docstrings_pydantic_itself_would_read():
    """schema.py reads the attribute docstrings itself (pydantic's option re-parses model.py for
    each class at every start); it must find what pydantic's own extractor finds, per class."""
    from pydantic._internal._docs_extraction import extract_docstrings_from_cls

    ours = attribute_docstrings()
    classes = [v for v in vars(model).values() if getattr(v, "__module__", "") == model.__name__]
    classes = [c for c in classes if dataclasses.is_dataclass(c)]
    assert len(classes) >= 10 and set(ours) == {c.__name__ for c in classes}
    for cls in classes:
        assert ours[cls.__name__] == extract_docstrings_from_cls(cls, use_inspect=True), cls
    assert DEFS["Output"]["properties"]["fps"]["description"].startswith(ours["Output"]["fps"])


@pytest.mark.parametrize("t", [math.nan, math.inf, -math.inf, -0.5, 1e300, MAX_TIME * 1.0001])
def test_a_time_outside_the_scene_is_refused(t):
    with pytest.raises(SceneError, match="scene time must be from 0"):
        check_time(t, "--time")
    assert check_time(MAX_TIME, "--time") == MAX_TIME


@pytest.mark.cli
@pytest.mark.parametrize(
    "args",
    [
        ["--time", "nan"],
        ["--time", "inf"],
        ["--time", "1e300"],
        ["--time", "-1"],
        ["--frame", "100000000"],
        ["--frame", str(int(MAX_TIME) + 1)],  # a frame number, but past the scene's end at 1 fps
        ["--frame", "-1"],
    ],
)
def test_state_at_a_bad_time_exits_2_with_one_line(args):
    result = cappa("state", "scenes/cappadocia.yaml", *args, "output.fps=1", timeout=60)
    assert result.returncode == 2, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and args[0] in lines[0] and not result.stdout, result.stderr
