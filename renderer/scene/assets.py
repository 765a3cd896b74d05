"""The files a scene reads: every field typed `Asset` (renderer/scene/model.py), found by
walking the dataclasses, so a new texture field is resolved on load and hashed by content with no
list to keep."""

from __future__ import annotations

import dataclasses
import functools
import typing
from collections.abc import Callable
from typing import Any

from renderer.scene.model import AssetFile

KeyPath = tuple[str | int, ...]
T = typing.TypeVar("T")


def map_assets(obj: T, change: Callable[[str, KeyPath], str], path: KeyPath = ()) -> T:
    """`obj` (a scene or any part of one) with each asset value replaced by `change(value,
    key path)`; everything else as it was."""
    if not dataclasses.is_dataclass(obj) or isinstance(obj, type):
        return obj
    marked = _asset_fields(type(obj))
    changes = {}
    for f in dataclasses.fields(obj):
        value, at = getattr(obj, f.name), (*path, f.name)
        if f.name in marked:
            new = change(value, at) if isinstance(value, str) else _each(value, change, at)
        elif isinstance(value, tuple):
            new = tuple(map_assets(v, change, (*at, i)) for i, v in enumerate(value))
        else:
            new = map_assets(value, change, at)
        if new != value:
            changes[f.name] = new
    return typing.cast(T, dataclasses.replace(obj, **changes)) if changes else obj


def asset_values(obj: Any) -> list[str]:
    """Every asset value in `obj`, in field order."""
    found: list[str] = []

    def note(value: str, _: KeyPath) -> str:
        found.append(value)
        return value

    map_assets(obj, note)
    return found


def _each(
    values: tuple[str, ...], change: Callable[[str, KeyPath], str], at: KeyPath
) -> tuple[str, ...]:
    return tuple(change(v, (*at, i)) for i, v in enumerate(values))


@functools.cache
def _asset_fields(cls: type) -> frozenset[str]:
    hints = typing.get_type_hints(cls, include_extras=True)
    return frozenset(f.name for f in dataclasses.fields(cls) if _is_asset(hints[f.name]))


def _is_asset(hint: Any) -> bool:
    """An `Asset`, or a tuple of them, however it is further annotated."""
    if typing.get_origin(hint) is typing.Annotated:
        return AssetFile in hint.__metadata__ or _is_asset(typing.get_args(hint)[0])
    if typing.get_origin(hint) is tuple:
        return any(_is_asset(arg) for arg in typing.get_args(hint) if arg is not Ellipsis)
    return False
