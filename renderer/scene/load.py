"""YAML scene files → validated Scene, with overrides and errors that name file, key and line.

The steps each have their module: yaml_reader (the file and its YAML, within bounds, with the
place of every key), overrides (the command line's `key.path=value`), the validator (pydantic,
from the dataclasses of model), messages (its errors in the scene's words) and asset_paths (the
files the scene names, found and checked)."""

from __future__ import annotations

import typing
from pathlib import Path
from typing import Any

from pydantic_core import ValidationError

from renderer.errors import SceneError
from renderer.scene.asset_paths import resolve_assets
from renderer.scene.messages import format_errors, format_problems
from renderer.scene.model import Scene
from renderer.scene.overrides import apply_overrides
from renderer.scene.validator import scene_validator
from renderer.scene.yaml_reader import Where, parse_yaml, read_scene_file


def load_scene(path: str | Path, overrides: typing.Sequence[str] = ()) -> Scene:
    """Read, override, validate and resolve a scene file."""
    path = Path(path)
    text = read_scene_file(path)
    return load_scene_text(text, overrides, str(path), path.resolve().parent, path.stem)


def load_scene_text(
    text: str,
    overrides: typing.Sequence[str] = (),
    source: str = "<scene>",
    base_dir: str | Path | None = None,
    default_name: str | None = None,
    command_dir: str | Path | None = None,
) -> Scene:
    """`base_dir`: where the file's relative asset paths are from (its folder); `command_dir`:
    where the overrides' are from (the folder the command was given in; default: this one)."""
    data, where = parse_yaml(text, source)
    if default_name is not None:  # the file's stem, which may hold what a name may not
        name = "".join(c if c.isprintable() else "_" for c in default_name)[:128]
        data.setdefault("name", name or "scene")
    base = Path(base_dir) if base_dir else None
    return build_scene(data, where, overrides, base, Path(command_dir) if command_dir else None)


def build_scene(
    data: dict[str, Any],
    where: Where,
    overrides: typing.Sequence[str],
    base_dir: Path | None,
    command_dir: Path | None = None,
) -> Scene:
    apply_overrides(data, where, overrides)
    try:
        scene = scene_validator().validate_python(data)
    except ValidationError as exc:
        raise SceneError(format_errors(exc, where, data)) from None
    problems = scene.problems()
    if problems:
        raise SceneError(format_problems(problems, where))
    return resolve_assets(scene, where, base_dir, command_dir)
