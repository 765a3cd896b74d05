"""Finished MP4 segments of a render that stopped part-way, kept so that `--resume` redraws none.

An MP4 is a run of segments that each encode alone (sinks.py), so a segment that had all its
frames is final: when a render stops (Ctrl-C, SIGTERM, a failure), each such segment is put in the
hidden `.NAME.parts/` folder beside the output (where a chunked render's parts wait too) as
`segment-A-B.mp4` with a manifest of its own (the work, its frames, its sha256), until the output
it belongs to is committed. A resumed render takes a segment only where that manifest is for the
same work and frames and the file still has its sha256, whatever the number of processes.
"""

from __future__ import annotations

import contextlib
from pathlib import Path

from renderer.output import manifest
from renderer.output.commit import commit, hidden_name, is_own_folder, own_folder
from renderer.output.verify import mp4_video


def store_of(output: Path) -> Path:
    """The folder where an MP4's finished segments and chunks wait: `.NAME.parts/` beside it."""
    return hidden_name(output, ".parts")


class SegmentStore:
    """The kept segments of one work (manifest.work without its frames) in `folder`."""

    def __init__(self, folder: Path, work: manifest.Record):
        self.folder = folder
        self.work = {k: v for k, v in work.items() if k != "frames"}

    def path(self, span: range) -> Path:
        return self.folder / f"segment-{span[0]:07d}-{span[-1]:07d}.mp4"

    def keep(self, span: range, finished: Path) -> Path:
        """Move a finished segment's file into the store, with its manifest; returns its path."""
        target = self.path(span)
        own_folder(self.folder)  # never a link planted in its place
        record = {
            **self.work,
            "frames": manifest.frames_entry(span),
            "done": True,
            "complete": False,
            "segment": True,
            **manifest.describe_content(finished),
        }
        commit([(finished, target)])
        manifest.write(manifest.manifest_path(target), record)
        return target

    def kept(self, span: range) -> Path | None:
        """The segment of `span`, if a run of this work finished it and it is intact."""
        path = self.path(span)
        if not is_own_folder(self.folder):  # a link planted there holds no segment of ours
            return None
        expected = {**self.work, "frames": manifest.frames_entry(span)}
        if not manifest.is_complete_output(manifest.manifest_path(path), expected, path):
            return None
        held = mp4_video(path)  # its own boxes hold its frames (a manifest can be written)
        return path if held is not None and held[0] == len(span) else None

    def drop(self, spans: list[range]) -> None:
        """Remove these segments (their output is committed), and the folder if it is empty."""
        for span in spans:
            path = self.path(span)
            path.unlink(missing_ok=True)
            manifest.manifest_path(path).unlink(missing_ok=True)
        with contextlib.suppress(OSError):
            self.folder.rmdir()
