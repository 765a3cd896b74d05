"""16-bit PNGs, grey or RGB, written and read here: Pillow writes 16-bit grey but not 16-bit RGB,
and reads 16-bit RGB as 8 bits. Each row unfiltered (filter type 0), so a file is a function of
its values and the compression level alone."""

from __future__ import annotations

import struct
import zlib

import numpy as np

from renderer.errors import OutputError

_SIGNATURE = b"\x89PNG\r\n\x1a\n"
_COLOUR_TYPES = {1: 0, 3: 2}  # channels → PNG colour type: grey, RGB


def _chunk(kind: bytes, data: bytes) -> bytes:
    body = kind + data
    return struct.pack(">I", len(data)) + body + struct.pack(">I", zlib.crc32(body))


def encode_png16(values: np.ndarray, compress_level: int = 1) -> bytes:
    """H×W (grey) or H×W×3 (RGB) uint16 values as a PNG file's bytes."""
    if values.dtype != np.uint16 or values.ndim not in (2, 3):
        raise ValueError(
            f"a 16-bit PNG takes H×W or H×W×3 uint16, not {values.dtype} {values.shape}"
        )
    channels = 1 if values.ndim == 2 else values.shape[2]
    if channels not in _COLOUR_TYPES:
        raise ValueError(f"a 16-bit PNG takes 1 or 3 channels, not {channels}")
    height, width = values.shape[:2]
    rows = values.astype(">u2").reshape(height, width * channels).view(np.uint8)
    raw = np.column_stack([np.zeros(height, np.uint8), rows]).tobytes()  # filter 0 a row
    header = struct.pack(">IIBBBBB", width, height, 16, _COLOUR_TYPES[channels], 0, 0, 0)
    return b"".join(
        [
            _SIGNATURE,
            _chunk(b"IHDR", header),
            _chunk(b"IDAT", zlib.compress(raw, compress_level)),
            _chunk(b"IEND", b""),
        ]
    )


def decode_png16(data: bytes, name: str = "PNG") -> np.ndarray:
    """encode_png16's inverse (unfiltered 16-bit grey or RGB, as cappa writes them)."""
    if not data.startswith(_SIGNATURE):
        raise OutputError(f"{name}: not a PNG file")
    at, idat, header = len(_SIGNATURE), [], b""
    while at + 8 <= len(data):
        length, kind = struct.unpack(">I4s", data[at : at + 8])
        body = data[at + 8 : at + 8 + length]
        at += 12 + length
        if kind == b"IHDR":
            header = body
        elif kind == b"IDAT":
            idat.append(body)
    if len(header) != 13:
        raise OutputError(f"{name}: a PNG without its header")
    width, height, depth, colour, _, _, interlace = struct.unpack(">IIBBBBB", header)
    channels = {0: 1, 2: 3}.get(colour)
    if depth != 16 or channels is None or interlace:
        raise OutputError(f"{name}: not a 16-bit grey or RGB PNG as cappa writes them")
    raw = np.frombuffer(zlib.decompress(b"".join(idat)), np.uint8)
    rows = raw.reshape(height, 1 + width * channels * 2)
    if np.any(rows[:, 0]):
        raise OutputError(f"{name}: filtered rows (cappa writes its 16-bit PNGs unfiltered)")
    values = rows[:, 1:].copy().view(">u2").astype(np.uint16)
    return values.reshape(height, width) if channels == 1 else values.reshape(height, width, 3)
