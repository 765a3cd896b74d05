"""The shader library: GLSL files composed from chunks by `#include "file"`, with #defines.

Composed text keeps a table from its lines back to (file, line), so a compile error is reported
as glsl/<file>:<line> (Mesa ignores the source-string number of `#line`, so we map ourselves).
The constants Python and GLSL share are written once, here, and prepended to every stage.
"""

from __future__ import annotations

import re
import typing
from collections.abc import Iterable, Mapping

import moderngl

from renderer.errors import ShaderError
from renderer.frame.passes import pass_defines
from renderer.frame.sun_view import MAX_PENUMBRA
from renderer.frame.surfaces import surface_defines
from renderer.gl.textures import NORMAL_STEP
from renderer.resources import GLSL_DIR

VERSION = "#version 430 core"
SHARED_DEFINES: dict[str, object] = {
    **pass_defines(),  # GLSL reads u_pass against PASS_<NAME> (frame/passes.py)
    **surface_defines(),  # SURFACE_<NAME> and its material (frame/surfaces.py)
    "NORMAL_STEP": NORMAL_STEP,  # the height texture's neighbour offset (gl/textures.py)
    "MAX_PENUMBRA": f"{MAX_PENUMBRA:.1f}",  # texels: the shadow filter's reach (sun_view.py)
}
_GENERATED = "(generated)"
_INCLUDE = re.compile(r'^\s*#include\s+"([^"]+)"\s*$')
# Mesa writes "0:LINE(COL): error", NVIDIA "0(LINE) : error".
_ERROR_AT = re.compile(r"\b0:(\d+)\(\d+\)|\b0\((\d+)\)")


class Source:
    """One shader stage's text, and where each of its lines came from."""

    def __init__(self, name: str, defines: Mapping[str, object] | None = None):
        self.origin: list[tuple[str, int]] = [(_GENERATED, 0)]
        lines = [VERSION]
        for key, value in {**SHARED_DEFINES, **(defines or {})}.items():
            lines.append(f"#define {key} {value}" if value is not None else f"#define {key}")
            self.origin.append((_GENERATED, 0))
        self.included: set[str] = set()
        self._expand(name, (), lines)
        self.text = "\n".join(lines) + "\n"

    def _expand(self, name: str, stack: tuple[str, ...], lines: list[str]) -> None:
        if name in stack:
            raise ShaderError(f"glsl/{name}: included from itself via {' → '.join(stack)}")
        path = GLSL_DIR / name
        if not path.is_file():
            where = f" (included from glsl/{stack[-1]})" if stack else ""
            raise ShaderError(f"glsl/{name}: no such shader file{where}")
        if name in self.included:
            return  # each chunk once per stage
        self.included.add(name)
        for line_no, line in enumerate(path.read_text().splitlines(), start=1):
            match = _INCLUDE.match(line)
            if match:
                self._expand(match.group(1), stack + (name,), lines)
            else:
                lines.append(line)
                self.origin.append((name, line_no))

    def locate(self, message: str) -> str:
        """Rewrite the driver's global line numbers as glsl/<file>:<line>."""

        def swap(match: re.Match[str]) -> str:
            line = int(match.group(1) or match.group(2))
            if not 1 <= line <= len(self.origin):
                return str(match.group(0))
            name, local = self.origin[line - 1]
            return "the generated #defines" if name == _GENERATED else f"glsl/{name}:{local}"

        return _ERROR_AT.sub(swap, message)


def build_program(
    ctx: moderngl.Context,
    vertex: str,
    fragment: str | None = None,
    defines: Mapping[str, object] | None = None,
    varyings: tuple[str, ...] = (),
) -> moderngl.Program:
    stages = {"vertex_shader": Source(vertex, defines)}
    if fragment:
        stages["fragment_shader"] = Source(fragment, defines)
    try:
        texts = {k: s.text for k, s in stages.items()}
        return ctx.program(**texts, varyings=varyings)  # type: ignore[arg-type]  # shader texts
    except moderngl.Error as exc:
        message = str(exc)
        for source in stages.values():
            message = source.locate(message)
        raise ShaderError(
            f"shader {vertex}{' + ' + fragment if fragment else ''}: {message.strip()}"
        ) from None


Uniforms = dict[str, object]  # name → value, as set_uniforms takes them
Defines = dict[str, object]  # name → value (None: defined, no value), as build_program takes them


def set_uniforms(programs: Iterable[moderngl.Program], values: Mapping[str, object]) -> None:
    """Set each value in every program that uses it. A name that no program uses is an error: a
    misspelt or optimised-away uniform would otherwise leave the shader's value at 0 unnoticed."""
    programs = tuple(programs)
    for name, value in values.items():
        members = [program[name] for program in programs if name in program]
        if not members:
            raise ShaderError(
                f"uniform {name}: no shader program uses it (misspelt, or unused in GLSL)"
            )
        for member in members:
            uniform = typing.cast(moderngl.Uniform, member)
            if isinstance(value, (bytes, bytearray, memoryview)):
                uniform.write(value)
            else:
                uniform.value = value
