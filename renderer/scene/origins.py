"""Where a value of a scene came from: a line of a scene file, or a value given on the command
line (an override, a --matrix value). Messages start with it, so a user finds what to fix."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping

from renderer.scene.assets import KeyPath

SHOWN_CHARS = 80  # an override longer than this is shortened in messages: one line stays short


@dataclasses.dataclass(frozen=True)
class FileLine:
    """A place in a scene file (lines and columns from 1)."""

    source: str
    line: int
    column: int | None = None

    def __str__(self) -> str:
        return f"{self.source}:{self.line}"

    def at(self) -> str:
        """With the column, for errors in the YAML itself."""
        return f"{self}:{self.column}" if self.column else str(self)


@dataclasses.dataclass(frozen=True)
class CommandLine:
    """A value given on the command line, named as the user wrote it."""

    label: str
    column: int | None = None

    def __str__(self) -> str:
        return self.label

    def at(self) -> str:
        return f"{self} (column {self.column})" if self.column else str(self)

    def is_override(self) -> bool:
        return self.label.startswith("override ")


Origin = FileLine | CommandLine
NOWHERE = CommandLine("<scene>")  # the origin in a scene of no lines at all (built in code)


def override(item: str) -> CommandLine:
    """How the override `item` (`key.path=value`) is named in messages."""
    shown = item.encode("unicode_escape").decode("ascii") if not item.isprintable() else item
    if len(shown) > SHOWN_CHARS:
        shown = shown[: SHOWN_CHARS - 3] + "..."
    return CommandLine(f"override '{shown}'")


def given_by_override(origin: Origin) -> bool:
    return isinstance(origin, CommandLine) and origin.is_override()


def origin_of(path: KeyPath, where: Mapping[KeyPath, Origin]) -> Origin:
    """Where the value at `path` came from:
    - the last override that set it or a key inside it (an override changes a group's check
      too, e.g. limits.low against the file's limits.high);
    - else the nearest group that holds it: the file's line of that key, or the override that
      made the group (`camera.fov=60` makes a camera with no position: the override is to blame,
      not the file);
    - else the first key given inside it, or the file's top."""
    overrides = [(k, o) for k, o in where.items() if given_by_override(o)]
    changed = [o for k, o in overrides if k[: len(path)] == path]
    if changed:
        return changed[-1]
    for cut in range(len(path), 0, -1):
        group = path[:cut]
        if group in where:
            return where[group]
        made = [o for k, o in overrides if k[:cut] == group]
        if made:
            return made[-1]
    deeper = [origin for key, origin in where.items() if key[: len(path)] == path and key]
    return deeper[0] if deeper else where.get((), NOWHERE)


def dotted(path: KeyPath) -> str:
    """A key path as a scene file's user writes it: `balloons.colors[2]`."""
    out = ""
    for part in path:
        if isinstance(part, str) and not part.isprintable():  # a key with a newline or a NUL
            part = ascii(part)[1:-1]
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out or "(top level)"
