"""Images a scene names (height map, textures), opened within bounds before any pixel is decoded.

Pillow reads an image's header when it is opened and its pixels only when they are asked for, so
the size a file claims is checked first: an 86 KB PNG that says 9400x9400 is refused before it can
allocate gigabytes. Larger than the renderer can use is refused, not downsampled (a PNG cannot be
decoded at a reduced size, so downsampling would need the full decode first); a JPEG is the
exception: its decoder scales by 1/2, 1/4 or 1/8 while decoding (Image.draft), in bounded memory.
Every failure is one SceneError naming the scene field and the path.
"""

from __future__ import annotations

import os
import stat
import struct
import typing
import warnings
import zlib

import numpy as np
from PIL import Image

from renderer.errors import SceneError

MAX_SIDE = 8192  # pixels on a side: a long strip may be wider than the total allows square
MAX_PIXELS = 4096 * 4096  # 64 MB as RGBA: every image the renderer uses fits, with room
MAX_FILE_BYTES = 256 << 20  # an image file bigger than this is not an image a scene needs


def open_image(path: str, field: str) -> Image.Image:
    """The image at path with only its header read, its claimed size within the limits."""
    try:
        info = os.stat(path)
    except (OSError, ValueError) as exc:
        raise SceneError(f"{field}: cannot read '{path}': {_reason(exc)}") from None
    if not stat.S_ISREG(info.st_mode):
        raise SceneError(f"{field}: '{path}' is not a regular file")
    if info.st_size > MAX_FILE_BYTES:
        raise SceneError(f"{field}: '{path}' is {info.st_size >> 20} MB; at most 256 MB")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error", Image.DecompressionBombWarning)
            image = Image.open(path)
    except Exception as exc:  # Pillow's plug-ins raise what they like for a corrupt header
        raise SceneError(f"{field}: cannot read '{path}': {_reason(exc)}") from None
    width, height = image.size
    if image.format == "JPEG" and (width > MAX_SIDE or width * height > MAX_PIXELS):
        scale = max(width / MAX_SIDE, (width * height / MAX_PIXELS) ** 0.5, height / MAX_SIDE)
        # draft picks the largest reduction that stays at least this size: half the target
        image.draft(image.mode, (int(width / scale / 2), int(height / scale / 2)))
        width, height = image.size
    if width > MAX_SIDE or height > MAX_SIDE or width * height > MAX_PIXELS:
        image.close()
        raise SceneError(
            f"{field}: '{path}' is {width}x{height} pixels; images may have at most"
            f" {MAX_SIDE} on a side and {MAX_PIXELS // (1 << 20)} Mpixels (4096x4096)"
        )
    return image


def require_square(image: Image.Image, path: str, field: str, least: int = 4) -> None:
    """A height map is square (its grid is), and at least `least` texels a side."""
    if image.width != image.height or image.width < least:
        raise SceneError(
            f"{field}: '{path}' is {image.width}x{image.height};"
            f" a height map must be square, at least {least}x{least}"
        )


def check_heights(image: Image.Image, path: str, field: str) -> None:
    """A height map of 32-bit integers (0 to 65535, as 16-bit data) or floats (0 to 1) holds
    heights in that range: beyond it they would be clipped to a plateau (or, as floats taken
    for 8-bit data, to flat land)."""
    if image.mode not in ("F", "I"):
        return
    top = 1.0 if image.mode == "F" else 65535.0
    low, high = typing.cast(tuple[float, float], image.getextrema())  # one band: (min, max)
    if low < 0 or high > top or high != high:  # (NaN: not in order with anything)
        kind = "a float" if image.mode == "F" else "an integer"
        raise SceneError(
            f"{field}: '{path}' holds heights from {low:g} to {high:g}; {kind} height map's must"
            f" be from 0 to {top:g}"
        )


def verify_image(image: Image.Image, path: str, field: str) -> None:
    """The whole file checked, so that a truncated or damaged one is refused with the scene's
    line when the scene is loaded, not part-way into a render: a PNG by check_png (its chunks,
    their CRCs and its inflated image data, a few ms for the bundled images where decoding
    them takes 95); any other format, whose verify checks little, decoded. A PNG cannot be used
    after this; any other image is then decoded."""
    try:
        if image.format == "PNG":
            image.close()
            with open(path, "rb") as file:
                check_png(file.read())
        else:
            with warnings.catch_warnings():
                warnings.simplefilter("error", Image.DecompressionBombWarning)
                image.load()
    except Exception as exc:  # Pillow raises OSError, SyntaxError, struct.error, …
        raise SceneError(f"{field}: cannot read '{path}': {_reason(exc)}") from None


