"""Ground-truth passes of one render, each a 16-bit PNG sequence in a folder of its own:
`frames/frame_####.png` puts pass P's frame k at `frames/P/frame_000k.png`. A frame's files are
committed together, so a frame is all there or not at all; its digest in the sequence's manifest
covers them all (frame_digest), for --resume."""

from __future__ import annotations

import hashlib
import io
import json
from collections.abc import Iterable
from pathlib import Path

import numpy as np
from PIL import Image

from renderer.frame.annotations import frame_record
from renderer.frame.ground_truth import channel_slices
from renderer.frame.passes import picture_pass
from renderer.frame.state import frame_state
from renderer.output import manifest
from renderer.output.coco import coco
from renderer.output.commit import commit, discard, temporary_holding, writing
from renderer.output.manifest import FRAME_DIGEST, Record
from renderer.output.manifest import frame_digest as file_digest
from renderer.output.png16 import encode_png16
from renderer.output.sinks import PNG_COMPRESSION, Pairs, PngSequence, frame_name
from renderer.scene.model import Scene

ANNOTATIONS = "annotations"  # a JSON a frame, and the clip's COCO once every frame is there
COCO_NAME = "annotations.json"


def pass_file(pattern: Path, pass_name: str, index: int) -> Path:
    """Where pass `pass_name` puts frame `index` of `pattern`'s sequence."""
    name = Path(frame_name(pattern.name, index))
    if pass_name == ANNOTATIONS:
        name = name.with_suffix(".json")
    return pattern.parent / pass_name / name.name


def pass_files(pattern: Path, passes: Iterable[str], frames: Iterable[int]) -> list[Path]:
    """Every file the passes' frames are made of, frame by frame."""
    passes = tuple(passes)
    return [pass_file(pattern, p, k) for k in frames for p in passes]


def stale_in_pass_folders(
    pattern: Path, passes: Iterable[str], files: Iterable[Path]
) -> dict[Path, list[str]]:
    """The names whose temporaries a killed run may have left, by folder: each pass's frames in
    its own, the clip's COCO file beside the manifest."""
    names: dict[Path, list[str]] = {}
    for path in files:
        names.setdefault(path.parent, []).append(path.name)
    if ANNOTATIONS in passes:
        names.setdefault(pattern.parent, []).append(COCO_NAME)
    return names


def combined_digest(digests: Iterable[str]) -> str:
    """One frame's digest from its files' (as a manifest keeps them, in the passes' order)."""
    return hashlib.sha256("".join(digests).encode()).hexdigest()[:FRAME_DIGEST]


def frame_digest(pattern: Path, passes: Iterable[str], index: int) -> str | None:
    """The digest a manifest records for frame `index`; None where a file is not there."""
    digests = [file_digest(pass_file(pattern, name, index)) for name in passes]
    if any(d is None for d in digests):
        return None
    return combined_digest(d for d in digests if d is not None)


def picture_png(values: np.ndarray, compress_level: int) -> bytes:
    """A picture pass's frame (8-bit values held in 16 bits) as the PNG a sequence of it alone
    would hold, byte for byte (sinks.encode_png's)."""
    data = io.BytesIO()
    Image.fromarray(values.astype(np.uint8)).save(data, format="PNG", compress_level=compress_level)
    return data.getvalue()


class PassFolders(PngSequence):
    """The ground-truth passes' frames (H×W×channels uint16, channel_slices' order) to files."""

    def __init__(
        self,
        pattern: Path,
        passes: tuple[str, ...],
        scene: Scene,
        compress_level: int = PNG_COMPRESSION,
    ):
        super().__init__(pattern, compress_level)
        self.scene, self.passes, self.slices = scene, passes, channel_slices(passes)
        self.picture = picture_pass(passes)
        for name in passes:
            with writing(pattern):
                (pattern.parent / name).mkdir(exist_ok=True)
        # The frames this run draws replace some the clip's COCO described: it goes until a run
        # of this work sees every frame of it there (coco_file).
        target = pattern.parent / COCO_NAME
        if ANNOTATIONS in passes:
            with writing(target):
                target.unlink(missing_ok=True)

    def write(self, index: int, frame: np.ndarray) -> None:
        pairs: list[tuple[Path, Path]] = []
        digests = []
        try:
            for name, where in self.slices.items():
                values = frame[..., where]
                if name == ANNOTATIONS:
                    data = self._annotations(index, values[..., 0])
                elif name == self.picture:
                    data = picture_png(values, self.compress_level)
                else:
                    grey = values.shape[2] == 1
                    data = encode_png16(values[..., 0] if grey else values, self.compress_level)
                target = pass_file(self.path, name, index)
                pairs.append((temporary_holding(target, data), target))
                digests.append(hashlib.sha256(data).hexdigest()[:FRAME_DIGEST])
        except BaseException:
            discard(*(temp for temp, _ in pairs))
            raise
        commit(pairs)
        if self.on_written is not None:
            self.on_written(index, combined_digest(digests))

    def _annotations(self, index: int, ids: np.ndarray) -> bytes:
        state = frame_state(self.scene, self.scene.frame_time(index), index)
        record = frame_record(ids, state, self.scene.balloons.stretch)
        return json.dumps(record, separators=(",", ":")).encode()


def clip_is_this_works(
    pattern: Path, passes: tuple[str, ...], work: Record, written: set[int]
) -> bool:
    """Whether every frame of `work` is there as this work made it: committed by this run
    (`written`), or its files' digest recorded for it by a manifest of this work in the folder
    (a part's, a shard's, an earlier run's). A frame of another scene or seed is not."""
    done = manifest.frames_done(
        pattern, work, lambda k: None if k in written else frame_digest(pattern, passes, k)
    )
    frames = range(work["frames"]["first"], work["frames"]["last"] + 1)
    return all(k in written or k in done for k in frames)


def coco_file(
    pattern: Path, passes: tuple[str, ...], scene: Scene, work: Record, written: set[int]
) -> Pairs:
    """The clip's COCO file, to commit, where every frame of the clip is this work's (this run's
    or an earlier's: a resumed or sharded render writes it once it has them all) and the file
    there does not hold it already."""
    if ANNOTATIONS not in passes or not clip_is_this_works(pattern, passes, work, written):
        return []
    frames = range(scene.output.frames)
    paths = [pass_file(pattern, ANNOTATIONS, k) for k in frames]
    target = pattern.parent / COCO_NAME
    with writing(target):
        records = [json.loads(p.read_bytes()) for p in paths]
    relative = Path(pattern.name)  # the files as named from the folder the COCO file is in
    # The picture first: COCO's file_name is the first.
    picture = picture_pass(passes)
    pictures = sorted((p for p in passes if p != ANNOTATIONS), key=lambda p: p != picture)
    files = [{name: str(pass_file(relative, name, k)) for name in pictures} for k in frames]
    data = json.dumps(coco(records, files, scene.name)).encode()
    with writing(target):
        if target.is_file() and not target.is_symlink() and target.read_bytes() == data:
            return []
    return [(temporary_holding(target, data), target)]
