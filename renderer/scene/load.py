"""YAML scene files → validated Scene, with overrides and errors that name file, key and line.

A scene file is untrusted input, read within bounds by construction: at most MAX_SCENE_BYTES
(read no further, so /dev/zero cannot fill memory), a regular file (a FIFO cannot hang the
read), UTF-8, and YAML of bounded depth and node count with aliases expanded within the same
budget, so a dozen lines of alias bomb or a file of brackets fails in milliseconds.
"""

from __future__ import annotations

import codecs
import dataclasses
import difflib
import os
import re
import stat
import types
import typing
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import yaml
from pydantic_core import ValidationError
from yaml.composer import Composer
from yaml.constructor import SafeConstructor
from yaml.resolver import Resolver

from renderer.errors import SceneError
from renderer.resources import find_asset
from renderer.scene.assets import KeyPath, map_assets
from renderer.scene.images import check_heights, open_image, require_square, verify_image
from renderer.scene.model import Scene
from renderer.scene.validator import scene_validator

MAX_SCENE_BYTES = 1 << 20  # 1 MiB: the bundled scene is 2 KB
MAX_NODES = 100_000  # YAML nodes, aliases counted at every use
MAX_DEPTH = 32  # nesting of mappings and lists (a scene needs 5)
MAX_ERRORS = 10  # error lines shown; the rest are counted
MAX_ARRAY_PIXELS = 64 << 20  # the envelopes' texture array: 256 MB as RGBA
# Characters YAML itself refuses (C0 controls but tab and newlines, DEL, C1 but NEL, surrogates,
# U+FFFE/U+FFFF): reported here with their line instead of PyYAML's multi-line message.
_UNPRINTABLE = re.compile("[^\t\n\r\x20-\x7e\x85\xa0-\ud7ff\ue000-\ufffd\U00010000-\U0010ffff]")
_MERGE = "tag:yaml.org,2002:merge"
# UTF-32's little-endian BOM starts with UTF-16's: test it first.
_OTHER_BOMS = [
    (codecs.BOM_UTF32_LE, "UTF-32"),
    (codecs.BOM_UTF32_BE, "UTF-32"),
    (codecs.BOM_UTF16_LE, "UTF-16"),
    (codecs.BOM_UTF16_BE, "UTF-16"),
]


def read_scene_file(path: str | Path) -> str:
    """The text of a scene file, or a SceneError saying in one line why it cannot be one."""
    path = Path(path)
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)  # a FIFO must not block the open
    except (OSError, ValueError) as exc:
        reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else exc
        raise SceneError(f"{path}: cannot read scene file: {reason}") from None
    if not stat.S_ISREG(os.fstat(fd).st_mode):
        os.close(fd)
        raise SceneError(f"{path}: cannot read scene file: not a regular file")
    with os.fdopen(fd, "rb") as file:
        try:
            data = file.read(MAX_SCENE_BYTES + 1)
        except OSError as exc:
            raise SceneError(f"{path}: cannot read scene file: {exc.strerror or exc}") from None
    return decode_scene(data, str(path))


def decode_scene(data: bytes, source: str) -> str:
    """UTF-8 bytes (an optional BOM) to text, within the size limit."""
    if len(data) > MAX_SCENE_BYTES:
        raise SceneError(f"{source}: larger than {MAX_SCENE_BYTES // 1024} KiB; not a scene file")
    for bom, name in _OTHER_BOMS:
        if data.startswith(bom):
            raise SceneError(f"{source}: the file is {name} text; save it as UTF-8")
    try:
        return data.removeprefix(codecs.BOM_UTF8).decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data[: exc.start].count(b"\n") + 1
        byte = data[exc.start]
        raise SceneError(
            f"{source}:{line}: not UTF-8 text (byte 0x{byte:02x} at offset {exc.start});"
            " save the file as UTF-8"
        ) from None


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
    where: dict[KeyPath, str],
    overrides: typing.Sequence[str],
    base_dir: Path | None,
    command_dir: Path | None = None,
) -> Scene:
    for item in overrides:
        key_path, value = parse_override(item)
        set_path(data, key_path, value, item)
        _forget(where, key_path)  # the file's lines under this key no longer hold its value
        where[key_path] = _override(item)
    try:
        scene = scene_validator().validate_python(data)
    except ValidationError as exc:
        raise SceneError(format_errors(exc, where, data)) from None
    return resolve_assets(scene, where, base_dir, command_dir)