# PNG: samples per pixel by colour type, and the Adam7 passes as (x0, y0, dx, dy).
_SAMPLES = {0: 1, 2: 3, 3: 1, 4: 2, 6: 4}
_ADAM7 = (
    (0, 0, 8, 8), (4, 0, 8, 8), (0, 4, 4, 8), (2, 0, 4, 4), (0, 2, 2, 4), (1, 0, 2, 2), (0, 1, 1, 2)
)  # fmt: skip


def check_png(data: bytes) -> None:
    """Raise ValueError unless a PNG's pixels can all be decoded, as Pillow (the renderer's
    reader) decodes them: every chunk up to the end of the image data whole with its CRC, the
    header (IHDR) before the image data, the image data one run of IDAT chunks and a deflate
    stream that inflates to every row the header implies, each row's filter type a known one.
    Checked without unfiltering (which is most of a decode). Past the image data Pillow reads
    only what follows: a chunk cut inside its data is refused; a missing IEND, a cut header or
    CRC, a bad CRC there are taken."""
    if data[:8] != b"\x89PNG\r\n\x1a\n":
        raise ValueError("not a PNG file")
    idat: list[bytes] = []
    header, at, ended = None, 8, False  # ended: a chunk has followed the image data
    while at < len(data):
        if at + 8 > len(data):
            if idat:
                break
            raise ValueError("the file ends inside a chunk (truncated)")
        length, kind = struct.unpack(">I4s", data[at : at + 8])
        name = kind.decode("latin-1")
        ended = ended or (bool(idat) and kind != b"IDAT")
        end = at + 12 + length
        if end - 4 > len(data):
            raise ValueError(f"the file ends inside its {name} chunk (truncated)")
        body = data[at + 8 : end - 4]
        if not ended and zlib.crc32(kind + body) != int.from_bytes(data[end - 4 : end], "big"):
            raise ValueError(f"its {name} chunk is damaged (bad CRC)")
        if kind == b"IHDR" and header is None:
            header = struct.unpack(">IIBBBBB", body[:13])
        elif kind == b"IDAT":
            if header is None:
                raise ValueError("its image data comes before its header (IHDR)")
            if ended:
                raise ValueError("its image data is split by another chunk")
            idat.append(body)
        elif kind == b"IEND":
            break
        at = end
    if header is None or not idat:
        raise ValueError("it has no image header or no image data")
    width, height, depth, colour, _, _, interlaced = header
    bits = depth * _SAMPLES.get(colour, 1)
    passes = _ADAM7 if interlaced else ((0, 0, 1, 1),)
    rows = []  # (count, bytes with the filter byte) of each pass that has pixels
    for x0, y0, dx, dy in passes:
        w, h = -(-(width - x0) // dx), -(-(height - y0) // dy)
        if w > 0 and h > 0:
            rows.append((h, 1 + (w * bits + 7) // 8))
    expected = sum(h * size for h, size in rows)
    inflate = zlib.decompressobj()
    try:
        pixels = inflate.decompress(b"".join(idat), expected)  # what follows is never read
    except zlib.error as exc:
        raise ValueError(f"its image data is damaged ({exc})") from None
    if len(pixels) < expected:
        raise ValueError(f"its image data ends early ({len(pixels)} of {expected} bytes)")
    start = 0
    for h, size in rows:
        filters = np.frombuffer(pixels, np.uint8, h * size, start)[::size]
        if int(filters.max()) > 4:
            raise ValueError(f"its image data is damaged (a row's filter type is {filters.max()})")
        start += h * size


def load_image(path: str, field: str) -> Image.Image:
    """The image at path, decoded, after open_image's checks; any decoder error is one line."""
    image = open_image(path, field)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error", Image.DecompressionBombWarning)
            image.load()
    except Exception as exc:  # truncated data, a bad CRC, a decoder's own limits, …
        image.close()
        raise SceneError(f"{field}: cannot decode '{path}': {_reason(exc)}") from None
    return image


def _reason(exc: BaseException) -> str:
    if isinstance(exc, OSError) and exc.strerror:
        return exc.strerror
    return " ".join(str(exc).split()) or type(exc).__name__
