"""Asset fields are marked once, in the dataclasses: loading resolves them and manifests hash them
by content, a new one included with nothing else to change."""

from __future__ import annotations

import dataclasses
import shutil
from pathlib import Path

import pytest

from renderer.errors import SceneError
from renderer.output import manifest
from renderer.scene.assets import asset_values, map_assets
from renderer.scene.load import load_scene_text
from renderer.scene.model import Asset, Scene, scene_type


@scene_type
class Trial:
    """A throwaway part with new asset fields of both shapes, and a plain string beside them."""

    name: str = "trial"
    decal: Asset = "a.png"
    decals: tuple[Asset, ...] = ("a.png", "b.png")
    label: str = "a.png"  # a string, not a file


def test_a_new_asset_field_is_hashed_by_content_not_by_path(tmp_path):
    for folder in ("one", "two"):
        (tmp_path / folder).mkdir()
        (tmp_path / folder / "a.png").write_bytes(b"first")
        (tmp_path / folder / "b.png").write_bytes(b"second")

    def trial(folder: str, **changes) -> Trial:
        return map_assets(Trial(**changes), lambda name, _: str(tmp_path / folder / name))

    one, two = trial("one"), trial("two")
    assert one.label == "a.png" and one.decals[1] == str(tmp_path / "one" / "b.png")
    assert one.decal != two.decal  # different paths ...
    assert manifest.scene_hash(one) == manifest.scene_hash(two)  # ... the same contents
    assert manifest.input_files(one) == [one.decal, *one.decals]
    (tmp_path / "two" / "b.png").write_bytes(b"changed")  # one file of the tuple, same size
    assert manifest.scene_hash(one) != manifest.scene_hash(two)
    assert manifest.scene_hash(one) != manifest.scene_hash(trial("one", label="b.png"))


def test_every_image_field_of_the_scene_is_marked_as_an_asset():
    """A str field whose default names a file is an asset (else it would be hashed by path)."""
    marked = set(asset_values(Scene()))
    strings: list[str] = []

    def walk(obj):
        for f in dataclasses.fields(obj):
            value = getattr(obj, f.name)
            if dataclasses.is_dataclass(value):
                walk(value)
            values = value if isinstance(value, tuple) else (value,)
            strings.extend(v for v in values if isinstance(v, str))

    walk(Scene())
    files = {s for s in strings if s.lower().endswith((".png", ".jpg", ".jpeg", ".exr"))}
    assert files and files == marked


def test_loading_resolves_each_asset_and_names_the_key_of_a_missing_one(tmp_path):
    assert all(
        Path(p).is_absolute() and Path(p).is_file() for p in asset_values(load_scene_text(""))
    )
    names = "[envelope_0.png, envelope_1.png, nowhere.png, envelope_3.png, envelope_4.png]"
    where = r"s\.yaml:2: balloons\.envelope_textures\[2\]: file not found: 'nowhere\.png'"
    with pytest.raises(SceneError, match=where):
        load_scene_text(f"balloons:\n  envelope_textures: {names}\n", source="s.yaml")


def test_a_scene_hash_follows_the_contents_of_its_textures(tmp_path):
    bundled = load_scene_text("")
    shutil.copy(bundled.balloons.basket_texture, tmp_path / "basket.png")
    text = "balloons: {basket_texture: basket.png}\n"
    copied = load_scene_text(text, base_dir=tmp_path)
    assert copied.balloons.basket_texture == str(tmp_path / "basket.png")
    assert manifest.scene_hash(copied) == manifest.scene_hash(bundled)  # the same bytes
    (tmp_path / "basket.png").write_bytes((tmp_path / "basket.png").read_bytes() + b"\0")
    assert manifest.scene_hash(load_scene_text(text, base_dir=tmp_path)) != manifest.scene_hash(
        bundled
    )
