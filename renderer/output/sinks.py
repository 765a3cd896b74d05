"""Where frames go: an MP4 or GIF through ffmpeg, or a PNG sequence. Scene-agnostic.

Nothing is lost: a sink writes under temporary names beside its target; `finish` completes them
and hands back (temporary, target) pairs that the caller commits together with the manifest
(commit.py), `abort` removes them. A PNG sequence commits each frame as it lands.

An MP4 is a run of fixed segments: frames [m·S, (m+1)·S) (absolute frame numbers, S frames a
segment; jobs.unit_bounds says where a clip's first and last ones end) are encoded by an encoder
of their own, so each segment starts with an IDR frame and its
bytes depend only on its frames and settings (x264 with a fixed thread count is deterministic).
The segments are joined by stream copy, bit-exactly, so any split of the work into parts whose
bounds fall on segment bounds gives the same file, byte for byte.
"""

from __future__ import annotations

import bisect
import hashlib
import io
import os
import re
import select
import shutil
import subprocess
import tempfile
import typing
from pathlib import Path
from typing import IO

import numpy as np
from PIL import Image

from renderer.errors import EncoderError, SceneError
from renderer.output import ffmpeg
from renderer.output.commit import commit, temporary_beside, temporary_holding, writing
from renderer.output.verify import check_video, mp4_video
from renderer.scene.model import MIN_SEGMENT_FRAMES

PNG_COMPRESSION = 1  # ~3× faster than Pillow's default 6 for ~20% larger files (benchmarks/)
MIN_SEGMENT = MIN_SEGMENT_FRAMES  # frames: x264's largest B-frame delay (b-pyramid) + 1
X264_THREADS = 4  # fixed, so every machine makes the same bytes (x264 is deterministic per count)
_PADDING = re.compile(r"#+")
Pairs = list[tuple[Path, Path]]


def encode_png(
    path: Path, frame: np.ndarray, compress_level: int = PNG_COMPRESSION
) -> tuple[Path, str]:
    """One RGB(A) frame to a complete temporary PNG beside `path`: its name, and the sha256 of
    what was written."""
    data = io.BytesIO()
    Image.fromarray(np.ascontiguousarray(frame[..., :3])).save(
        data, format="PNG", compress_level=compress_level
    )
    temp = temporary_holding(path, data.getbuffer())
    return temp, hashlib.sha256(data.getbuffer()).hexdigest()


def write_png(path: Path, frame: np.ndarray, compress_level: int = PNG_COMPRESSION) -> str:
    """One RGB(A) frame to a PNG, atomically; the sha256 of the file."""
    temp, digest = encode_png(path, frame, compress_level)
    commit([(temp, path)])
    return digest


class FrameSink:
    """Receives frames (H×W×4 uint8, top row first) by index. `finish` completes the temporary
    files and returns what to commit; `abort` undoes; `close` is `finish` + commit."""

    workers = 1  # how many threads may call write() at once (1: in index order)
    frame_files = False  # each frame is a file of its own, on disk when write() returns
    path: Path

    def write(self, index: int, frame: np.ndarray) -> None:
        raise NotImplementedError

    def finish(self) -> Pairs:
        return []

    def abort(self) -> None:
        pass

    def close(self) -> None:
        commit(self.finish())


def require_frame_number(pattern: Path) -> None:
    """A PNG sequence's name holds a run of '#' for the frame number."""
    if not _PADDING.search(pattern.name):
        raise SceneError(
            f"-o {pattern}: a PNG sequence needs '#' for the frame number "
            "(e.g. frames/frame_####.png)"
        )


class PngSequence(FrameSink):
    """frame_####.png: a run of # is the zero-padded frame number. Parallel: zlib drops the GIL."""

    workers = 2
    frame_files = True

    def __init__(self, pattern: Path, compress_level: int = PNG_COMPRESSION):
        require_frame_number(pattern)
        self.path = pattern
        self.compress_level = compress_level
        # told each frame's number and digest once it is in place (from the writer threads)
        self.on_written: typing.Callable[[int, str], None] | None = None
        with writing(pattern):
            pattern.parent.mkdir(parents=True, exist_ok=True)

    def frame_path(self, index: int) -> Path:
        return self.path.parent / frame_name(self.path.name, index)

    def write(self, index: int, frame: np.ndarray) -> None:
        digest = write_png(self.frame_path(index), frame, self.compress_level)
        if self.on_written is not None:
            self.on_written(index, digest)


def frame_name(pattern: str, index: int) -> str:
    return _PADDING.sub(lambda m: f"{index:0{len(m.group(0))}d}", pattern, count=1)


