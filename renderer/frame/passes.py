"""What a frame can show: the picture or a debug view, listed once.

The list is read by the shaders (each pass is a generated `#define PASS_<NAME> <index>` that GLSL
compares `u_pass` with), by the renderer (which extra work a pass needs), by `--pass`, by the
docs' grid of passes and by the tests and golden images that go through every pass. A new pass is
a row here and the branch in the shaders that draws it.
"""

from __future__ import annotations

from dataclasses import dataclass

from renderer.errors import SceneError


@dataclass(frozen=True)
class Pass:
    name: str
    shows: str  # one line, for --help and the docs
    sun_shadows: bool = False  # the balloons' shadow map is drawn (the sun's light is shown)
    fxaa: bool = False  # output.fxaa may smooth it (debug views stay exact)
    lit: bool = False  # shaded by the lights (the rest show a surface's data, drawn as they are)

    @property
    def define(self) -> str:
        return "PASS_" + self.name.upper().replace("-", "_")


PASS_LIST = (
    Pass("beauty", "the picture", sun_shadows=True, fxaa=True, lit=True),
    Pass(
        "sun-only", "the sun's light alone (with the balloons' shadows)", sun_shadows=True, lit=True
    ),
    Pass("points-only", "the burners' point lights alone", lit=True),
    Pass("albedo", "surface colours, unlit"),
    Pass("normals", "world normals as colours"),
    Pass("height", "the terrain's texture blend factor as grey"),
)
PASSES = tuple(p.name for p in PASS_LIST)  # the names --pass accepts, in the docs' order


def pass_index(name: str) -> int:
    """The pass's number (u_pass); an unknown name is a one-line error naming the choices."""
    if name not in PASSES:
        raise SceneError(f"--pass: unknown pass '{name}' (one of {', '.join(PASSES)})")
    return PASSES.index(name)


def pass_defines() -> dict[str, int]:
    """`PASS_<NAME>: index` for every pass: prepended to every shader stage."""
    return {p.define: i for i, p in enumerate(PASS_LIST)}
