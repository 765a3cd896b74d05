"""`key.path=value` overrides from the command line: YAML-typed values set into a scene's data
before it is validated, each remembered as the origin of what it set."""

from __future__ import annotations

import typing
from typing import Any

from renderer.errors import SceneError
from renderer.scene.origins import dotted, override
from renderer.scene.yaml_reader import MAX_DEPTH, Where, forget, load_yaml


def parse_override(item: str) -> tuple[tuple[str, ...], Any]:
    key, sep, raw = item.partition("=")
    if not sep or not key.strip():
        raise SceneError(f"{override(item)}: expected key.path=value")
    parts = tuple(p for p in key.strip().split("."))
    if any(not p for p in parts):
        raise SceneError(f"{override(item)}: empty part in key path '{key}'")
    if len(parts) > MAX_DEPTH:
        raise SceneError(f"{override(item)}: key path deeper than {MAX_DEPTH}")
    value = load_yaml(raw, override(item))[0] if raw.strip() else None
    return parts, value


def set_path(data: dict[str, Any], key_path: tuple[str, ...], value: Any, item: str) -> None:
    node = data
    for depth, part in enumerate(key_path[:-1]):
        child = node.get(part)
        if child is None:
            child = node[part] = {}
        if not isinstance(child, dict):
            prefix = dotted(key_path[: depth + 1])
            raise SceneError(f"{override(item)}: '{prefix}' is a value, not a group of keys")
        node = child
    node[key_path[-1]] = value


def apply_overrides(data: dict[str, Any], where: Where, overrides: typing.Sequence[str]) -> None:
    """Set each override into `data`, in order; `where` then names it for what it set."""
    for item in overrides:
        key_path, value = parse_override(item)
        set_path(data, key_path, value, item)
        forget(where, key_path)  # the file's lines under this key no longer hold its value
        where[key_path] = override(item)
