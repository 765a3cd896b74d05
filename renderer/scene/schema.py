"""The scene file's JSON schema (`cappa schema`, for editors): every field described by the
docstring under it in model.py, its range added from its bounds.

The descriptions are read here, from one parse of model.py, rather than by pydantic's
`use_attribute_docstrings`, which re-reads and re-parses the module for every class each time
the validator is built (a fifth of a second of every command's start, for text only this one
command shows).
"""

from __future__ import annotations

import ast
import dataclasses
import inspect
from pathlib import Path
from typing import Any

import pydantic

from renderer.scene import model

JSON_SCHEMA_DIALECT = "https://json-schema.org/draft/2020-12/schema"


def json_schema() -> dict[str, Any]:
    """The scene file's JSON schema: every field described, its range added from its bounds."""
    schema = pydantic.TypeAdapter(model.Scene).json_schema()
    docs = attribute_docstrings()
    for definition in [schema, *schema.get("$defs", {}).values()]:
        fields = docs.get(definition.get("title", ""), {})
        properties = definition.get("properties", {})
        for name, prop in properties.items():
            if "description" not in prop and name in fields:
                prop["description"] = fields[name]
                properties[name] = dict(sorted(prop.items()))  # pydantic's key order
        for prop in properties.values():
            bounds = _bounds_text(prop)
            if bounds and "description" in prop:
                prop["description"] = f"{prop['description'].rstrip('.')}. Range: {bounds}."
            elif "enum" in prop and "description" in prop:
                choices = ", ".join(map(str, prop["enum"]))
                prop["description"] = f"{prop['description'].rstrip('.')}. One of: {choices}."
    return {"$schema": JSON_SCHEMA_DIALECT, **schema}


def attribute_docstrings() -> dict[str, dict[str, str]]:
    """{class: {field: docstring}} for the scene's dataclasses: a string right under an annotated
    field of the class body is its docstring (the rule pydantic's own extraction follows)."""
    scene_types = {n for n, v in vars(model).items() if _is_scene_type(v)}
    tree = ast.parse(Path(model.__file__).read_text(encoding="utf-8"))
    docs: dict[str, dict[str, str]] = {}
    for node in tree.body:
        if not (isinstance(node, ast.ClassDef) and node.name in scene_types):
            continue
        fields = docs.setdefault(node.name, {})
        for above, stmt in zip(node.body, node.body[1:], strict=False):
            if (
                isinstance(above, ast.AnnAssign)
                and isinstance(above.target, ast.Name)
                and isinstance(stmt, ast.Expr)
                and isinstance(stmt.value, ast.Constant)
                and isinstance(stmt.value.value, str)
            ):
                fields[above.target.id] = inspect.cleandoc(stmt.value.value)
    return docs


def _is_scene_type(value: object) -> bool:
    return dataclasses.is_dataclass(value) and getattr(value, "__module__", "") == model.__name__


def _bounds_text(prop: dict[str, Any]) -> str:
    """'[16, 16384]', '(0, 240]', 'each in [0, 1]' or '' from a property's JSON-schema bounds."""
    if any(k in prop for k in ("minimum", "maximum", "exclusiveMinimum", "exclusiveMaximum")):
        low = _bound(prop, "minimum", "[") or _bound(prop, "exclusiveMinimum", "(") or "(-inf"
        high = _bound(prop, "maximum", "]") or _bound(prop, "exclusiveMaximum", ")") or "inf)"
        return f"{low}, {high}"
    for option in prop.get("anyOf", []):  # a value or null
        if option.get("type") != "null":
            return _bounds_text(option)
    items = prop.get("prefixItems") or ([prop["items"]] if "items" in prop else [])
    texts = {_bounds_text(item) for item in items}
    if len(texts) == 1 and (text := texts.pop()):
        return text if text.startswith("each") else f"each {text.replace('each ', '')}"
    return ""


def _bound(prop: dict[str, Any], key: str, bracket: str) -> str:
    if key not in prop:
        return ""
    value = prop[key]
    text = str(value) if isinstance(value, int) else f"{value:g}"
    return f"{bracket}{text}" if bracket in "[(" else f"{text}{bracket}"