# --- YAML with positions, within bounds ----------------------------------------------------------


try:  # libyaml's parser, when PyYAML has it: its events come several times faster
    from yaml._yaml import CParser

    class _SafeLoader(Composer, CParser, SafeConstructor, Resolver):
        """Events from libyaml, composed (within bounds) and constructed in Python."""

        def __init__(self, text: str):
            CParser.__init__(self, text)
            Composer.__init__(self)
            SafeConstructor.__init__(self)
            Resolver.__init__(self)

except ImportError:  # pragma: no cover - PyYAML built without libyaml
    _SafeLoader = yaml.SafeLoader  # type: ignore[misc, assignment]


class _BoundedLoader(_SafeLoader):
    """PyYAML's safe loader, refusing too many nodes or too deep nesting while composing (its
    composer recurses once per level: deep nesting was a RecursionError)."""

    def __init__(self, text: str, where: str):
        super().__init__(text)
        self.where, self.nodes, self.depth = where, 0, 0

    def compose_node(self, parent: yaml.Node | None, index: int) -> yaml.Node | None:
        self.nodes += 1
        self.depth += 1
        try:
            if self.depth > MAX_DEPTH or self.nodes > MAX_NODES:
                event = self.peek_event()
                mark = event.start_mark if event is not None else None
                what = f"nested deeper than {MAX_DEPTH}" if self.depth > MAX_DEPTH else None
                raise SceneError(
                    f"{_at(self.where, mark)}: YAML {what or f'of more than {MAX_NODES} nodes'}"
                )
            return super().compose_node(parent, index)
        finally:
            self.depth -= 1


# Numbers as YAML 1.2 (its core schema) and JSON write them. PyYAML reads YAML 1.1, where 1e3
# and 2e-3 are text, 017 is octal (15), 1:30 is sexagesimal (90), 1_0 is 10 and 0o17 is text.
# And no field is a date: 2024-06-01 stays text, where YAML 1.1 would make it a datetime.
_INT, _FLOAT = "tag:yaml.org,2002:int", "tag:yaml.org,2002:float"
_YAML12 = {
    _INT: re.compile(r"^(?:[-+]?[0-9]+|0o[0-7]+|0x[0-9a-fA-F]+)$"),
    _FLOAT: re.compile(
        r"^(?:[-+]?(?:\.[0-9]+|[0-9]+(?:\.[0-9]*)?)(?:[eE][-+]?[0-9]+)?"
        r"|[-+]?\.(?:inf|Inf|INF)|\.(?:nan|NaN|NAN))$"
    ),
}
_REPLACED = (_INT, _FLOAT, "tag:yaml.org,2002:timestamp")
_BoundedLoader.yaml_implicit_resolvers = {
    first: [(tag, rx) for tag, rx in resolvers if tag not in _REPLACED]
    for first, resolvers in _BoundedLoader.yaml_implicit_resolvers.items()
}
for _tag, _pattern in _YAML12.items():  # the int first: 17 is also a float's spelling
    _BoundedLoader.add_implicit_resolver(_tag, _pattern, list("-+0123456789."))


def _yaml12_int(loader: SafeConstructor, node: yaml.ScalarNode) -> int:
    text = str(loader.construct_scalar(node))
    for prefix, base in (("0o", 8), ("0x", 16)):
        if text.startswith(prefix):
            return int(text[2:], base)
    return int(text, 10)  # leading zeros are decimal: 017 is 17


# (the stubs bound a constructor's loader to PyYAML's own loader classes, not one composed here)
_BoundedLoader.add_constructor(_INT, _yaml12_int)  # type: ignore[type-var]


class _Mark(typing.Protocol):
    """A place in the text, from PyYAML's Python parser or libyaml's."""

    line: int
    column: int


def _at(source: str, mark: _Mark | None) -> str:
    if mark is None:
        return source
    if source.startswith("override"):
        return f"{source} (column {mark.column + 1})"
    return f"{source}:{mark.line + 1}:{mark.column + 1}"


def _one_line(text: object) -> str:
    return " ".join(str(text).split())


