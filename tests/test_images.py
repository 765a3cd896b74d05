"""Images a scene names: their header checked before any pixel is decoded, every failure one line
naming the scene field and the path."""

from __future__ import annotations

import os
import tracemalloc
import zlib

import numpy as np
import pytest
from PIL import Image

from renderer.batch.jobs import SceneSource
from renderer.errors import SceneError
from renderer.frame.terrain_data import read_heightmap
from renderer.gl.textures import read_rgba
from renderer.scene.images import MAX_PIXELS, MAX_SIDE, load_image, open_image
from renderer.scene.load import load_scene_text
from tests.pngs import png_claiming

FIELDS = {  # every image field of a scene, as an override pointing it at `path`
    "terrain.heightmap": "terrain.heightmap={path}",
    "terrain.textures[1]": "terrain.textures=[terrain_low.png, {path}]",
    "balloons.envelope_textures[2]": "balloons.envelope_textures=[a, b, {path}, c, d]",
    "balloons.basket_texture": "balloons.basket_texture={path}",
}


@pytest.fixture(scope="module")
def bomb(tmp_path_factory):
    """86 KB of PNG that decodes to 9400x9400 (88 MB grey, 350 MB as RGBA)."""
    path = png_claiming(tmp_path_factory.mktemp("img") / "bomb.png", 9400, 9400)
    assert path.stat().st_size < 100_000
    return path


def _load_error(field: str, path) -> str:
    for name in "abcd":  # the other envelope textures: valid ones
        Image.new("RGB", (8, 8)).save(path.parent / name, format="PNG")
    item = FIELDS[field].format(path=path)
    with pytest.raises(SceneError) as info:
        load_scene_text("", [item], source="s.yaml", base_dir=path.parent)
    message = str(info.value)
    assert "\n" not in message and f"{field}: " in message and str(path) in message, message
    return message


@pytest.mark.parametrize("field", FIELDS)
def test_an_image_claiming_too_many_pixels_is_refused_from_its_header(bomb, field):
    tracemalloc.start()
    message = _load_error(field, bomb)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert "9400x9400 pixels" in message and peak < 20_000_000  # nothing decoded


@pytest.mark.parametrize("size", [(MAX_SIDE + 1, 16), (16, MAX_SIDE + 1), (4097, 4097)])
def test_the_limits_are_per_side_and_per_image(tmp_path, size):
    path = png_claiming(tmp_path / "wide.png", *size, rows=1)
    with pytest.raises(SceneError, match=f"{size[0]}x{size[1]} pixels"):
        open_image(str(path), "terrain.heightmap")


def test_the_readers_check_the_header_too_and_name_their_field(bomb):
    with pytest.raises(SceneError, match=r"^terrain\.heightmap: .* 9400x9400"):
        read_heightmap(str(bomb))
    with pytest.raises(SceneError, match=r"^terrain\.textures\[1\]: .* 9400x9400"):
        read_rgba(str(bomb), "terrain.textures[1]")


