"""YAML scene files → validated Scene, with overrides and errors that name file, key and line."""

from __future__ import annotations

import dataclasses
import difflib
import types
import typing
from pathlib import Path
from typing import Any

import pydantic
import yaml

from .errors import SceneError
from .resources import find_asset
from .scene import Scene

KeyPath = tuple[str | int, ...]
_ADAPTER = pydantic.TypeAdapter(Scene)


def load_scene(path: str | Path, overrides: typing.Sequence[str] = ()) -> Scene:
    """Read, override, validate and resolve a scene file."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise SceneError(f"{path}: cannot read scene file: {exc.strerror or exc}") from None
    return load_scene_text(text, overrides, str(path), path.resolve().parent, path.stem)


def load_scene_text(
    text: str,
    overrides: typing.Sequence[str] = (),
    source: str = "<scene>",
    base_dir=None,
    default_name: str | None = None,
) -> Scene:
    data, where = parse_yaml(text, source)
    if default_name is not None:
        data.setdefault("name", default_name)
    return build_scene(data, where, overrides, base_dir=Path(base_dir) if base_dir else None)


def build_scene(
    data: dict, where: dict[KeyPath, str], overrides: typing.Sequence[str], base_dir: Path | None
) -> Scene:
    for item in overrides:
        key_path, value = parse_override(item)
        set_path(data, key_path, value, item)
        where[key_path] = f"override '{item}'"
    try:
        scene = _ADAPTER.validate_python(data)
    except pydantic.ValidationError as exc:
        raise SceneError(format_errors(exc, where)) from None
    return resolve_assets(scene, where, base_dir)


# --- YAML with positions -------------------------------------------------------------------------


def parse_yaml(text: str, source: str) -> tuple[dict, dict[KeyPath, str]]:
    """Safe-load YAML into plain data, and remember the line each key path came from."""
    loader = yaml.SafeLoader(text)
    where: dict[KeyPath, str] = {}
    try:
        node = loader.get_single_node()
        data = {} if node is None else _construct(loader, node, (), where, source)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        at = f"{source}:{mark.line + 1}:{mark.column + 1}" if mark else source
        raise SceneError(f"{at}: YAML error: {exc.problem or exc.context}") from None
    except yaml.YAMLError as exc:
        raise SceneError(f"{source}: YAML error: {exc}") from None
    finally:
        loader.dispose()
    if not isinstance(data, dict):
        raise SceneError(f"{source}: a scene file is a mapping of keys, not {type(data).__name__}")
    return data, where


def _construct(loader, node, path: KeyPath, where: dict, source: str) -> Any:
    where[path] = f"{source}:{node.start_mark.line + 1}"
    if not node.tag.startswith("tag:yaml.org,2002:") or "python" in node.tag:
        raise SceneError(f"{where[path]}: tag {node.tag} is not allowed in a scene file")
    if isinstance(node, yaml.MappingNode):
        loader.flatten_mapping(node)
        out: dict = {}
        for key_node, value_node in node.value:
            key = loader.construct_object(key_node)
            if not isinstance(key, str):
                raise SceneError(f"{where[path]}: keys must be strings, not {key!r}")
            if key in out:
                line = key_node.start_mark.line + 1
                raise SceneError(f"{source}:{line}: duplicate key '{_dotted(path + (key,))}'")
            out[key] = _construct(loader, value_node, path + (key,), where, source)
        return out
    if isinstance(node, yaml.SequenceNode):
        return [_construct(loader, n, path + (i,), where, source) for i, n in enumerate(node.value)]
    return loader.construct_object(node)


# --- overrides -----------------------------------------------------------------------------------


def parse_override(item: str) -> tuple[KeyPath, Any]:
    key, sep, raw = item.partition("=")
    if not sep or not key.strip():
        raise SceneError(f"override '{item}': expected key.path=value")
    parts = tuple(p for p in key.strip().split("."))
    if any(not p for p in parts):
        raise SceneError(f"override '{item}': empty part in key path '{key}'")
    try:
        value = yaml.safe_load(raw) if raw.strip() else None
    except yaml.YAMLError as exc:
        raise SceneError(f"override '{item}': value is not valid YAML: {exc}") from None
    return parts, value


def set_path(data: dict, key_path: KeyPath, value: Any, item: str) -> None:
    node = data
    for depth, part in enumerate(key_path[:-1]):
        child = node.get(part)
        if child is None:
            child = node[part] = {}
        if not isinstance(child, dict):
            prefix = _dotted(key_path[: depth + 1])
            raise SceneError(f"override '{item}': '{prefix}' is a value, not a group of keys")
        node = child
    node[key_path[-1]] = value


# --- errors --------------------------------------------------------------------------------------


def _dotted(path: KeyPath) -> str:
    out = ""
    for part in path:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out or "(top level)"


def _origin(path: KeyPath, where: dict[KeyPath, str]) -> str:
    for cut in range(len(path), 0, -1):
        if path[:cut] in where:
            return where[path[:cut]]
    deeper = [origin for key, origin in where.items() if key[: len(path)] == path and key]
    return deeper[0] if deeper else where.get((), "<scene>")


def _clean_loc(loc: tuple) -> KeyPath:
    # pydantic adds union-branch names (e.g. 'Camera') to locations; keep only real keys.
    return tuple(p for p in loc if isinstance(p, int) or not p[:1].isupper())


def format_errors(exc: pydantic.ValidationError, where: dict[KeyPath, str]) -> str:
    lines = []
    for err in exc.errors(include_url=False):
        path = _clean_loc(err["loc"])
        origin = _origin(path, where)
        if err["type"] in ("unexpected_keyword_argument", "extra_forbidden"):
            known = _known_keys(path[:-1])
            guess = difflib.get_close_matches(str(path[-1]), known, n=1)
            hint = f" (did you mean '{guess[0]}'?)" if guess else f" (known: {', '.join(known)})"
            lines.append(f"{origin}: unknown key '{_dotted(path)}'{hint}")
            continue
        msg = err["msg"].removeprefix("Value error, ")
        shown = err.get("input")
        got = "" if isinstance(shown, dict) else f" (got {shown!r})"
        lines.append(f"{origin}: {_dotted(path)}: {msg}{got}")
    return "\n".join(dict.fromkeys(lines))


def _known_keys(path: KeyPath) -> list[str]:
    cls: Any = Scene
    for part in path:
        cls = _dataclass_in(cls)
        if cls is None or isinstance(part, int):
            return []
        cls = typing.get_type_hints(cls).get(part)
    cls = _dataclass_in(cls)
    return [f.name for f in dataclasses.fields(cls)] if cls else []


def _dataclass_in(hint: Any) -> Any:
    if dataclasses.is_dataclass(hint):
        return hint
    if typing.get_origin(hint) in (typing.Union, types.UnionType, typing.Annotated):
        for arg in typing.get_args(hint):
            found = _dataclass_in(arg)
            if found is not None:
                return found
    return None


# --- assets --------------------------------------------------------------------------------------


def resolve_assets(scene: Scene, where: dict[KeyPath, str], base_dir: Path | None) -> Scene:
    """Replace asset names by absolute paths, or fail naming the key that points nowhere."""

    def find(name: str, path: KeyPath) -> str:
        found = find_asset(name, base_dir)
        if found is None:
            raise SceneError(f"{_origin(path, where)}: {_dotted(path)}: file not found: '{name}'")
        return str(found)

    t, b = scene.terrain, scene.balloons
    terrain = dataclasses.replace(
        t,
        heightmap=find(t.heightmap, ("terrain", "heightmap")),
        textures=tuple(find(n, ("terrain", "textures", i)) for i, n in enumerate(t.textures)),
    )
    balloons = dataclasses.replace(
        b,
        basket_texture=find(b.basket_texture, ("balloons", "basket_texture")),
        envelope_textures=tuple(
            find(n, ("balloons", "envelope_textures", i)) for i, n in enumerate(b.envelope_textures)
        ),
    )
    return dataclasses.replace(scene, terrain=terrain, balloons=balloons)


def json_schema() -> dict:
    return _ADAPTER.json_schema()
