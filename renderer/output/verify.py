"""What an encoded file must be before it is committed: a video of the frames asked for.

ffmpeg's exit status is not taken on trust (a wrapper, a broken build or a full pipe can exit 0
having written nothing, or less). Before a video or GIF replaces anything it is checked twice:
its structure read here, in Python, without ffmpeg (an MP4's boxes: the video track's sample
count and size; a GIF's frames, decoded by Pillow), and then, for an MP4, decoded by ffmpeg
(every frame, stopping at the first error). A file that fails either is an EncoderError naming
it and what is wrong with it, and is never committed.
"""

from __future__ import annotations

import re
import struct
from pathlib import Path

from renderer.errors import EncoderError
from renderer.output import ffmpeg

MAX_MOOV = 256 << 20  # an MP4's index: ~12 bytes a frame; far more is not ours
_CONTAINERS = {b"moov", b"trak", b"mdia", b"minf", b"stbl"}


def _boxes(data: bytes) -> list[tuple[bytes, bytes]]:
    """The (type, payload) boxes in `data`, one level; a box that runs past the end ends it."""
    found, at = [], 0
    while at + 8 <= len(data):
        size, kind = struct.unpack(">I4s", data[at : at + 8])
        head = 8
        if size == 1 and at + 16 <= len(data):
            size, head = struct.unpack(">Q", data[at + 8 : at + 16])[0], 16
        elif size == 0:
            size = len(data) - at
        if size < head or at + size > len(data):
            break
        found.append((kind, data[at + head : at + size]))
        at += size
    return found


def _moov(path: Path) -> bytes | None:
    """The payload of the file's top-level moov box, or None where it has none."""
    with open(path, "rb") as f:
        while True:
            head = f.read(8)
            if len(head) < 8:
                return None
            size, kind = struct.unpack(">I4s", head)
            skip = size - 8
            if size == 1:
                skip = struct.unpack(">Q", f.read(8))[0] - 16
            elif size == 0:
                skip = -1
            if kind == b"moov":
                if not 0 <= skip <= MAX_MOOV:
                    return None
                data = f.read(skip)
                return data if len(data) == skip else None
            if skip < 0:
                return None
            f.seek(skip, 1)


def mp4_video(path: Path) -> tuple[int, int, int] | None:
    """(frames, width, height) of an MP4's first video track, read from its boxes; None where
    there is no such track."""
    moov = _moov(path)
    for kind, trak in _boxes(moov or b""):
        if kind != b"trak":
            continue
        inner = dict(_boxes(trak))
        mdia = dict(_boxes(inner.get(b"mdia", b"")))
        handler = mdia.get(b"hdlr", b"")
        if handler[8:12] != b"vide" or len(inner.get(b"tkhd", b"")) < 84:
            continue
        stbl = dict(_boxes(dict(_boxes(mdia.get(b"minf", b""))).get(b"stbl", b"")))
        stsz = stbl.get(b"stsz", b"")
        if len(stsz) < 12:
            return None
        frames = struct.unpack(">I", stsz[8:12])[0]
        width, height = struct.unpack(">II", inner[b"tkhd"][-8:])
        return frames, width >> 16, height >> 16
    return None


def gif_frames(path: Path) -> tuple[int, int, int] | None:
    """(frames, width, height) of a GIF, every frame decoded by Pillow; None if it is not one."""
    from PIL import Image

    try:
        with Image.open(path) as image:
            if image.format != "GIF":
                return None
            frames = 0
            for k in range(getattr(image, "n_frames", 1)):
                image.seek(k)
                image.load()
                frames += 1
            return frames, image.size[0], image.size[1]
    except (OSError, ValueError, SyntaxError, EOFError):
        return None


def check_video(path: Path, target: Path, frames: int, width: int, height: int) -> None:
    """Refuse (EncoderError) the encoded file at `path`, meant for `target`, unless it is a video
    of `frames` frames of `width`×`height` that decodes."""
    gif = Path(target).suffix.lower() == ".gif"
    try:
        facts = gif_frames(path) if gif else mp4_video(path)
    except OSError as exc:
        raise EncoderError(f"cannot check {target}: {exc.strerror}") from None
    if facts is None:
        size = Path(path).stat().st_size
        what = "GIF" if gif else "MP4 with a video track"
        raise EncoderError(f"ffmpeg wrote {target} as no {what} ({size} bytes); nothing replaced")
    got = (frames, width, height)
    if facts != got:
        said = f"{facts[0]} frames of {facts[1]}x{facts[2]}"
        raise EncoderError(
            f"ffmpeg wrote {target} with {said}, not {frames} of {width}x{height}; nothing replaced"
        )
    if not gif:
        _decodes(path, target, frames)


def _decodes(path: Path, target: Path, frames: int) -> None:
    """ffmpeg decodes every frame of `path` without an error."""
    command = ["-xerror", "-i", ffmpeg.url(path), "-map", "0:v:0", "-f", "null", "-"]
    status, stderr = ffmpeg.run_status(command, f"cannot check {target}")
    counted = re.findall(r"frame=\s*(\d+)", stderr)
    if status != 0 or not counted or int(counted[-1]) != frames:
        why = ffmpeg.reason(stderr, status) or f"{counted[-1] if counted else 0} frames decoded"
        raise EncoderError(f"ffmpeg wrote {target} that does not decode: {why}; nothing replaced")
