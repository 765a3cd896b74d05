"""The output formats, each described once: what the CLI, jobs, manifests, joins and chunking read.

A format is one entry in FORMATS: its suffix, whether it is one file or a sequence of frame files,
whether parts of it join losslessly (so a render may be split into chunks joined afterwards),
whether it can be split at all, its encoder, and how to open a sink for it (a file that ffmpeg
encodes needs only its codec arguments and container: `EncodedFile`). Where outputs may go
is decided here too: names from a scene are file names, never paths; an output never replaces an
input; two outputs of one batch never share a file, even on a case-insensitive file system.
"""

from __future__ import annotations

import os
import re
import unicodedata
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path

from renderer.errors import SceneError
from renderer.output.commit import check_name_length
from renderer.output.gif_timing import set_delays
from renderer.output.sinks import (
    PNG_COMPRESSION,
    EncodedFile,
    FrameSink,
    Mp4Sink,
    PngSequence,
    frame_name,
    require_frame_number,
)


@dataclass(frozen=True)
class Format:
    name: str
    suffix: str
    sequence: bool  # one file per frame, named by a '#' pattern
    joinable: bool  # parts join losslessly into one file (stream copy, fixed segments)
    splittable: bool  # may be rendered in parts: shards, chunks in several processes
    encoder: str
    # (path, width, height, fps, crf, preset, segment starts; an MP4's kept= and keep=: sinks.py)
    open: Callable[..., FrameSink]
    even_sizes: bool = False  # its encoder takes even widths and heights only

    def segment(self, segment_frames: int) -> int:
        """Frames per independently encoded unit: parts must start on a multiple of it."""
        return segment_frames if self.joinable else 1


MP4 = Format(
    "mp4", ".mp4", sequence=False, joinable=True, splittable=True, encoder="libx264",
    even_sizes=True,  # H.264 in yuv420p: chroma is sampled in 2x2 blocks
    open=lambda path, w, h, fps, crf, preset, starts, kept=None, keep=None: Mp4Sink(
        path, w, h, fps, crf, preset, starts, kept, keep
    ),
)  # fmt: skip
GIF_PALETTE = "split[a][b];[a]palettegen=stats_mode=diff[p];[b][p]paletteuse=dither=bayer"
GIF = Format(
    "gif", ".gif", sequence=False, joinable=False, splittable=False, encoder="gif",
    open=lambda path, w, h, fps, crf, preset, starts: EncodedFile(
        path, w, h, fps, ["-vf", GIF_PALETTE, "-loop", "0"], "gif",  # one palette for the clip
        lambda temp: set_delays(temp, fps),  # the clip's rate on average, in 1/100 s steps
    ),
)  # fmt: skip
PNG = Format(
    "png", ".png", sequence=True, joinable=False, splittable=True, encoder="png (zlib)",
    open=lambda path, w, h, fps, crf, preset, starts: PngSequence(path, PNG_COMPRESSION),
)  # fmt: skip
FORMATS = {f.suffix: f for f in (MP4, GIF, PNG)}
DEFAULT_NAME = "scene"
_UNSAFE_NAME = re.compile(r"[^\w.+=-]+")


def format_of(path: Path | str) -> Format:
    """The format an output path asks for (after `resolve_output`)."""
    suffix = Path(path).suffix.lower()
    if suffix not in FORMATS:
        kinds = ", ".join(f"*{s}" for s in FORMATS)
        raise SceneError(
            f"-o {path}: unknown output type '{suffix}' (use {kinds}: "
            "frames/frame_####.png or a folder, ending in '/', for a PNG sequence)"
        )
    return FORMATS[suffix]


def resolve_output(path: Path | str) -> Path:
    """A folder (an existing one, or a name without a suffix) means frame_####.png inside it."""
    path = Path(path)
    if "\0" in str(path):
        raise SceneError(f"-o {str(path)!r}: a path cannot contain a NUL byte")
    if "\n" in str(path) or "\r" in str(path):  # ffmpeg's join lists are a path a line
        raise SceneError(f"-o {str(path)!r}: an output path cannot contain a line break")
    if path.suffix.lower() in FORMATS:
        return path
    if path.is_dir() or not path.suffix:
        return path / "frame_####.png"
    format_of(path)  # raises, naming the formats there are
    return path


def check_output(path: Path | str, width: int, height: int) -> Path:
    """What a render to `path` refuses before it draws anything (`cappa validate` asks too): an
    unknown output type, a PNG sequence without a frame number, a size its encoder cannot take.
    The resolved output path."""
    path = resolve_output(path)
    if format_of(path).sequence:
        require_frame_number(path)
    if format_of(path).even_sizes and (width % 2 or height % 2):
        key, value = ("output.width", width) if width % 2 else ("output.height", height)
        raise SceneError(
            f"{key}={value}: {path.name}: H.264 (yuv420p) needs even dimensions, got "
            f"{width}x{height}; set output.width/height (or --size) to even values"
        )
    return path


def open_sink(path: Path, width: int, height: int, fps: float, crf: int = 20,
              preset: str = "veryfast", starts: Iterable[int] = (0,)) -> FrameSink:  # fmt: skip
    """The sink a path asks for: *.mp4, *.gif, a '#' pattern *.png, or a folder of PNGs."""
    path = check_output(path, width, height)
    return format_of(path).open(path, width, height, fps, crf, preset, starts)


