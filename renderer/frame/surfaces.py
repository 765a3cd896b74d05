"""The kinds of lit surface, listed once: what the G-buffer records a pixel as, the define each
kind's forward program is compiled with, and its material (Phong's k_s and whole shininess).

The shaders read the list as generated `#define`s (`SURFACE_<NAME> <index>`,
`SURFACE_<NAME>_SPECULAR`, `SURFACE_<NAME>_SHININESS`: gl/shaders.py prepends them to every
stage); the deferred light passes (gl/drawables.py's Lighting) are one per row; benchmarks read
the materials from here. A new kind is a row here, the program that draws it and its branch in
glsl/surfaces.glsl.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Surface:
    name: str
    shows: str
    specular: float  # Phong's k_s
    shininess: int  # a whole exponent (glsl/power.glsl)
    program: str | None  # the define its forward fragment program is compiled with, if any

    @property
    def define(self) -> str:
        return "SURFACE_" + self.name.upper()


# Index 0 is nothing drawn (the sky): the kinds count from 1, in this order.
SURFACE_LIST = (
    Surface("terrain", "the terrain and the land beyond it", 0.04, 12, "TERRAIN_SURFACE"),
    Surface("chimney", "the fairy chimneys", 0.04, 12, "CHIMNEY_SURFACE"),
    Surface("envelope", "the balloons' envelopes", 0.22, 28, "ENVELOPE"),
    Surface("basket", "baskets and rigging", 0.05, 8, None),
)
TERRAIN, CHIMNEY, ENVELOPE, BASKET = SURFACE_LIST


def surface_index(surface: Surface) -> int:
    return SURFACE_LIST.index(surface) + 1


def surface_defines() -> dict[str, object]:
    """Every kind's index and material, as the shaders read them."""
    defines: dict[str, object] = {}
    for surface in SURFACE_LIST:
        defines[surface.define] = surface_index(surface)
        defines[f"{surface.define}_SPECULAR"] = repr(float(surface.specular))
        defines[f"{surface.define}_SHININESS"] = int(surface.shininess)
    return defines