def _broken(tmp_path, kind: str):
    good = tmp_path / "good.png"
    Image.fromarray(np.random.default_rng(1).integers(0, 255, (64, 64), np.uint8)).save(good)
    data = bytearray(good.read_bytes())
    path = tmp_path / f"{kind}.png"
    if kind == "truncated":
        data = data[: len(data) // 2]
    elif kind == "bad-crc":
        data[100] ^= 0xFF
    elif kind == "not-an-image":
        data = b"seed: 1\n"
    elif kind == "empty":
        data = b""
    elif kind == "bad-header":
        data = data[:16] + b"\xff" * 8 + data[24:]  # width and height 0xffffffff
    path.write_bytes(bytes(data))
    return path


@pytest.mark.parametrize("kind", ["truncated", "bad-crc", "not-an-image", "empty", "bad-header"])
def test_a_broken_image_is_one_line_naming_the_field_and_the_path(tmp_path, kind):
    path = _broken(tmp_path, kind)
    for field in ("terrain.heightmap", "balloons.basket_texture"):
        with pytest.raises(SceneError) as info:
            load_image(str(path), field).close()
        message = str(info.value)
        assert message.startswith(f"{field}: ") and str(path) in message and "\n" not in message
    # and when the scene is loaded (validate, or before a render starts), with the override
    assert _load_error("terrain.textures[1]", path).startswith("override ")


def test_a_relative_path_on_the_command_line_is_from_the_current_folder(tmp_path, monkeypatch):
    here, scene_folder = tmp_path / "here", tmp_path / "scenes"
    here.mkdir()
    scene_folder.mkdir()
    Image.new("RGB", (8, 8), (10, 20, 30)).save(here / "wicker.png")
    Image.new("RGB", (8, 8)).save(scene_folder / "beside.png")
    monkeypatch.chdir(here)
    text = "balloons: {basket_texture: beside.png}\n"
    from_file = load_scene_text(text, source="s.yaml", base_dir=scene_folder)
    assert from_file.balloons.basket_texture == str(scene_folder / "beside.png")  # the file's
    given = load_scene_text(text, ["balloons.basket_texture=wicker.png"], "s.yaml", scene_folder)
    assert given.balloons.basket_texture == str(here / "wicker.png")  # the command line's
    with pytest.raises(SceneError, match="file not found: 'wicker.png'"):
        load_scene_text("balloons: {basket_texture: wicker.png}", [], "s.yaml", scene_folder)
    # a job carries the folder it was given in: a worker elsewhere finds the same file
    (scene_folder / "s.yaml").write_text(text)
    job = SceneSource.from_path(scene_folder / "s.yaml", ["balloons.basket_texture=wicker.png"])
    monkeypatch.chdir(tmp_path)
    assert job.load().balloons.basket_texture == str(here / "wicker.png")


@pytest.mark.parametrize("kind", ["JPEG", "WEBP", "BMP", "TIFF"])
def test_a_truncated_image_of_any_format_is_refused_at_load(tmp_path, kind):
    pixels = np.random.default_rng(2).integers(0, 255, (64, 64, 3), np.uint8)
    whole = tmp_path / f"whole.{kind.lower()}"
    Image.fromarray(pixels).save(whole, format=kind)
    data = whole.read_bytes()
    cut = tmp_path / f"cut.{kind.lower()}"
    cut.write_bytes(data[: len(data) * 2 // 3])
    assert load_scene_text("", [f"terrain.heightmap={whole}"], "s.yaml")  # whole: fine
    message = _load_error("terrain.heightmap", cut)
    assert message.startswith("override ") and "cannot read" in message, message


def test_a_file_damaged_in_place_after_a_good_load_is_refused_at_the_next(tmp_path):
    """A process remembers the files it has checked whole (a sweep loads the same assets for
    every variant): a file rewritten since, even to the same size, is checked again."""
    pixels = np.random.default_rng(3).integers(0, 255, (64, 64, 3), np.uint8)
    path = tmp_path / "texture.png"
    Image.fromarray(pixels).save(path)
    data = bytearray(path.read_bytes())
    assert load_scene_text("", [f"terrain.textures=[terrain_low.png, {path}]"], "s.yaml")
    data[len(data) // 2] ^= 0xFF  # same size, a byte of the image data flipped
    path.write_bytes(bytes(data))
    message = _load_error("terrain.textures[1]", path)
    assert message.startswith("override ") and "cannot read" in message, message


def test_what_is_not_a_file_is_said_to_be_so_not_missing(tmp_path):
    fifo = tmp_path / "fifo.png"
    os.mkfifo(fifo)
    (tmp_path / "folder.png").mkdir()
    for name in ("fifo.png", "folder.png"):  # relative: beside the scene, as a scene names them
        with pytest.raises(SceneError, match=f"'{tmp_path / name}' is not a regular file"):
            load_scene_text("", [f"terrain.heightmap={name}"], source="s.yaml", base_dir=tmp_path)


def test_a_1024_height_map_is_within_the_limits(tmp_path):
    path = tmp_path / "h.png"
    Image.fromarray(np.full((1024, 1024), 30000, np.uint16)).save(path)
    heights = read_heightmap(str(path))
    assert heights.shape == (1024, 1024) and abs(float(heights.mean()) - 30000 / 65535) < 1e-6
    assert MAX_PIXELS >= 4096 * 4096


def test_a_jpeg_beyond_the_limits_is_decoded_at_a_reduced_scale(tmp_path):
    path = tmp_path / "big.jpg"
    Image.new("RGB", (MAX_SIDE + 1808, 1024), (200, 120, 40)).save(path, quality=50)
    image = load_image(str(path), "terrain.textures[0]")
    assert image.size == (5000, 512)  # the decoder's own 1/2 scale: never decoded at full size
    assert np.abs(np.asarray(image, dtype=int) - (200, 120, 40)).max() < 8


@pytest.mark.parametrize("size", [(64, 32), (2, 2)])
def test_a_height_map_must_be_square_and_not_tiny_which_its_header_says(tmp_path, size):
    path = png_claiming(tmp_path / "odd.png", *size)
    assert "must be square, at least 4x4" in _load_error("terrain.heightmap", path)
    with pytest.raises(SceneError, match="must be square"):
        read_heightmap(str(path))


def test_the_envelope_texture_array_has_a_budget_in_all(tmp_path):
    path = png_claiming(tmp_path / "env.png", 4096, 4096, rows=1)  # each one within the limits
    names = ", ".join([str(path)] * 5)
    # 5 x 16 Mpixels: 80 > 64
    with pytest.raises(SceneError, match="5 layers of 4096x4096 are more than 64 Mpixels"):
        load_scene_text("", [f"balloons.envelope_textures=[{names}]"])


def _chunks(data: bytes) -> list[tuple[bytes, bytes]]:
    """A PNG's chunks as (type, data)."""
    chunks, at = [], 8
    while at < len(data):
        length = int.from_bytes(data[at : at + 4], "big")
        chunks.append((data[at + 4 : at + 8], data[at + 8 : at + 8 + length]))
        at += 12 + length
    return chunks


def _png(chunks: list[tuple[bytes, bytes]]) -> bytes:
    """A PNG of these chunks, each with its right CRC."""
    out = [b"\x89PNG\r\n\x1a\n"]
    for kind, body in chunks:
        crc = zlib.crc32(kind + body).to_bytes(4, "big")
        out.append(len(body).to_bytes(4, "big") + kind + body + crc)
    return b"".join(out)


def _with_pixels(chunks, raw: bytes) -> list[tuple[bytes, bytes]]:
    """The chunks with their image data replaced by `raw` (already deflated, or not)."""
    return [c for c in chunks if c[0] != b"IDAT"][:-1] + [(b"IDAT", raw), (b"IEND", b"")]


@pytest.mark.slow
@pytest.mark.parametrize("interlace", [False, True])
@pytest.mark.parametrize("mode", ["L", "RGB", "RGBA", "I;16", "P", "1"])
def test_a_png_whose_image_data_is_damaged_under_good_crcs_is_refused_at_load(
    tmp_path, mode, interlace
):
    """verify() checks a PNG's chunks and CRCs, not its deflate stream: a file whose pixels cannot
    be decoded passed validate and failed at render start. Each damage is made with right CRCs."""
    ramp = np.add.outer(np.arange(37), 3 * np.arange(53)) % 256  # compressible: Huffman-coded
    image = Image.fromarray(ramp.astype(np.uint8)).convert(mode)
    whole = tmp_path / "whole.png"
    image.save(whole, interlace=interlace) if mode != "I;16" else image.save(whole)
    chunks = _chunks(whole.read_bytes())
    raw = zlib.decompress(b"".join(body for kind, body in chunks if kind == b"IDAT"))
    assert load_scene_text("", [f"terrain.textures=[terrain_low.png, {whole}]"], "s.yaml")
    bad_filter = bytearray(raw)
    bad_filter[0] = 9  # the first row's filter type
    stream = zlib.compress(raw)
    damaged = {
        "cut": stream[: len(stream) // 2],  # the deflate stream cut short
        "short": zlib.compress(raw[:-5]),  # a whole stream, five bytes too few
        "filter": zlib.compress(bytes(bad_filter)),
        "not-deflate": raw[:40],
    }
    for name, data in damaged.items():
        path = tmp_path / f"{name}.png"
        path.write_bytes(_png(_with_pixels(chunks, data)))
        with pytest.raises((OSError, SyntaxError)):  # what the renderer meets: its decode fails
            Image.open(path).load()
        message = _load_error("terrain.textures[1]", path)
        assert message.startswith("override ") and "cannot read" in message, (name, message)
        assert "image data" in message, (name, message)
    # The image data split by another chunk, or before the header: Pillow stops, or cannot load.
    text = (b"tEXt", b"Comment\x00x")
    header, idat = chunks[0], [c for c in chunks if c[0] == b"IDAT"]
    body = b"".join(c[1] for c in idat)
    misplaced = {
        "split": [header, (b"IDAT", body[:9]), text, (b"IDAT", body[9:]), (b"IEND", b"")],
        "before-header": [(b"IDAT", body), header, (b"IEND", b"")],
    }
    for name, layout in misplaced.items():
        path = tmp_path / f"{name}.png"
        path.write_bytes(_png(layout))
        with pytest.raises((OSError, SyntaxError)):
            Image.open(path).load()
        assert "image data" in _load_error("terrain.textures[1]", path), name
    # Bytes of the stream overwritten: refused at load exactly where Pillow cannot decode it.
    for at in range(2, len(stream) - 4, max(1, len(stream) // 9)):
        path = tmp_path / f"garbled{at}.png"
        garbled = stream[:at] + bytes(b ^ 0x5A for b in stream[at : at + 6]) + stream[at + 6 :]
        path.write_bytes(_png(_with_pixels(chunks, garbled)))
        try:
            Image.open(path).load()
            decodes = True
        except Exception:
            decodes = False
        item = f"terrain.textures=[terrain_low.png, {path}]"
        if decodes:
            assert load_scene_text("", [item], "s.yaml"), at
        else:
            assert "cannot read" in _load_error("terrain.textures[1]", path), at


def test_a_png_that_decoders_take_is_taken(tmp_path):
    """No closing IEND after whole image data (or one cut short), data after IEND, the stream
    split over many IDAT chunks, ancillary chunks (first, or with a bad CRC after the image
    data): Pillow decodes each, so the scene loads with it."""
    rng = np.random.default_rng(4)
    whole = tmp_path / "whole.png"
    Image.fromarray(rng.integers(0, 255, (40, 30, 3), np.uint8)).save(whole, optimize=False)
    chunks = _chunks(whole.read_bytes())
    stream = b"".join(body for kind, body in chunks if kind == b"IDAT")
    split = [c for c in chunks if c[0] not in (b"IDAT", b"IEND")]
    split += [(b"IDAT", stream[i : i + 7]) for i in range(0, len(stream), 7)]
    text = (b"tEXt", b"Comment\x00hello")
    after = _png([*chunks[:-1], text, chunks[-1]])
    crc = after.index(b"tEXt") + 4 + len(text[1])  # the text chunk's CRC, after the image data
    variants = {
        "no-iend": _png(chunks[:-1]),
        "cut-in-iend": _png(chunks)[:-2],
        "cut-iend-header": _png(chunks)[:-9],
        "text-first": _png([text, *chunks]),
        "bad-crc-after-the-image": after[:crc] + bytes(4) + after[crc + 4 :],
        "after-iend": _png(chunks) + b"trailing bytes",
        "split": _png([*split, (b"IEND", b"")]),
        "text": _png([chunks[0], (b"tEXt", b"Comment\x00hello"), *chunks[1:]]),
    }
    for name, data in variants.items():
        path = tmp_path / f"{name}.png"
        path.write_bytes(data)
        assert np.array_equal(np.asarray(Image.open(path)), np.asarray(Image.open(whole))), name
        scene = load_scene_text("", [f"balloons.basket_texture={path}"], "s.yaml")
        assert scene.balloons.basket_texture == str(path)


def test_a_float_or_32_bit_height_map_is_read_as_its_heights_or_refused(tmp_path):
    """A float TIFF (mode F, 0 to 1) was read through an 8-bit conversion: all zeros, flat land,
    and validate said ok; a 32-bit one beyond 16 bits was clipped to a plateau."""
    y, x = np.mgrid[0:64, 0:64]
    heights = (np.sin(x / 9) * np.cos(y / 7) * 0.5 + 0.5).astype(np.float32)
    made = {
        "float": Image.fromarray(heights, mode="F"),
        "int": Image.fromarray((heights * 65535).astype(np.int32), mode="I"),
    }
    for name, image in made.items():
        path = tmp_path / f"{name}.tif"
        image.save(path)
        assert load_scene_text("", [f"terrain.heightmap={path}"], "s.yaml")
        assert np.abs(read_heightmap(str(path)) - heights).max() < 2e-5, name
    beyond = {
        "metres": Image.fromarray(heights * 812, mode="F"),
        "negative": Image.fromarray(heights - 0.5, mode="F"),
        "32-bit": Image.fromarray((heights * 300000).astype(np.int32), mode="I"),
    }
    for name, image in beyond.items():
        path = tmp_path / f"{name}.tif"
        image.save(path)
        message = _load_error("terrain.heightmap", path)
        assert message.startswith("override ") and "height map's must be from 0" in message, name
