"""Rows of float32 that Python packs and GLSL reads, each layout written once as ("name:count", …):
a mesh's vertices (frame/geometry.py's `Mesh.layout`), the per-balloon instances, and the point
light table (`struct PointLight` in glsl/lighting.glsl; tests/test_shaders.py checks they agree).

Vertex formats for moderngl come from the layout and the program together: an attribute the
program does not read is skipped as padding, and one it reads with another width is an error when
the renderer is built, not a silently garbled mesh.
"""

from __future__ import annotations

import typing

import moderngl
import numpy as np

from renderer.errors import ShaderError

Layout = tuple[str, ...]

# Per balloon: its envelope's centre (xyz) and radius (w); yaw (radians), envelope texture layer,
# index of its light in the light table.
INSTANCE: Layout = ("in_placement:4", "in_look:3")
# Per burner flame: its foot (xyz) and height (w); its width, how far into its burst.
FLAME: Layout = ("in_flame:4", "in_shape:2")
# Per fairy chimney: its foot's centre (xyz) and height (w); the foot's radius, yaw (radians).
CHIMNEY: Layout = ("in_base:4", "in_shape:3")
# Per point light: position (xyz), 1 / range² (w); linear colour times intensity (rgb),
# 1 / falloff² (w). std430 with vec4 members: no padding between rows.
POINT_LIGHT: Layout = ("position_inv_range2:4", "color_inv_falloff2:4")


def fields(layout: Layout) -> list[tuple[str, int]]:
    """("in_uv:2", …) as [("in_uv", 2), …]."""
    return [(name, int(count)) for name, count in (item.split(":") for item in layout)]


def row_bytes(layout: Layout) -> int:
    return 4 * sum(count for _, count in fields(layout))


def pack(layout: Layout, **columns: np.ndarray) -> np.ndarray:
    """(n, floats) float32 rows: one (n, count) or (n,) array per field of the layout, by name."""
    parts = []
    for name, count in fields(layout):
        column = np.asarray(columns.pop(name), dtype="f4")
        column = column.reshape(len(column), -1)
        if column.shape[1] != count:
            raise ValueError(f"{name}: {column.shape[1]} floats, the layout has {count}")
        parts.append(column)
    if columns:
        raise ValueError(f"not in the layout {layout}: {', '.join(columns)}")
    return np.ascontiguousarray(np.concatenate(parts, axis=1))


def vertex_format(
    layout: Layout, program: moderngl.Program, per_instance: bool = False
) -> tuple[str, ...]:
    """(format, *attribute names) for `ctx.vertex_array`: what `program` reads of a buffer of
    `layout` rows, the rest padding."""
    parts, names = [], []
    for name, count in fields(layout):
        if name not in program:
            parts.append(f"{count}x4")
            continue
        width = typing.cast(moderngl.Attribute, program[name]).dimension
        if width != count:
            raise ShaderError(
                f"attribute {name}: the buffer has {count} floats, GLSL reads {width}"
            )
        parts.append(f"{count}f")
        names.append(name)
    return " ".join(parts) + ("/i" if per_instance else ""), *names