def load_yaml(text: str, source: str) -> tuple[Any, dict[KeyPath, str]]:
    """Safe-load YAML into plain data within the limits, and the line each key path came from."""
    if len(text) > MAX_SCENE_BYTES:
        raise SceneError(f"{source}: larger than {MAX_SCENE_BYTES // 1024} KiB")
    bad = _UNPRINTABLE.search(text)
    if bad:
        line = text.count("\n", 0, bad.start()) + 1
        at = source if source.startswith("override") else f"{source}:{line}"
        raise SceneError(f"{at}: character U+{ord(bad.group()):04X} is not allowed in YAML")
    loader = _BoundedLoader(text, source)
    where: dict[KeyPath, str] = {}
    try:
        node = loader.get_single_node()
        data = None if node is None else _Builder(loader, source, where).build(node, ())
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        problem = _one_line(exc.problem or exc.context or "")
        raise SceneError(f"{_at(source, mark)}: YAML error: {problem}") from None
    except yaml.YAMLError as exc:
        raise SceneError(f"{source}: YAML error: {_one_line(exc)}") from None
    finally:
        loader.dispose()
    return data, where


def parse_yaml(text: str, source: str) -> tuple[dict[str, Any], dict[KeyPath, str]]:
    """A scene file's mapping of keys, and the line each key path came from."""
    data, where = load_yaml(text, source)
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise SceneError(f"{source}: a scene file is a mapping of keys, not {type(data).__name__}")
    return data, where


class _Builder:
    """Nodes to plain data: aliases expanded within MAX_NODES (and refused when they contain
    themselves), `<<:` merge keys with explicit keys winning, duplicate keys refused."""

    def __init__(self, loader: _BoundedLoader, source: str, where: dict[KeyPath, str]):
        self.loader, self.source, self.where = loader, source, where
        self.nodes = 0
        self.open: set[int] = set()  # the nodes being built: meeting one again is a cycle

    def line(self, node: yaml.Node) -> str:
        if self.source.startswith("override"):
            return self.source
        return f"{self.source}:{node.start_mark.line + 1}"

    def build(self, node: yaml.Node, path: KeyPath) -> Any:
        self.nodes += 1
        if self.nodes > MAX_NODES:
            raise SceneError(f"{self.line(node)}: YAML of more than {MAX_NODES} nodes (aliases)")
        if len(path) > MAX_DEPTH:
            raise SceneError(f"{self.line(node)}: YAML nested deeper than {MAX_DEPTH}")
        if id(node) in self.open:
            raise SceneError(f"{self.line(node)}: an alias that contains itself")
        self.where[path] = self.line(node)
        if not node.tag.startswith("tag:yaml.org,2002:") or "python" in node.tag:
            raise SceneError(f"{self.line(node)}: tag {node.tag} is not allowed in a scene file")
        if isinstance(node, yaml.ScalarNode):
            try:
                return self.loader.construct_object(node)
            except (ValueError, OverflowError) as exc:  # e.g. an int of 5,000 digits
                digits = sum(c.isdigit() for c in node.value)
                problem = (
                    f"a number of {digits} digits is longer than any value"
                    if digits > 4000
                    else _one_line(exc)
                )
                key = f"{_dotted(path)}: " if path else ""  # an override's value: it says the key
                raise SceneError(f"{self.line(node)}: {key}{problem}") from None
        self.open.add(id(node))
        try:
            if isinstance(node, yaml.SequenceNode):
                return [self.build(n, path + (i,)) for i, n in enumerate(node.value)]
            return self.mapping(typing.cast(yaml.MappingNode, node), path)
        finally:
            self.open.discard(id(node))

    def mapping(self, node: yaml.MappingNode, path: KeyPath) -> dict[str, Any]:
        explicit: list[tuple[yaml.Node, yaml.Node]] = []
        merged: list[yaml.MappingNode] = []
        for key_node, value_node in node.value:
            if key_node.tag == _MERGE:
                sources = (
                    value_node.value if isinstance(value_node, yaml.SequenceNode) else [value_node]
                )
                if not all(isinstance(s, yaml.MappingNode) for s in sources):
                    raise SceneError(f"{self.line(key_node)}: '<<' merges mappings only")
                merged += sources
            else:
                explicit.append((key_node, value_node))
        out: dict[str, Any] = {}
        for source in reversed(merged):  # earlier mappings win over later ones
            if id(source) in self.open:
                raise SceneError(f"{self.line(source)}: an alias that contains itself")
            out.update(self.build(source, path))
        self.where[path] = self.line(node)
        seen = set()
        for key_node, value_node in explicit:  # and the mapping's own keys over any merged
            key = self.key(key_node, path)
            if key in seen:
                line = self.line(key_node)
                raise SceneError(f"{line}: duplicate key '{_dotted(path + (key,))}'")
            seen.add(key)
            if key in out:
                _forget(self.where, path + (key,))
            out[key] = self.build(value_node, path + (key,))
        return out

    def key(self, node: yaml.Node, path: KeyPath) -> str:
        key = self.loader.construct_object(node) if isinstance(node, yaml.ScalarNode) else node
        if not isinstance(key, str):
            collection = typing.cast(yaml.SequenceNode | yaml.MappingNode, node)
            shown = _shown(key) if isinstance(node, yaml.ScalarNode) else f"a {collection.id}"
            raise SceneError(f"{self.line(node)}: keys must be strings, not {shown}")
        return key