def manifest_path(output: Path, frames: range | None = None, total: int | None = None) -> Path:
    """OUT.json; a sequence rendered in part has one per part (OUT.A-B.json), so shards writing
    into the same numbered pattern never overwrite each other's manifest."""
    output = Path(output)
    partial = frames is not None and total is not None and len(frames) != total
    if partial and frames is not None and format_of(output).sequence:
        return output.with_name(f"{output.name}.{frames[0]}-{frames[-1]}.json")
    return output.with_name(output.name + ".json")


def check_in_the_way(output: Path, files: Iterable[Path], folders: Iterable[Path] = ()) -> None:
    """Refuse, before anything renders, an output whose files (its manifest, a sequence's
    frames) would land where a folder or a device is, or whose `folders` (where its parts wait)
    are files: found at the end, the render failed after all its work, naming a temporary file.
    A name longer than a file name may be is refused first (asking about it fails)."""
    files, folders = list(files), list(folders)
    for path in [*files, *folders]:
        check_name_length(output, path.name)
    for path in files:
        if path.is_dir() or (path.exists() and not path.is_file()):
            what = "a folder" if path.is_dir() else "not a regular file"
            raise SceneError(
                f"-o {output}: {path} is {what}, where the render would write a file; move it "
                "away or choose another output"
            )
    for folder in folders:
        if folder.exists() and not folder.is_dir():
            raise SceneError(
                f"-o {output}: {folder} is a file, where the render would keep its parts in a "
                "folder; move it away or choose another output"
            )


def files_of(output: Path, frames: Iterable[int]) -> list[Path]:
    """The files an output is made of: itself, or one per frame of a sequence."""
    if format_of(output).sequence:
        return [output.with_name(frame_name(output.name, k)) for k in frames]
    return [output]


def safe_name(name: str) -> str:
    """A scene's name as a file name: no folders, no '..', no control characters, not hidden,
    at most 100 characters; nothing usable left gives 'scene'."""
    text = unicodedata.normalize("NFC", str(name))
    text = _UNSAFE_NAME.sub("_", text).strip("._ ")[:100].rstrip("._ ")
    return text or DEFAULT_NAME


def default_output(name: str, folder: Path) -> Path:
    """`folder/<name>.mp4`, always inside `folder`."""
    path = folder / f"{safe_name(name)}.mp4"
    inside(path, folder, f"the scene name {name!r}")
    return path


def inside(path: Path | str, folder: Path | str, what: str) -> None:
    """Refuse a path that leaves `folder` (by '..' or an absolute part)."""
    base = os.path.normpath(os.path.abspath(folder))
    full = os.path.normpath(os.path.abspath(path))
    if os.path.commonpath([base, full]) != base:
        raise SceneError(f"-o {path}: {what} puts the output outside {folder}")


def template_folder(template: str) -> str:
    """The literal folder of an output template, before its first placeholder."""
    literal = re.split(r"(?<!\{)\{(?!\{)", template, maxsplit=1)[0]
    return os.path.dirname(literal) or "."


def _key(path: Path | str) -> str:
    """One spelling per file on any file system: links followed (as far as the path exists),
    absolute, normalised, Unicode NFC, case folded."""
    full = os.path.realpath(path)
    return unicodedata.normalize("NFC", full).casefold()


def check_distinct(outputs: Iterable[tuple[str, Path | str]]) -> None:
    """Refuse two outputs (or their manifests) that are one file where case does not count."""
    seen: dict[str, str] = {}
    for label, path in outputs:
        for file in (Path(path), manifest_path(Path(path))):
            key = _key(file)
            if key in seen and seen[key] != label:
                linked = os.path.realpath(file) != os.path.abspath(file)
                why = "a link" if linked else "names that differ only in case"
                raise SceneError(
                    f"{seen[key]} and {label} would both write {file} ({why}: one file"
                    f"{'' if linked else ' on macOS and Windows'})"
                )
            seen[key] = label


def check_not_inputs(
    output: Path, manifest: Path, inputs: Iterable[Path | str], label: str = "-o"
) -> None:
    """Refuse an output whose files or manifest would replace one of `inputs` (the scene file,
    its assets, the parts of a join); `label`: the option that named the output."""
    sequence = format_of(output).sequence
    for item in map(Path, inputs):
        hit = _is(item, manifest) or (
            _is(item.parent, output.parent) and _in_sequence(item.name, output.name)
            if sequence
            else _is(item, output)
        )
        if hit:
            raise SceneError(f"{label} {output}: would overwrite the input {item}")


def _in_sequence(name: str, pattern: str) -> bool:
    head, _, tail = pattern.partition("#")
    return re.fullmatch(re.escape(head) + r"\d+" + re.escape(tail.lstrip("#")), name) is not None


def _is(a: Path, b: Path) -> bool:
    """The same file: the same normalised path, or (where both exist) the same inode."""
    if os.path.normpath(os.path.abspath(a)) == os.path.normpath(os.path.abspath(b)):
        return True
    try:
        return os.path.samefile(a, b)
    except OSError:
        return False
