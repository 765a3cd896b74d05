"""A sweep's dataset index: one JSON line per variant (its values, overrides, output, manifest
and status), written whole and atomically after every run of `variants --index`, so a resumed
sweep's index says which variants are complete."""

from __future__ import annotations

import json
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from renderer.batch.jobs import Result
from renderer.batch.variants import Variant
from renderer.output import manifest
from renderer.output.commit import commit, temporary_holding
from renderer.output.formats import manifest_path, resolve_output


def index_line(variant: Variant, result: Result) -> dict[str, Any]:
    output = resolve_output(variant.output)
    record = manifest.read(manifest_path(output)) or {}
    return {
        "index": variant.index,
        "label": variant.label,
        "values": variant.values,
        "overrides": list(variant.overrides),
        "output": str(output),
        "folder": str(output.parent),
        "manifest": str(manifest_path(output)),
        "status": result.status,  # this run's: ok, skipped (complete already), failed
        "complete": bool(record.get("complete")),
        "pass": record.get("pass"),
        "error": result.error,
    }


def write_index(path: Path, variants: Iterable[Variant], results: Iterable[Result]) -> None:
    lines = [index_line(v, r) for v, r in zip(variants, results, strict=True)]
    data = "".join(json.dumps(line) + "\n" for line in lines).encode()
    commit([(temporary_holding(path, data), path)])
