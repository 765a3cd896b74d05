"""Scene files read as untrusted input, within bounds by construction: at most MAX_SCENE_BYTES
(read no further, so /dev/zero cannot fill memory), a regular file (a FIFO cannot hang the read),
UTF-8, and YAML of bounded depth and node count with aliases expanded within the same budget, so
a dozen lines of alias bomb or a file of brackets fails in milliseconds. Numbers are read as
YAML 1.2 and JSON write them, and each key path keeps the place it came from."""

from __future__ import annotations

import codecs
import os
import re
import stat
import typing
from pathlib import Path
from typing import Any

import yaml
from yaml.composer import Composer
from yaml.constructor import SafeConstructor
from yaml.resolver import Resolver

from renderer.errors import SceneError
from renderer.scene.assets import KeyPath
from renderer.scene.origins import CommandLine, FileLine, Origin, dotted

MAX_SCENE_BYTES = 1 << 20  # 1 MiB: the bundled scene is 2 KB
MAX_NODES = 100_000  # YAML nodes, aliases counted at every use
MAX_DEPTH = 32  # nesting of mappings and lists (a scene needs 5)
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

Where = dict[KeyPath, Origin]  # each key path of the data, and where it came from
Source = str | CommandLine  # a scene file's name, or a value given on the command line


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


class _Mark(typing.Protocol):
    """A place in the text, from PyYAML's Python parser or libyaml's (from 0)."""

    line: int
    column: int


def _origin(source: Source, mark: _Mark | None, line: int | None = None) -> Origin:
    """The place `mark` (or a line from 1) of `source`."""
    if isinstance(source, CommandLine):
        return CommandLine(source.label, mark.column + 1 if mark else None)
    if mark is not None:
        return FileLine(source, mark.line + 1, mark.column + 1)
    return FileLine(source, line or 1)


def _at(source: Source, mark: _Mark | None) -> str:
    """A YAML error's place, with its column (a file's name alone where there is no mark)."""
    return str(source) if mark is None else _origin(source, mark).at()


def _line(origin: Origin) -> str:
    """A place as the scene's messages name it: a file's line, or the value given."""
    return str(CommandLine(origin.label) if isinstance(origin, CommandLine) else origin)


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

    def __init__(self, text: str, source: Source):
        super().__init__(text)
        self.source, self.nodes, self.depth = source, 0, 0

    def compose_node(self, parent: yaml.Node | None, index: int) -> yaml.Node | None:
        self.nodes += 1
        self.depth += 1
        try:
            if self.depth > MAX_DEPTH or self.nodes > MAX_NODES:
                event = self.peek_event()
                mark = event.start_mark if event is not None else None
                what = f"nested deeper than {MAX_DEPTH}" if self.depth > MAX_DEPTH else None
                raise SceneError(
                    f"{_at(self.source, mark)}: YAML {what or f'of more than {MAX_NODES} nodes'}"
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


def one_line(text: object) -> str:
    return " ".join(str(text).split())


def load_yaml(text: str, source: Source) -> tuple[Any, Where]:
    """Safe-load YAML into plain data within the limits, and where each key path came from."""
    if len(text) > MAX_SCENE_BYTES:
        raise SceneError(f"{source}: larger than {MAX_SCENE_BYTES // 1024} KiB")
    bad = _UNPRINTABLE.search(text)
    if bad:
        line = text.count("\n", 0, bad.start()) + 1
        at = _line(_origin(source, None, line))
        raise SceneError(f"{at}: character U+{ord(bad.group()):04X} is not allowed in YAML")
    loader = _BoundedLoader(text, source)
    where: Where = {}
    try:
        node = loader.get_single_node()
        data = None if node is None else _Builder(loader, source, where).build(node, ())
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        problem = one_line(exc.problem or exc.context or "")
        raise SceneError(f"{_at(source, mark)}: YAML error: {problem}") from None
    except yaml.YAMLError as exc:
        raise SceneError(f"{source}: YAML error: {one_line(exc)}") from None
    finally:
        loader.dispose()
    return data, where


def parse_yaml(text: str, source: str) -> tuple[dict[str, Any], Where]:
    """A scene file's mapping of keys, and where each key path came from."""
    data, where = load_yaml(text, source)
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise SceneError(f"{source}: a scene file is a mapping of keys, not {type(data).__name__}")
    return data, where


def forget(where: Where, prefix: KeyPath) -> None:
    """Drop the places of `prefix` and every key under it (a new value replaces them)."""
    for key in [k for k in where if k[: len(prefix)] == prefix]:
        del where[key]


class _Builder:
    """Nodes to plain data: aliases expanded within MAX_NODES (and refused when they contain
    themselves), `<<:` merge keys with explicit keys winning, duplicate keys refused."""

    def __init__(self, loader: _BoundedLoader, source: Source, where: Where):
        self.loader, self.source, self.where = loader, source, where
        self.nodes = 0
        self.open: set[int] = set()  # the nodes being built: meeting one again is a cycle

    def origin(self, node: yaml.Node) -> Origin:
        return _origin(self.source, None, node.start_mark.line + 1)

    def line(self, node: yaml.Node) -> str:
        return _line(self.origin(node))

    def build(self, node: yaml.Node, path: KeyPath) -> Any:
        self.nodes += 1
        if self.nodes > MAX_NODES:
            raise SceneError(f"{self.line(node)}: YAML of more than {MAX_NODES} nodes (aliases)")
        if len(path) > MAX_DEPTH:
            raise SceneError(f"{self.line(node)}: YAML nested deeper than {MAX_DEPTH}")
        if id(node) in self.open:
            raise SceneError(f"{self.line(node)}: an alias that contains itself")
        self.where[path] = self.origin(node)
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
                    else one_line(exc)
                )
                key = f"{dotted(path)}: " if path else ""  # an override's value: it says the key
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
        self.where[path] = self.origin(node)
        seen = set()
        for key_node, value_node in explicit:  # and the mapping's own keys over any merged
            key = self.key(key_node, path)
            if key in seen:
                line = self.line(key_node)
                raise SceneError(f"{line}: duplicate key '{dotted(path + (key,))}'")
            seen.add(key)
            if key in out:
                forget(self.where, path + (key,))
            out[key] = self.build(value_node, path + (key,))
        return out

    def key(self, node: yaml.Node, path: KeyPath) -> str:
        key = self.loader.construct_object(node) if isinstance(node, yaml.ScalarNode) else node
        if not isinstance(key, str):
            collection = typing.cast(yaml.SequenceNode | yaml.MappingNode, node)
            shown = shown_value(key) if isinstance(node, yaml.ScalarNode) else f"a {collection.id}"
            raise SceneError(f"{self.line(node)}: keys must be strings, not {shown}")
        return key


def shown_value(value: Any) -> str:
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
