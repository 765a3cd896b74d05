"""Sweeps: `--matrix key=v1,v2,…` axes → the cartesian product of scenes, each named by a template.

`-o 'out/sweep/seed{seed}-n{balloons.count}.mp4'`: a placeholder is a matrix key or any field of the
resolved scene (dotted), or `index` (1-based); `{seed:04d}` takes a format spec. Every variant's
scene is loaded (so validated) when the sweep is planned, before anything renders.
"""

from __future__ import annotations

import itertools
import math
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from renderer.batch.jobs import SceneSource
from renderer.errors import CappaError, SceneError
from renderer.output.formats import (
    check_distinct,
    check_not_inputs,
    check_output,
    inside,
    manifest_path,
    resolve_output,
    template_folder,
)
from renderer.output.manifest import input_files
from renderer.scene.model import Scene
from renderer.scene.origins import CommandLine
from renderer.scene.yaml_reader import load_yaml

_PLACEHOLDER = re.compile(r"\{\{|\}\}|\{([^{}:]*)(?::([^{}]*))?\}")
_UNSAFE = re.compile(r"[^A-Za-z0-9._+=-]+")
MAX_SPEC_NUMBER = 64  # a format spec's width or precision: `{seed:>9999999999}` is 10 GB of pad
MAX_VARIANTS = 10_000  # a sweep's product of axes
MAX_VALUE_CHARS = 128  # of one substituted value: a file name is at most 255 bytes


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
    inputs: tuple[str, ...] = ()  # its scene file and assets: no output may replace one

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
    values = tuple(v.strip() for v in split_top_level(rest))
    if any(not v for v in values):
        raise SceneError(f"--matrix {text}: empty value in the list")
    if len(set(values)) != len(values):
        raise SceneError(f"--matrix {text}: a value is listed twice")
    return Axis(key, values)


def split_top_level(text: str) -> list[str]:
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


def plan(
    source: SceneSource, axes: list[Axis], template: str, drawn: Sequence[dict[str, str]] = ()
) -> list[Variant]:
    """The variants: every combination of the axes' values, each with every set of `drawn`
    values (a sampled sweep's, renderer/batch/sampling.py) where there are some."""
    keys = [a.key for a in axes]
    repeated = {k for k in keys if keys.count(k) > 1}
    if repeated:
        raise SceneError(f"--matrix: key '{sorted(repeated)[0]}' is given twice")
    both = sorted(set(keys) & set(drawn[0] if drawn else ()))
    if both:
        raise SceneError(f"--range {both[0]}: the key is a --matrix axis too")
    count = math.prod(len(a.values) for a in axes) * (len(drawn) or 1)
    if count > MAX_VARIANTS:  # each is loaded (validated) before anything renders
        sizes = " x ".join([str(len(a.values)) for a in axes] + ([str(len(drawn))] * bool(drawn)))
        raise SceneError(f"--matrix: {sizes} = {count} variants; at most {MAX_VARIANTS}")
    combos = [
        {**dict(zip(keys, combo, strict=True)), **values}
        for combo in itertools.product(*(a.values for a in axes))
        for values in (drawn or [{}])
    ]
    keys += list(drawn[0]) if drawn else []
    variants = []
    for index, values in enumerate(combos, start=1):
        variant_source = source.with_overrides(_overrides(values))
        try:
            scene = variant_source.load()
        except CappaError as exc:
            raise SceneError(f"variant {index} ({_label(values)}): {exc}") from None
        output = format_template(template, values, scene, index)
        try:  # what its render would refuse before drawing, refused before any variant draws
            check_output(output, scene.output.width, scene.output.height)
        except CappaError as exc:
            raise SceneError(f"variant {index} ({_label(values)}): {exc}") from None
        inputs = (variant_source.source, *input_files(scene))
        variants.append(Variant(index, values, variant_source, output, inputs))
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
    """The output path of a variant: each placeholder replaced by its value, made safe as part
    of a file name (no '/', no leading '.' but in '..', which cli/batch.py's containment check
    refuses where it would leave the folder: a value cannot make or leave a folder)."""
    leftover = _PLACEHOLDER.sub("", template)
    if "{" in leftover or "}" in leftover:
        raise SceneError(f"-o {_short(template)}: a lone '{{' or '}}' (write {{{{ or }}}} for one)")

    def replace(match: re.Match[str]) -> str:
        whole: str = match.group(0)
        if whole in ("{{", "}}"):
            return whole[0]
        name, spec = match.group(1).strip(), match.group(2)
        value = _lookup(name, values, scene, index, template)
        where = f"-o {_short(template)}: '{_short(whole)}'"
        text = _format(value, spec, where) if spec else _plain(value)
        text = _UNSAFE.sub("_", text)
        if len(text) > MAX_VALUE_CHARS:
            raise SceneError(f"{where} gives {len(text)} characters; at most {MAX_VALUE_CHARS}")
        # A value that starts a file or folder name does not start it with '.' (no hidden files),
        # unless it is the whole name and only dots: '..' is left to cli/batch.py's containment
        # check, which refuses it where it leaves the template's folder.
        starts = match.start() == 0 or template[match.start() - 1] == "/"
        whole_name = match.end() == len(template) or template[match.end()] == "/"
        if starts and text.startswith(".") and not (whole_name and not text.strip(".")):
            text = "_" + text[1:]
        return text or "_"

    return _PLACEHOLDER.sub(replace, template)