def frame_number(pattern: str, name: str) -> int | None:
    """The frame whose file `pattern` names `name`, if it names it (frame_name's inverse)."""
    run = _PADDING.search(pattern)
    if run is None:
        return None
    head, tail = pattern[: run.start()], pattern[run.end() :]
    found = re.fullmatch(re.escape(head) + r"(\d+)" + re.escape(tail), name)
    if found is None or frame_name(pattern, int(found.group(1))) != name:
        return None  # (a number padded otherwise is not this pattern's)
    return int(found.group(1))


class _Encoder:
    """One ffmpeg process turning raw RGBA frames on its stdin into `output`.

    Watched (ffmpeg.Watch): one that neither takes a frame nor uses CPU for ffmpeg.STALL_S is
    killed and its failure said, where a blocking write or wait would hang the render, and a
    batch, for ever."""

    def __init__(self, output: Path, target: Path, width: int, height: int, fps: float,
                 codec_args: list[str], container: str):  # fmt: skip
        self.output, self.target = output, target
        self.log = tempfile.TemporaryFile()
        command = [
            ffmpeg.exe(), "-hide_banner", "-loglevel", "error", "-y",
            "-f", "rawvideo", "-pix_fmt", "rgba", "-s", f"{width}x{height}", "-r", f"{fps}",
            "-i", "pipe:0", "-an", *codec_args, "-f", container, ffmpeg.url(output),
        ]  # fmt: skip
        try:
            # Its own session: a Ctrl-C in the terminal reaches cappa, which stops ffmpeg itself
            # after removing the partial file, instead of ffmpeg dying half-way on its own.
            self.process = subprocess.Popen(
                command,
                stdin=subprocess.PIPE,
                stdout=subprocess.DEVNULL,
                stderr=self.log,
                start_new_session=True,
            )
        except OSError as exc:
            self.log.close()
            raise EncoderError(f"cannot start ffmpeg for {target}: {exc}") from None
        self._stdin = typing.cast(IO[bytes], self.process.stdin)  # a pipe: stdin=PIPE
        os.set_blocking(self._stdin.fileno(), False)  # writes wait in poll, watched
        self._writable = select.poll()  # not select(): descriptors past 1023 are fine
        self._writable.register(self._stdin.fileno(), select.POLLOUT)
        self._watch = ffmpeg.Watch(self.process, f"ffmpeg failed writing {target}")

    def _failure(self) -> EncoderError:
        self.log.seek(0)
        said = ffmpeg.reason(self.log.read().decode(errors="replace"), self.process.returncode)
        return EncoderError(f"ffmpeg failed writing {self.target}: {said}")

    def write(self, frame: np.ndarray) -> None:
        data, fd = memoryview(frame.data.cast("B")), self._stdin.fileno()
        while data:
            if not self._writable.poll(ffmpeg.POLL_S * 1000):
                self._watch.idle()
                continue
            try:
                data = data[os.write(fd, data) :]
            except BlockingIOError:
                continue
            except OSError:  # it exited: its own message says why
                if self.process.wait() == 0:
                    raise EncoderError(
                        f"ffmpeg failed writing {self.target}: it exited (status 0) before it "
                        "took every frame; nothing replaced"
                    ) from None
                raise self._failure() from None
            self._watch.moved()

    def end_input(self) -> None:
        try:
            self._stdin.close()
        except OSError:
            pass

    def wait(self) -> None:
        """Until the file is complete; an EncoderError if ffmpeg failed."""
        self.end_input()
        if self._watch.wait() != 0:
            raise self._failure()
        self.log.close()

    def kill(self) -> None:
        ffmpeg.kill_group(self.process)
        self.end_input()
        self.process.wait()
        self.log.close()


class EncodedFile(FrameSink):
    """One file that one ffmpeg process encodes (`codec_args`, `container`) from every frame in
    order, into a temporary name beside `path`: a GIF, or any format without segments. `after`:
    what to do to the finished temporary file before it is committed."""

    def __init__(self, path: Path, width: int, height: int, fps: float, codec_args: list[str],
                 container: str, after: typing.Callable[[Path], None] | None = None):  # fmt: skip
        self.path, self.after = path, after
        self.size, self.frames = (width, height), 0
        self.temp = temporary_beside(path)
        try:
            self.encoder = _Encoder(self.temp, path, width, height, fps, codec_args, container)
        except BaseException:
            self.temp.unlink(missing_ok=True)
            raise

    def write(self, index: int, frame: np.ndarray) -> None:
        self.encoder.write(frame)
        self.frames += 1

    def finish(self) -> Pairs:
        try:
            self.encoder.wait()
            check_video(self.temp, self.path, self.frames, *self.size)  # before it is read again
            if self.after is not None:
                with writing(self.path):
                    self.after(self.temp)
        except BaseException:
            self.abort()
            raise
        return [(self.temp, self.path)]

    def abort(self) -> None:
        self.encoder.kill()
        self.temp.unlink(missing_ok=True)