# --- overrides -----------------------------------------------------------------------------------


def parse_override(item: str) -> tuple[tuple[str, ...], Any]:
    key, sep, raw = item.partition("=")
    if not sep or not key.strip():
        raise SceneError(f"{_override(item)}: expected key.path=value")
    parts = tuple(p for p in key.strip().split("."))
    if any(not p for p in parts):
        raise SceneError(f"{_override(item)}: empty part in key path '{key}'")
    if len(parts) > MAX_DEPTH:
        raise SceneError(f"{_override(item)}: key path deeper than {MAX_DEPTH}")
    value = load_yaml(raw, _override(item))[0] if raw.strip() else None
    return parts, value


def _override(item: str) -> str:
    """How an override is named in messages (a long one shortened: one line stays short)."""
    shown = item.encode("unicode_escape").decode("ascii") if not item.isprintable() else item
    return f"override '{shown if len(shown) <= 80 else shown[:77] + '...'}'"


def set_path(data: dict[str, Any], key_path: tuple[str, ...], value: Any, item: str) -> None:
    node = data
    for depth, part in enumerate(key_path[:-1]):
        child = node.get(part)
        if child is None:
            child = node[part] = {}
        if not isinstance(child, dict):
            prefix = _dotted(key_path[: depth + 1])
            raise SceneError(f"{_override(item)}: '{prefix}' is a value, not a group of keys")
        node = child
    node[key_path[-1]] = value


def _forget(where: dict[KeyPath, str], prefix: KeyPath) -> None:
    for key in [k for k in where if k[: len(prefix)] == prefix]:
        del where[key]


# --- errors --------------------------------------------------------------------------------------


def _dotted(path: KeyPath) -> str:
    out = ""
    for part in path:
        if isinstance(part, str) and not part.isprintable():  # a key with a newline or a NUL
            part = ascii(part)[1:-1]
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out or "(top level)"


def _origin(
    path: KeyPath, where: dict[KeyPath, str], overrides: dict[KeyPath, str] | None = None
) -> str:
    """Where the value at path came from: the last override that set it or a key inside it (an
    override changes a group's check too, e.g. limits.low against the file's limits.high), else
    the line of the nearest key given. `overrides`: where's override entries, if known."""
    if overrides is None:
        overrides = {k: o for k, o in where.items() if o.startswith("override")}
    changed = [o for k, o in overrides.items() if k[: len(path)] == path]
    if changed:
        return changed[-1]
    for cut in range(len(path), 0, -1):
        if path[:cut] in where:
            return where[path[:cut]]
    deeper = [origin for key, origin in where.items() if key[: len(path)] == path and key]
    return deeper[0] if deeper else where.get((), "<scene>")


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


