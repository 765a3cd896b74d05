"""Ground-truth passes of one render, each a 16-bit PNG sequence in a folder of its own:
`frames/frame_####.png` puts pass P's frame k at `frames/P/frame_000k.png`. A frame's files are
committed together, so a frame is all there or not at all; its digest in the sequence's manifest
covers them all (frame_digest), for --resume."""

from __future__ import annotations

import hashlib
from collections.abc import Iterable
from pathlib import Path

import numpy as np

from renderer.frame.ground_truth import channel_slices
from renderer.output.commit import commit, discard, open_temporary, temporary_beside, writing
from renderer.output.manifest import FRAME_DIGEST
from renderer.output.manifest import frame_digest as file_digest
from renderer.output.png16 import encode_png16
from renderer.output.sinks import PNG_COMPRESSION, PngSequence, frame_name


def pass_file(pattern: Path, pass_name: str, index: int) -> Path:
    return pattern.parent / pass_name / frame_name(pattern.name, index)


def pass_files(pattern: Path, passes: Iterable[str], frames: Iterable[int]) -> list[Path]:
    """Every file the passes' frames are made of, frame by frame."""
    passes = tuple(passes)
    return [pass_file(pattern, p, k) for k in frames for p in passes]


def combined_digest(digests: Iterable[str]) -> str:
    """One frame's digest from its files' (as a manifest keeps them, in the passes' order)."""
    return hashlib.sha256("".join(digests).encode()).hexdigest()[:FRAME_DIGEST]


def frame_digest(pattern: Path, passes: Iterable[str], index: int) -> str | None:
    """The digest a manifest records for frame `index`; None where a file is not there."""
    digests = [file_digest(pass_file(pattern, name, index)) for name in passes]
    if any(d is None for d in digests):
        return None
    return combined_digest(d for d in digests if d is not None)


class PassFolders(PngSequence):
    """The ground-truth passes' frames (H×W×channels uint16, channel_slices' order) to files."""

    def __init__(
        self, pattern: Path, passes: tuple[str, ...], compress_level: int = PNG_COMPRESSION
    ):
        super().__init__(pattern, compress_level)
        self.passes, self.slices = passes, channel_slices(passes)
        for name in passes:
            with writing(pattern):
                (pattern.parent / name).mkdir(exist_ok=True)

    def write(self, index: int, frame: np.ndarray) -> None:
        pairs: list[tuple[Path, Path]] = []
        digests = []
        try:
            for name, where in self.slices.items():
                values = frame[..., where]
                data = encode_png16(
                    values[..., 0] if values.shape[2] == 1 else values, self.compress_level
                )
                target = pass_file(self.path, name, index)
                temp = temporary_beside(target)
                pairs.append((temp, target))
                with writing(target), open_temporary(temp) as f:
                    f.write(data)
                digests.append(hashlib.sha256(data).hexdigest()[:FRAME_DIGEST])
        except BaseException:
            discard(*(temp for temp, _ in pairs))
            raise
        commit(pairs)
        if self.on_written is not None:
            self.on_written(index, combined_digest(digests))