def h264_args(crf: int, preset: str) -> list[str]:
    """H.264, yuv420p, converted with BT.709's matrix and tagged BT.709, as players assume for HD
    video (untagged, swscale's BT.601 default would shift reds and greens in every HD player).
    A fixed thread count and bit-exact flags: the same frames give the same bytes anywhere."""
    return [
        "-c:v", "libx264", "-preset", preset, "-crf", str(crf), "-threads", str(X264_THREADS),
        "-vf", "scale=out_color_matrix=bt709:out_range=tv,"
               "setparams=colorspace=bt709:color_primaries=bt709:color_trc=bt709:range=tv",
        "-pix_fmt", "yuv420p", *ffmpeg.BITEXACT,
    ]  # fmt: skip


KeepSegment = typing.Callable[[int, Path], object]  # (segment number, its finished file)


def _frames_in(segment: Path, target: Path) -> int:
    """The frames a kept segment holds, by its own boxes."""
    found = mp4_video(segment)
    if found is None:
        raise EncoderError(f"cannot join into {target}: its kept segment {segment} is no video")
    return found[0]


class Mp4Sink(FrameSink):
    """H.264 in segments, the n-th starting at frame `starts[n]`, joined with the moov atom first
    (+faststart) so it plays while downloading. Frames must come in index order.

    `kept`: segments already finished (by number: their frames are not written again). `keep`:
    where a render stops part-way (`abort`), each segment that had all its frames is finished and
    handed to it (its number and file) to keep for a resume."""

    def __init__(self, path: Path, width: int, height: int, fps: float, crf: int, preset: str,
                 starts: list[int] | tuple[int, ...] = (0,), kept: dict[int, Path] | None = None,
                 keep: KeepSegment | None = None):  # fmt: skip
        self.path, self.starts = path, list(starts)
        self.settings = (width, height, fps, h264_args(crf, preset))
        self.folder = temporary_beside(path, suffix=".d", folder=True)
        self.encoders: dict[int, _Encoder] = {}  # by segment number, in order
        self.kept = dict(kept or {})
        self.keep = keep
        self.ended: set[int] = set()  # segments whose encoder has all its frames
        self.frames = 0  # written here (the kept segments hold the rest)
        self.counts: dict[int, int] = {}  # frames written, by segment number
        self.temp: Path | None = None

    def segment_path(self, number: int) -> Path:
        return self.folder / f"segment-{number:07d}.mp4"

    def write(self, index: int, frame: np.ndarray) -> None:
        number = max(0, bisect.bisect_right(self.starts, index) - 1)
        if number not in self.encoders:
            for earlier, encoder in self.encoders.items():
                encoder.end_input()  # it finishes while the next segment encodes
                self.ended.add(earlier)
            width, height, fps, args = self.settings
            self.encoders[number] = _Encoder(
                self.segment_path(number), self.path, width, height, fps, args, "mp4"
            )
        self.encoders[number].write(frame)
        self.frames += 1
        self.counts[number] = self.counts.get(number, 0) + 1

    def finish(self) -> Pairs:
        try:
            for encoder in self.encoders.values():
                encoder.wait()
            segments = {**{n: self.segment_path(n) for n in self.encoders}, **self.kept}
            missing = [n for n in range(len(self.starts)) if n not in segments]
            if missing:
                start = self.starts[missing[0]]
                raise EncoderError(f"{self.path}: no frames to encode from frame {start}")
            self.temp = temporary_beside(self.path)
            listing = self.folder / "segments.txt"
            ffmpeg.join(
                [segments[n] for n in sorted(segments)], self.temp, listing, self.settings[2]
            )
            width, height = self.settings[:2]
            frames = self.frames + sum(_frames_in(p, self.path) for p in self.kept.values())
            check_video(self.temp, self.path, frames, width, height)
        except BaseException:
            self.abort()
            raise
        shutil.rmtree(self.folder, ignore_errors=True)
        return [(self.temp, self.path)]

    def abort(self) -> None:
        for number, encoder in self.encoders.items():
            if number not in self.ended or not self.keep:
                encoder.kill()  # the segment being drawn is lost
        if self.keep is not None:
            self._keep_ended(self.keep)
        shutil.rmtree(self.folder, ignore_errors=True)
        if self.temp is not None:
            self.temp.unlink(missing_ok=True)

    def _keep_ended(self, keep: KeepSegment) -> None:
        """The segments before the one being drawn: finished and kept, where they can be."""
        width, height = self.settings[:2]
        for number in sorted(self.ended):
            try:
                self.encoders[number].wait()
                segment = self.segment_path(number)
                check_video(segment, self.path, self.counts[number], width, height)  # never a lie
                keep(number, segment)
            except Exception:
                self.encoders[number].kill()