def _shown(value: Any) -> str:
    """A value as a scene file would write it (true, null, [1, 2]), shortened to one line."""
    text = _yamlish(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _yamlish(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if value is None:
        return "null"
    if isinstance(value, int) and value.bit_length() > 64:
        return f"an integer of {value.bit_length()} bits"  # repr() of 4,300+ digits raises
    if isinstance(value, (list, tuple)):
        inner = ", ".join(_yamlish(v) for v in value[:20])
        return f"[{inner}{', ...' if len(value) > 20 else ''}]"
    return repr(value)


def format_errors(exc: ValidationError, where: dict[KeyPath, str], data: Any) -> str:
    errors = [(err, _clean_loc(err["loc"], data)) for err in exc.errors(include_url=False)]
    # A group that fails because an item inside it failed ("should have at least 1 item after
    # validation") only repeats the item's error.
    deeper = {p[:cut] for _, p in errors for cut in range(len(p))}
    overrides = {k: o for k, o in where.items() if o.startswith("override")}
    lines: dict[str, tuple[int, int]] = {}  # each line said once, with where it sorts
    for err, path in errors:
        if path in deeper:
            continue
        origin = _origin(path, where, overrides)
        if err["type"] in ("unexpected_keyword_argument", "extra_forbidden"):
            known = _known_keys(path[:-1])
            guess = difflib.get_close_matches(str(path[-1]), known, n=1)
            hint = f" (did you mean '{guess[0]}'?)" if guess else f" (known: {', '.join(known)})"
            line = f"{origin}: unknown key '{_dotted(path)}'{hint}"
        else:
            msg = _message(err, path, errors)
            shown = err.get("input")
            got = "" if isinstance(shown, dict) else f" (got {_shown(shown)})"
            line = f"{origin}: {_dotted(path)}: {msg}{got}"
        lines.setdefault(line, _reading_order(origin))
    ordered = sorted(lines, key=lines.__getitem__)  # by the file's lines, then the overrides
    if len(ordered) > MAX_ERRORS:  # enough said: the rest only counted
        ordered = [*ordered[:MAX_ERRORS], f"… and {len(ordered) - MAX_ERRORS} more errors"]
    return "\n".join(ordered)


def _reading_order(origin: str) -> tuple[int, int]:
    """Where an error's origin comes in the scene: a line of the file (by number), else an
    override (after the file, in the order given: a stable sort keeps it)."""
    number = origin.rpartition(":")[2]
    return (0, int(number)) if number.isdigit() and not origin.startswith("override") else (1, 0)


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


# --- assets --------------------------------------------------------------------------------------


def resolve_assets(
    scene: Scene, where: dict[KeyPath, str], base_dir: Path | None, command_dir: Path | None = None
) -> Scene:
    """Replace asset names by absolute paths, or fail naming the key that points nowhere or at
    an image that cannot be one (its header read and its size checked, then, with every size
    within its limits, the whole file: images.verify_image). A relative path is from `base_dir`
    (the scene file's folder), or from `command_dir` (default: the current folder) where an
    override on the command line gave it."""

    sizes: dict[KeyPath, tuple[int, int]] = {}
    to_check: list[tuple[str, str, str]] = []  # (origin, field, path): whole files, checked last

    def find(name: str, path: KeyPath) -> str:
        at, field = _origin(path, where), _dotted(path)
        try:
            given = at.startswith("override")  # on the command line: from where it was given
            found = find_asset(name, *([command_dir or Path.cwd()] if given else []), base_dir)
        except (OSError, ValueError, RuntimeError) as exc:  # a name too long, ~nobody/, …
            raise SceneError(f"{at}: {field}: cannot open '{name}': {_one_line(exc)}") from None
        if found is None:
            raise SceneError(f"{at}: {field}: file not found: '{name}'")
        try:
            with open_image(str(found), field) as image:
                if path == ("terrain", "heightmap"):
                    require_square(image, str(found), field)
                sizes[path] = image.size
        except SceneError as exc:
            raise SceneError(f"{at}: {exc}") from None
        to_check.append((at, field, str(found)))
        return str(found)

    resolved = map_assets(scene, find)
    # The envelopes are one texture array, every layer the first one's size.
    first = ("balloons", "envelope_textures", 0)
    count = len(scene.balloons.envelope_textures)
    layers = count * sizes[first][0] * sizes[first][1]
    if layers > MAX_ARRAY_PIXELS:
        width, height = sizes[first]
        raise SceneError(
            f"{_origin(first, where)}: balloons.envelope_textures: {count}"
            f" layers of {width}x{height} are more than {MAX_ARRAY_PIXELS >> 20} Mpixels in all"
        )

    # Only within every size limit is each file read whole (images.verify_image), on threads:
    # inflating is most of it and zlib lets go of the GIL. The first failure in order is said.
    def check(at: str, field: str, found: str) -> None:
        try:
            with open_image(found, field) as image:
                verify_image(image, found, field)
                # The values' range of a float or 32-bit map: decoded just now (verify_image
                # decodes every format but PNG, whose 16 bits cannot leave the range).
                if field == "terrain.heightmap" and image.format != "PNG":
                    check_heights(image, found, field)
        except SceneError as exc:
            raise SceneError(f"{at}: {exc}") from None

    with ThreadPoolExecutor(min(4, len(to_check) or 1)) as pool:
        for done in [pool.submit(check, *item) for item in to_check]:
            done.result()
    return resolved
