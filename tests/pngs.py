"""Tiny image files that claim huge or broken pixels (for the image-limit tests)."""

from __future__ import annotations

import struct
import zlib
from pathlib import Path


def _chunk(kind: bytes, data: bytes) -> bytes:
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))


def png_claiming(path: Path, width: int, height: int, rows: int | None = None) -> Path:
    """A valid 8-bit grey PNG of one colour: width x height pixels in a few KB (zeros compress
    1000:1). With `rows`, only that many rows of data follow: a truncated image."""
    pack = zlib.compressobj(9)
    row = bytes(width + 1)  # filter byte 0, then black pixels
    data = b"".join(pack.compress(row) for _ in range(height if rows is None else rows))
    data += pack.flush()
    header = struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0)
    path.write_bytes(
        b"\x89PNG\r\n\x1a\n"
        + _chunk(b"IHDR", header)
        + _chunk(b"IDAT", data)
        + _chunk(b"IEND", b"")
    )
    return path
