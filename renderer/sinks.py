"""Where frames go: an MP4 or GIF through ffmpeg, or a PNG sequence. Scene-agnostic.

Nothing is lost: every file is written under a temporary name beside its target and renamed only
when complete, so a failure or an interrupt never leaves a truncated file at the output path nor
replaces an earlier good one.
"""

from __future__ import annotations

import os
import re
import subprocess
import tempfile
from pathlib import Path

import numpy as np
from PIL import Image

from .errors import EncoderError, SceneError

PNG_COMPRESSION = 1  # ~3× faster than Pillow's default 6 for ~20% larger files (benchmarks/)
_PADDING = re.compile(r"#+")
_UMASK = os.umask(0)
os.umask(_UMASK)


def temporary_beside(target: Path) -> Path:
    """A fresh hidden name in the target's folder (same file system, so the rename is atomic)."""
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(
        prefix=f".{target.stem}.", suffix=f".partial{target.suffix}", dir=target.parent
    )
    os.close(fd)
    os.chmod(name, 0o666 & ~_UMASK)  # what a plain open() would have made, not mkstemp's 0600
    return Path(name)


def write_png(path: Path, frame: np.ndarray, compress_level: int = PNG_COMPRESSION) -> None:
    """One RGB(A) frame to a PNG, atomically."""
    temp = temporary_beside(path)
    try:
        Image.fromarray(np.ascontiguousarray(frame[..., :3])).save(
            temp, format="PNG", compress_level=compress_level
        )
        os.replace(temp, path)
    except BaseException:
        temp.unlink(missing_ok=True)
        raise


class FrameSink:
    """Receives frames (H×W×4 uint8, top row first) by index; `close` commits, `abort` undoes."""

    workers = 1  # how many threads may call write() at once (1: in index order)
    path: Path

    def write(self, index: int, frame: np.ndarray) -> None:
        raise NotImplementedError

    def close(self) -> None:
        pass

    def abort(self) -> None:
        pass


class PngSequence(FrameSink):
    """frame_####.png: a run of # is the zero-padded frame number. Parallel: zlib drops the GIL."""

    workers = 2

    def __init__(self, pattern: Path, compress_level: int = PNG_COMPRESSION):
        if not _PADDING.search(pattern.name):
            raise SceneError(
                f"-o {pattern}: a PNG sequence needs '#' for the frame number "
                "(e.g. frames/frame_####.png)"
            )
        self.path = pattern
        self.compress_level = compress_level
        pattern.parent.mkdir(parents=True, exist_ok=True)

    def frame_path(self, index: int) -> Path:
        name = _PADDING.sub(lambda m: f"{index:0{len(m.group(0))}d}", self.path.name, count=1)
        return self.path.parent / name

    def write(self, index: int, frame: np.ndarray) -> None:
        write_png(self.frame_path(index), frame, self.compress_level)


class FfmpegSink(FrameSink):
    """Raw RGBA frames into an ffmpeg process (imageio-ffmpeg's bundled binary)."""

    def __init__(self, path: Path, width: int, height: int, fps: float, codec_args: list[str]):
        import imageio_ffmpeg

        self.path = path
        self.temp = temporary_beside(path)
        self.log = tempfile.TemporaryFile()
        command = [
            imageio_ffmpeg.get_ffmpeg_exe(),
            "-hide_banner",
            "-loglevel",
            "error",
            "-y",
            "-f",
            "rawvideo",
            "-pix_fmt",
            "rgba",
            "-s",
            f"{width}x{height}",
            "-r",
            f"{fps}",
            "-i",
            "pipe:0",
            "-an",
            *codec_args,
            "-f",
            self.container,
            str(self.temp),
        ]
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
            self.temp.unlink(missing_ok=True)
            raise EncoderError(f"cannot start ffmpeg: {exc}") from None

    container = "mp4"

    def _ffmpeg_said(self) -> str:
        self.log.seek(0)
        lines = self.log.read().decode(errors="replace").strip().splitlines()
        return "; ".join(lines[-5:]) or f"exit status {self.process.returncode}"

    def write(self, index: int, frame: np.ndarray) -> None:
        try:
            self.process.stdin.write(memoryview(frame).cast("B"))
        except (BrokenPipeError, OSError):
            self.process.wait()
            raise EncoderError(
                f"ffmpeg failed writing {self.path}: {self._ffmpeg_said()}"
            ) from None

    def close(self) -> None:
        try:
            self.process.stdin.close()
        except OSError:
            pass
        if self.process.wait() != 0:
            message = self._ffmpeg_said()
            self.temp.unlink(missing_ok=True)
            raise EncoderError(f"ffmpeg failed writing {self.path}: {message}")
        os.replace(self.temp, self.path)
        self.log.close()

    def abort(self) -> None:
        if self.process.poll() is None:
            self.process.kill()
        try:
            self.process.stdin.close()
        except OSError:
            pass
        self.process.wait()
        self.temp.unlink(missing_ok=True)
        self.log.close()


class Mp4Sink(FfmpegSink):
    """H.264, yuv420p, moov atom first (+faststart) so it plays while downloading. Converted with
    BT.709's matrix and tagged BT.709, as players assume for HD video: untagged, swscale's BT.601
    default would shift reds and greens in every HD player."""

    def __init__(self, path: Path, width: int, height: int, fps: float, crf: int, preset: str):
        if width % 2 or height % 2:
            raise SceneError(
                f"-o {path}: H.264 (yuv420p) needs even dimensions, got "
                f"{width}x{height}; set output.width/height (or --size) to even values"
            )
        super().__init__(
            path,
            width,
            height,
            fps,
            [
                "-c:v",
                "libx264",
                "-preset",
                preset,
                "-crf",
                str(crf),
                "-vf",
                "scale=out_color_matrix=bt709:out_range=tv,"
                "setparams=colorspace=bt709:color_primaries=bt709:color_trc=bt709:range=tv",
                "-pix_fmt",
                "yuv420p",
                "-movflags",
                "+faststart",
            ],
        )


class GifSink(FfmpegSink):
    """An animated GIF with one palette made for the whole clip."""

    container = "gif"

    def __init__(self, path: Path, width: int, height: int, fps: float):
        super().__init__(
            path,
            width,
            height,
            fps,
            [
                "-vf",
                "split[a][b];[a]palettegen=stats_mode=diff[p];[b][p]paletteuse=dither=bayer",
                "-loop",
                "0",
            ],
        )


def resolve_output(path: Path) -> Path:
    """A folder (an existing one, or a name without a suffix) means frame_####.png inside it."""
    if path.suffix.lower() in (".mp4", ".gif", ".png"):
        return path
    if path.is_dir() or not path.suffix:
        return path / "frame_####.png"
    raise SceneError(
        f"-o {path}: unknown output type '{path.suffix}' (use .mp4, .gif, "
        "frames/frame_####.png or a folder)"
    )


def open_sink(
    path: Path,
    width: int,
    height: int,
    fps: float,
    crf: int = 20,
    preset: str = "veryfast",
    png_compression: int = PNG_COMPRESSION,
) -> FrameSink:
    """The sink a path asks for: *.mp4, *.gif, a '#' pattern *.png, or a folder of PNGs."""
    path = resolve_output(path)
    suffix = path.suffix.lower()
    if suffix == ".mp4":
        return Mp4Sink(path, width, height, fps, crf, preset)
    if suffix == ".gif":
        return GifSink(path, width, height, fps)
    return PngSequence(path, png_compression)
