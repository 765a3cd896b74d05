"""Validation errors in a scene file's words: each one line that starts with where the value came
from (the file's line or the override), sorted in the file's order, then the overrides'."""

from __future__ import annotations

import dataclasses
import difflib
import types
import typing
from typing import Any

from pydantic_core import ValidationError

from renderer.scene.assets import KeyPath
from renderer.scene.model import Scene
from renderer.scene.origins import FileLine, Origin, dotted, origin_of
from renderer.scene.yaml_reader import Where, shown_value

MAX_ERRORS = 10  # error lines shown; the rest are counted


def _clean_loc(loc: tuple[str | int, ...], data: Any) -> KeyPath:
    """The keys of an error's location: pydantic adds union-branch tags ('Camera', 'none',
    'tuple[...]') that are not in the data; walking the data tells them apart from keys."""
    path: list[str | int] = []
    node = data
    for part in loc:
        if isinstance(node, dict) and part in node:
            node = node[part]
        elif isinstance(node, (list, tuple)) and isinstance(part, int) and part < len(node):
            node = node[part]
        elif isinstance(node, dict) and isinstance(part, str) and part.isidentifier():
            node = None  # a key that is not there: an unknown or a missing one
        else:
            continue
        path.append(part)
    return tuple(path)


def format_errors(exc: ValidationError, where: Where, data: Any) -> str:
    errors = [(err, _clean_loc(err["loc"], data)) for err in exc.errors(include_url=False)]
    # A group that fails because an item inside it failed ("should have at least 1 item after
    # validation") only repeats the item's error.
    deeper = {p[:cut] for _, p in errors for cut in range(len(p))}
    lines: dict[str, tuple[int, int]] = {}  # each line said once, with where it sorts
    for err, path in errors:
        if path in deeper:
            continue
        origin = origin_of(path, where)
        if err["type"] in ("unexpected_keyword_argument", "extra_forbidden"):
            known = _known_keys(path[:-1])
            guess = difflib.get_close_matches(str(path[-1]), known, n=1)
            hint = f" (did you mean '{guess[0]}'?)" if guess else f" (known: {', '.join(known)})"
            line = f"{origin}: unknown key '{dotted(path)}'{hint}"
        else:
            msg = _message(err, path, errors)
            shown = err.get("input")
            got = "" if isinstance(shown, dict) else f" (got {shown_value(shown)})"
            line = f"{origin}: {dotted(path)}: {msg}{got}"
        lines.setdefault(line, _reading_order(origin))
    ordered = sorted(lines, key=lines.__getitem__)  # by the file's lines, then the overrides
    if len(ordered) > MAX_ERRORS:  # enough said: the rest only counted
        ordered = [*ordered[:MAX_ERRORS], f"… and {len(ordered) - MAX_ERRORS} more errors"]
    return "\n".join(ordered)


def _reading_order(origin: Origin) -> tuple[int, int]:
    """Where an error's origin comes in the scene: a line of the file (by number), else an
    override (after the file, in the order given: a stable sort keeps it)."""
    return (0, origin.line) if isinstance(origin, FileLine) else (1, 0)


def _message(err: Any, path: KeyPath, errors: list[tuple[Any, KeyPath]]) -> str:
    """pydantic's message in a scene file's words: YAML has lists, not tuples, and a list one
    item short is not a missing field."""
    loc = err["loc"]
    if (
        err["type"] == "missing"
        and loc
        and isinstance(loc[-1], int)
        and isinstance(err.get("input"), list)
    ):
        items = 1 + max(e["loc"][-1] for e, p in errors if p == path and e["type"] == "missing")
        return f"should have {_items(items)}, not {len(err['input'])}"
    ctx = err.get("ctx", {})
    if err["type"] in ("too_long", "too_short") and ctx.get("field_type") == "Tuple":
        most = err["type"] == "too_long"
        bound = ctx["max_length"] if most else ctx["min_length"]
        actual = ctx.get("actual_length", len(err.get("input") or ()))
        return f"should have {'at most' if most else 'at least'} {_items(bound)}, not {actual}"
    if err["type"] in ("dict_type", "dataclass_type"):
        return "should be a mapping of keys"
    msg: str = err["msg"].removeprefix("Value error, ")
    return msg.replace(" after validation", "").replace("a valid tuple", "a list")


def _items(count: int) -> str:
    return f"{count} item" if count == 1 else f"{count} items"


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


def format_problems(problems: list[tuple[KeyPath, str]], where: Where) -> str:
    """Problems found across sections (Scene.problems), each on its key's line, in the file's
    order."""
    lines = [f"{origin_of(path, where)}: {dotted(path)}: {why}" for path, why in problems]
    order = [_reading_order(origin_of(path, where)) for path, _ in problems]
    return "\n".join(line for _, line in sorted(zip(order, lines, strict=True)))
