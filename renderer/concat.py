"""Join MP4 parts (shards) into one file without re-encoding: ffmpeg's concat demuxer, stream copy.

Parts must agree on codec, size, frame rate and pixel format; where they carry manifests, they
must also be the same work (scene hash, pass, cappa version) and follow each other frame by frame
in the order given. The joined file gets a manifest of its own covering all their frames.
"""

from __future__ import annotations

import itertools
import os
import re
import subprocess
import tempfile
from pathlib import Path

from . import manifest
from .errors import EncoderError, SceneError
from .sinks import temporary_beside

_STREAM_KEYS = ("codec", "size", "fps", "pix_fmt")


def stream_info(path: Path) -> dict:
    import imageio_ffmpeg

    if not path.is_file():
        raise SceneError(f"{path}: no such file")
    reader = imageio_ffmpeg.read_frames(str(path))
    try:
        meta = next(reader)
    except (RuntimeError, OSError, StopIteration) as exc:
        raise SceneError(f"{path}: not a readable video: {exc}") from None
    finally:
        reader.close()
    return {k: meta.get(k) for k in _STREAM_KEYS}


def count_frames(path: Path) -> int:
    """The video frames in an MP4, counted by copying its packets to the null muxer: no decoding
    (imageio_ffmpeg.count_frames_and_secs decodes every frame, 10× slower)."""
    import imageio_ffmpeg

    command = [
        imageio_ffmpeg.get_ffmpeg_exe(), "-hide_banner", "-i", str(path),
        "-map", "0:v:0", "-c", "copy", "-f", "null", "-",
    ]  # fmt: skip
    done = subprocess.run(command, capture_output=True, text=True)
    found = re.findall(r"frame=\s*(\d+)", done.stderr)
    if done.returncode != 0 or not found:
        raise EncoderError(f"{path}: ffmpeg could not count its frames: {done.stderr[-300:]}")
    return int(found[-1])


def check_parts(parts: list[Path]) -> list[dict | None]:
    """The parts' manifests (None where a part has none), after checking the parts fit together."""
    if len(parts) < 1:
        raise SceneError("concat: give at least one part")
    for part in parts:
        if part.suffix.lower() != ".mp4":
            raise SceneError(f"{part}: concat joins .mp4 parts")
    first = stream_info(parts[0])
    for part in parts[1:]:
        info = stream_info(part)
        for key in _STREAM_KEYS:
            if info[key] != first[key]:
                raise SceneError(
                    f"{part}: {key} {info[key]} differs from {parts[0]}'s {first[key]}; "
                    "parts must come from the same scene and settings"
                )
    manifests = [manifest.read(manifest.manifest_path(p)) for p in parts]
    known = [(p, m) for p, m in zip(parts, manifests, strict=True) if m is not None]
    for (p, m), (q, n) in itertools.pairwise(known):
        if not manifest.same_work(n, m):
            raise SceneError(f"{q}: its manifest is for other work than {p}'s (scene, pass, cappa)")
    for (p, m), (q, n) in itertools.pairwise(known):
        if n["frames"]["first"] != m["frames"]["last"] + 1:
            order = sorted(known, key=lambda pm: pm[1]["frames"]["first"])
            raise SceneError(
                f"{q}: starts at frame {n['frames']['first']} but {p} ends at "
                f"{m['frames']['last']}; parts in frame order: {' '.join(str(x) for x, _ in order)}"
            )
    return manifests


def concat(parts: list[Path], output: Path) -> dict:
    """Join `parts` into `output` atomically; returns the joined file's manifest data."""
    import imageio_ffmpeg

    parts = [Path(p) for p in parts]
    if output.suffix.lower() != ".mp4":
        raise SceneError(f"-o {output}: concat writes an .mp4")
    if any(output.resolve() == p.resolve() for p in parts):
        raise SceneError(f"-o {output}: the output cannot be one of the parts")
    manifests = check_parts(parts)
    temp = temporary_beside(output)
    with tempfile.NamedTemporaryFile("w", suffix=".txt", delete=False) as listing:
        for part in parts:
            quoted = str(part.resolve()).replace("'", "'\\''")
            listing.write(f"file '{quoted}'\n")
    command = [
        imageio_ffmpeg.get_ffmpeg_exe(), "-hide_banner", "-loglevel", "error", "-y",
        "-f", "concat", "-safe", "0", "-i", listing.name,
        "-map", "0:v", "-c", "copy", "-movflags", "+faststart", "-f", "mp4", str(temp),
    ]  # fmt: skip
    try:
        done = subprocess.run(command, capture_output=True, text=True)
        if done.returncode != 0:
            raise EncoderError(f"ffmpeg could not join the parts: {done.stderr.strip()[-400:]}")
        counts = [count_frames(p) for p in parts]
        joined = count_frames(temp)
        if joined != sum(counts):
            raise EncoderError(f"joined file has {joined} frames, the parts {sum(counts)}")
        os.replace(temp, output)
    except BaseException:
        temp.unlink(missing_ok=True)
        raise
    finally:
        os.unlink(listing.name)
    record = _joined_manifest(parts, manifests, output, counts)
    manifest.write(manifest.manifest_path(output), record)
    return record


def _joined_manifest(parts, manifests, output: Path, counts: list[int]) -> dict:
    if all(m is not None for m in manifests):
        record = manifest.merge(manifests, output)
    else:  # parts from elsewhere: what is known is what the file holds
        record = {"output": str(output), "complete": True, "frames": {"count": sum(counts)}}
        record["size_bytes"] = output.stat().st_size
    record["parts"] = [str(p) for p in parts]
    return record
