"""The shader library: GLSL files composed from chunks by `#include "file"`, with #defines.

Each file gets its own source-string number in `#line` markers, so a compile error is reported
as glsl/<file>:<line>.
"""

from __future__ import annotations

import re

import moderngl

from ..errors import ShaderError
from ..resources import GLSL_DIR

VERSION = "#version 430 core"
_INCLUDE = re.compile(r'^\s*#include\s+"([^"]+)"\s*$')
_ERROR_AT = re.compile(r"\b(\d+):(\d+)(?:\((\d+)\))?")


class Source:
    """One shader stage's text, and the file that each source-string number stands for."""

    def __init__(self, name: str, defines: dict[str, object] | None = None):
        self.files: list[str] = []
        header = [VERSION]
        for key, value in (defines or {}).items():
            header.append(f"#define {key} {value}" if value is not None else f"#define {key}")
        self.text = "\n".join(header) + "\n" + self._expand(name, stack=())

    def _expand(self, name: str, stack: tuple[str, ...]) -> str:
        if name in stack:
            raise ShaderError(f"glsl/{name}: included from itself via {' → '.join(stack)}")
        path = GLSL_DIR / name
        if not path.is_file():
            where = f" (included from glsl/{stack[-1]})" if stack else ""
            raise ShaderError(f"glsl/{name}: no such shader file{where}")
        if name in self.files and stack:
            return ""  # each chunk once per stage
        self.files.append(name)
        number = len(self.files) - 1
        out = [f"#line 1 {number}"]
        for line_no, line in enumerate(path.read_text().splitlines(), start=1):
            match = _INCLUDE.match(line)
            if match:
                out.append(self._expand(match.group(1), stack + (name,)))
                out.append(f"#line {line_no + 1} {number}")
            else:
                out.append(line)
        return "\n".join(out)

    def locate(self, message: str) -> str:
        """Rewrite the driver's 'N:LINE(COL)' locations as glsl/<file>:<line>."""

        def swap(match: re.Match) -> str:
            number = int(match.group(1))
            if number >= len(self.files):
                return match.group(0)
            return f"glsl/{self.files[number]}:{match.group(2)}"

        return _ERROR_AT.sub(swap, message)


def build_program(
    ctx: moderngl.Context,
    vertex: str,
    fragment: str | None = None,
    defines: dict[str, object] | None = None,
    varyings: tuple[str, ...] = (),
) -> moderngl.Program:
    stages = {"vertex_shader": Source(vertex, defines)}
    if fragment:
        stages["fragment_shader"] = Source(fragment, defines)
    try:
        return ctx.program(**{k: s.text for k, s in stages.items()}, varyings=varyings)
    except moderngl.Error as exc:
        message = str(exc)
        for source in stages.values():
            message = source.locate(message)
        raise ShaderError(f"shader {vertex}{' + ' + fragment if fragment else ''}: "
                          f"{message.strip()}") from None


def set_uniforms(program: moderngl.Program, values: dict[str, object]) -> None:
    """Set the uniforms a program has; the rest of the shared set is not its business."""
    for name, value in values.items():
        if name in program:
            member = program[name]
            if isinstance(value, (bytes, bytearray, memoryview)):
                member.write(value)
            else:
                member.value = value
