"""Sweeps: `--matrix key=v1,v2,…` axes → the cartesian product of scenes, each named by a template.

`-o 'out/sweep/seed{seed}-n{balloons.count}.mp4'`: a placeholder is a matrix key or any field of the
resolved scene (dotted), or `index` (1-based); `{seed:04d}` takes a format spec. Every variant's
scene is loaded (so validated) when the sweep is planned, before anything renders.
"""

from __future__ import annotations

import itertools
import re
from dataclasses import dataclass
from typing import Any

import yaml

from .errors import CappaError, SceneError
from .jobs import SceneSource
from .scene import Scene

_PLACEHOLDER = re.compile(r"\{\{|\}\}|\{([^{}:]*)(?::([^{}]*))?\}")
_UNSAFE = re.compile(r"[^A-Za-z0-9._+=-]+")


@dataclass(frozen=True)
class Axis:
    key: str
    values: tuple[str, ...]  # as typed; each becomes the override `key=value`


@dataclass(frozen=True)
class Variant:
    index: int  # 1-based
    values: dict[str, str]
    source: SceneSource
    output: str

    @property
    def label(self) -> str:
        return _label(self.values) or f"variant {self.index}"

    @property
    def overrides(self) -> tuple[str, ...]:
        return _overrides(self.values)


def _overrides(values: dict[str, str]) -> tuple[str, ...]:
    return tuple(f"{k}={v}" for k, v in values.items())


def _label(values: dict[str, str]) -> str:
    return " ".join(f"{k}={v}" for k, v in values.items())


def parse_axis(text: str) -> Axis:
    key, sep, rest = text.partition("=")
    key = key.strip()
    if not sep or not key or not rest.strip():
        raise SceneError(f"--matrix {text}: expected key.path=v1,v2,… (e.g. seed=1,2,3)")
    values = tuple(v.strip() for v in _split_top_level(rest))
    if any(not v for v in values):
        raise SceneError(f"--matrix {text}: empty value in the list")
    if len(set(values)) != len(values):
        raise SceneError(f"--matrix {text}: a value is listed twice")
    return Axis(key, values)


def _split_top_level(text: str) -> list[str]:
    """Split on commas outside brackets and quotes, so `sun.color=[1,0.5,0],[1,1,1]` is two."""
    parts, depth, quote, current = [], 0, "", ""
    for ch in text:
        if quote:
            quote = "" if ch == quote else quote
        elif ch in "'\"":
            quote = ch
        elif ch in "[{":
            depth += 1
        elif ch in "]}":
            depth -= 1
        elif ch == "," and depth == 0:
            parts.append(current)
            current = ""
            continue
        current += ch
    parts.append(current)
    return parts


def plan(source: SceneSource, axes: list[Axis], template: str) -> list[Variant]:
    keys = [a.key for a in axes]
    repeated = {k for k in keys if keys.count(k) > 1}
    if repeated:
        raise SceneError(f"--matrix: key '{sorted(repeated)[0]}' is given twice")
    variants = []
    for index, combo in enumerate(itertools.product(*(a.values for a in axes)), start=1):
        values = dict(zip(keys, combo, strict=True))
        variant_source = source.with_overrides(_overrides(values))
        try:
            scene = variant_source.load()
        except CappaError as exc:
            raise SceneError(f"variant {index} ({_label(values)}): {exc}") from None
        output = format_template(template, values, scene, index)
        variants.append(Variant(index, values, variant_source, output))
    seen: dict[str, Variant] = {}
    for v in variants:
        if v.output in seen:
            other = seen[v.output]
            unused = [k for k in keys if "{" + k not in template] or ["index"]
            raise SceneError(
                f"-o {template}: variants {other.index} and {v.index} would both write "
                f"{v.output}; put {', '.join('{' + k + '}' for k in unused)} in the template"
            )
        seen[v.output] = v
    return variants


def format_template(template: str, values: dict[str, str], scene: Scene, index: int) -> str:
    def replace(match: re.Match) -> str:
        whole = match.group(0)
        if whole in ("{{", "}}"):
            return whole[0]
        name, spec = match.group(1).strip(), match.group(2)
        value = _lookup(name, values, scene, index, template)
        text = format(value, spec) if spec else _plain(value)
        return _UNSAFE.sub("_", text)

    return _PLACEHOLDER.sub(replace, template)


def _lookup(name: str, values: dict[str, str], scene: Scene, index: int, template: str) -> Any:
    if name == "index":
        return index
    if name in values:
        return yaml.safe_load(values[name])
    node: Any = scene
    for part in name.split("."):
        if part.isdigit() and isinstance(node, (tuple, list)) and int(part) < len(node):
            node = node[int(part)]
        elif hasattr(node, "__dataclass_fields__") and part in node.__dataclass_fields__:
            node = getattr(node, part)
        else:
            raise SceneError(
                f"-o {template}: '{{{name}}}' is neither a --matrix key nor a scene field"
            )
    return node


def _plain(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return f"{value:g}"
    if isinstance(value, (list, tuple)):
        return "-".join(_plain(v) for v in value)
    return str(value)
