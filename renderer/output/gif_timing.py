"""A GIF's frame delays, set so that it plays at the clip's frame rate on average.

A GIF gives each frame a delay in hundredths of a second, so 30 fps (3.33 cs) cannot be one
delay: 3 cs plays at 33 fps, 4 cs at 25. Frame k is shown from round(100·k / fps) cs on, so the
delays are the steps between those times (30 fps: 3, 4, 3, 3, 4, 3, …), and after any frame the
GIF is less than half a hundredth of a second off the clip. Whichever ffmpeg encoded it, the
delays are written here. (Browsers show a delay under 2 cs as 10 cs: above 50 fps a GIF plays
slower there; cli/main.py warns.)
"""

from __future__ import annotations

import math
from pathlib import Path

MAX_PLAYED_FPS = 50.0  # a delay of 2 cs; browsers play shorter ones as 10 cs


def delays(frames: int, fps: float) -> list[int]:
    """Each frame's delay in hundredths of a second (at least 1: 0 means 'as fast as you can')."""
    shown = [math.floor(100 * k / fps + 0.5) for k in range(frames + 1)]
    return [max(1, b - a) for a, b in zip(shown, shown[1:], strict=False)]


def delay_offsets(data: bytes) -> list[int]:
    """Where each image's delay is in a GIF file: the offset of the 2-byte delay in the graphic
    control extension before it (none for an image without one)."""
    if data[:6] not in (b"GIF87a", b"GIF89a"):
        raise ValueError("not a GIF")
    pos = 13
    if data[10] & 0x80:  # a global colour table
        pos += 3 << ((data[10] & 7) + 1)
    offsets, control = [], None
    while pos < len(data):
        block = data[pos]
        if block == 0x3B:  # the trailer
            break
        if block == 0x21:  # an extension: its label, then sub-blocks
            if data[pos + 1] == 0xF9 and data[pos + 2] >= 4:
                control = pos + 4  # after 0x21 0xF9, the size and the packed byte
            pos = _skip_sub_blocks(data, pos + 2)
        elif block == 0x2C:  # an image: its descriptor, a local colour table, LZW data
            packed = data[pos + 9]
            pos += 10 + ((3 << ((packed & 7) + 1)) if packed & 0x80 else 0)
            pos = _skip_sub_blocks(data, pos + 1)  # (after the LZW minimum code size)
            if control is not None:
                offsets.append(control)
            control = None
        else:
            raise ValueError(f"not a GIF block: 0x{block:02x} at {pos}")
    return offsets


def _skip_sub_blocks(data: bytes, pos: int) -> int:
    while data[pos]:
        pos += data[pos] + 1
    return pos + 1


def set_delays(path: Path, fps: float) -> None:
    """Rewrite a finished GIF's delays in place so that it plays at `fps` on average."""
    data = bytearray(path.read_bytes())
    offsets = delay_offsets(bytes(data))
    for offset, delay in zip(offsets, delays(len(offsets), fps), strict=True):
        data[offset : offset + 2] = delay.to_bytes(2, "little")
    path.write_bytes(bytes(data))