def _short(text: str) -> str:
    return text if len(text) <= 60 else text[:57] + "..."


def _format(value: Any, spec: str, where: str) -> str:
    """format(value, spec) with its width and precision capped, a list formatted item by item
    (`{sun.color:.2f}`: 1.00-0.62-0.32), and its errors one line."""
    if any(len(n) > 3 or int(n) > MAX_SPEC_NUMBER for n in re.findall(r"\d+", spec)):
        raise SceneError(f"{where}: a width or precision is at most {MAX_SPEC_NUMBER}")
    if isinstance(value, (list, tuple)):
        return "-".join(_format(v, spec, where) for v in value)
    try:
        return format(value, spec)
    except (ValueError, TypeError, OverflowError) as exc:
        shown = repr(value) if len(repr(value)) <= 40 else repr(value)[:37] + "..."
        raise SceneError(f"{where}: cannot format {shown} with '{spec}': {exc}") from None


def _lookup(name: str, values: dict[str, str], scene: Scene, index: int, template: str) -> Any:
    if name == "index":
        return index
    if name in values:
        return load_yaml(values[name], CommandLine(f"--matrix {name}"))[0]
    try:
        return scene_field(scene, name)
    except KeyError:
        shown = "{" + _short(name) + "}"
        raise SceneError(
            f"-o {_short(template)}: '{shown}' is neither a --matrix key nor a scene field"
        ) from None


def scene_field(scene: Scene, name: str) -> Any:
    """The resolved scene's value at a dotted key (`sun.color`, `balloons.light.colors.0`), or
    KeyError."""
    node: Any = scene
    for part in name.split("."):
        if part.isdigit() and isinstance(node, (tuple, list)) and int(part) < len(node):
            node = node[int(part)]
        elif hasattr(node, "__dataclass_fields__") and part in node.__dataclass_fields__:
            node = getattr(node, part)
        else:
            raise KeyError(name)
    return node


def _plain(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return f"{value:g}"
    if isinstance(value, (list, tuple)):
        return "-".join(_plain(v) for v in value)
    return str(value)


def total_frames(scene: Scene, planned: list[Variant]) -> int:
    """Frames all variants render together (each loads again only if the sweep varies them)."""
    if any("output.frames" in v.values for v in planned):
        return sum(v.source.load().output.frames for v in planned)
    return scene.output.frames * len(planned)


def check_outputs(planned: list[Variant], template: str, contact_sheet: str | None) -> None:
    """Every variant's output stays in the template's folder; no two outputs (or a variant
    and the contact sheet) are one file, even where case does not count or through a link; and
    neither an output nor the sheet replaces what any variant reads (its scene file, assets),
    nor the sheet one of a variant's files (a PNG sequence's frames, a manifest)."""
    base = template_folder(template)
    for v in planned:
        inside(v.output, base, f"variant {v.index} ({v.label})")
    outputs = [(f"variant {v.index} ({v.label})", resolve_output(v.output)) for v in planned]
    inputs = sorted({item for v in planned for item in v.inputs})
    for _, output in outputs:
        check_not_inputs(output, manifest_path(output), inputs)
    if contact_sheet:
        sheet = Path(contact_sheet)
        check_not_inputs(sheet, sheet, inputs, "--contact-sheet")
        for label, output in outputs:
            try:
                check_not_inputs(output, manifest_path(output), [sheet])
            except SceneError:
                raise SceneError(f"--contact-sheet {sheet}: would overwrite {label}") from None
        outputs.append(("--contact-sheet", sheet))
    check_distinct(outputs)
