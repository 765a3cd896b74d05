"""The resolved scene as a scene file (`cappa config`): what cappa writes, its own loader reads
back to the same scene, on this machine or another.

Two things would break that round trip. Text that looks like something else: cappa reads YAML
1.2 numbers (`1e3`, `0o17`), which PyYAML's YAML 1.1 dumper leaves unquoted, so every string but
a plain word or path is quoted. And where the assets are: the resolved paths are this machine's,
so an asset in the scene file's folder is written relative to it (as a scene file would name it)
and a bundled one by its bundled name; only one found elsewhere keeps its absolute path.
"""

from __future__ import annotations

import dataclasses
import json
import os
import re
from pathlib import Path
from typing import Any

import yaml

from renderer.resources import ASSETS_DIR
from renderer.scene.assets import KeyPath, map_assets
from renderer.scene.model import Scene

_PLAIN = re.compile(r"[A-Za-z_][A-Za-z0-9_./-]*")  # a word or a path: text in any YAML
_WORDS = {"yes", "no", "y", "n", "on", "off", "true", "false", "null", "nan", "inf"}


class _Dumper(yaml.SafeDumper):
    """PyYAML's safe dumper, quoting every string that is not plainly text."""


def _text(dumper: yaml.SafeDumper, value: str) -> yaml.ScalarNode:
    plain = _PLAIN.fullmatch(value) is not None and value.lower() not in _WORDS
    style = None if plain else "'"
    return dumper.represent_scalar("tag:yaml.org,2002:str", value, style=style)


_Dumper.add_representer(str, _text)


def portable_assets(scene: Scene, scene_dir: Path | str | None) -> Scene:
    """The scene with each asset named as a scene file in `scene_dir` would name it: relative
    to that folder where it is inside it, else by its bundled name, else its absolute path."""
    folders = [Path(scene_dir).resolve()] if scene_dir else []
    folders.append(ASSETS_DIR.resolve())

    def name(path: str, _: KeyPath) -> str:
        full = Path(path).resolve()
        for folder in folders:
            if full.is_relative_to(folder):
                return os.path.relpath(full, folder)
        return path

    return map_assets(scene, name)


def scene_yaml(scene: Scene, scene_dir: Path | str | None = None) -> str:
    """The resolved scene as YAML that loads back to it (beside the scene file, or anywhere for
    a scene whose assets are bundled)."""
    data: dict[str, Any] = json.loads(
        json.dumps(dataclasses.asdict(portable_assets(scene, scene_dir)))
    )
    return yaml.dump(data, Dumper=_Dumper, sort_keys=False, allow_unicode=True)
