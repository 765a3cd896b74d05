"""Join MP4 parts (shards) into one file without re-encoding: ffmpeg's concat demuxer, stream copy.

Parts must agree on codec, size, frame rate and pixel format; where they carry manifests, they
must also be the same work (scene hash, pass, cappa version), hold the content their manifest's
sha256 says, and follow each other frame by frame in the order given. A join is whole or refused:
its parts' manifests must hold every frame of the clip, unless it is asked for as an excerpt
(whose manifest then says so, and never that it is complete). The joined file and its manifest
are committed together, like every output.
"""

from __future__ import annotations

import itertools
import json
import typing
from pathlib import Path
from typing import Any

from renderer.errors import EncoderError, SceneError
from renderer.notices import warn
from renderer.output import ffmpeg, manifest
from renderer.output.commit import claim, commit, discard, temporary_beside
from renderer.output.formats import check_in_the_way, check_not_inputs, format_of, manifest_path
from renderer.output.verify import check_video

_HEADER_KEYS = ("codec", "size", "pix_fmt")  # as imageio reads them
_STREAM_KEYS = (*_HEADER_KEYS, "frame rate")


def stream_info(path: Path) -> dict[str, Any]:
    import imageio_ffmpeg

    if not path.is_file():
        raise SceneError(f"{path}: no such file")
    ffmpeg.exe()  # none to run is said as such, not as a part that cannot be read
    reader = imageio_ffmpeg.read_frames(ffmpeg.url(path))
    try:
        meta = next(reader)
    except (RuntimeError, OSError, StopIteration) as exc:
        raise SceneError(f"{path}: not a readable video: {ffmpeg.reason(str(exc), 0)}") from None
    finally:
        reader.close()
    info = {k: meta.get(k) for k in _HEADER_KEYS}
    try:
        return {**info, "frame rate": ffmpeg.frame_rate(path)}
    except EncoderError as exc:
        raise SceneError(str(exc)) from None


count_frames = ffmpeg.count_frames


def check_parts(parts: list[Path]) -> list[dict[str, Any] | None]:
    """The parts' manifests (None where a part has none), after checking the parts fit together:
    the same stream settings, the same work, and frame after frame with no gap."""
    if len(parts) < 1:
        raise SceneError("concat: give at least one part")
    for part in parts:
        if not format_of(part).joinable:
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
    manifests = [manifest.read(manifest_path(p), strict=True) for p in parts]
    known = [(p, m) for p, m in zip(parts, manifests, strict=True) if m is not None]
    for p, m in known:
        if m.get("sha256") and manifest.content_digest(p) != m["sha256"]:
            raise SceneError(
                f"{p}: not the file its manifest describes (sha256 differs: truncated or changed "
                "since it was rendered)"
            )
        if not manifest.is_done(m):
            raise SceneError(f"{p}: its manifest says its render did not finish")
    for (p, m), (q, n) in itertools.pairwise(known):
        if not manifest.same_work(n, m):
            raise SceneError(f"{q}: its manifest is for other work than {p}'s: {_differs(m, n)}")
    for (p, m), (q, n) in itertools.pairwise(known):
        start, end = n["frames"]["first"], m["frames"]["last"]
        if start > end + 1:
            raise SceneError(
                f"concat: {_frames(end + 1, start - 1)} of the clip are missing: no part between "
                f"{p} and {q} holds them"
            )
        if start != end + 1:
            order = sorted(known, key=lambda pm: pm[1]["frames"]["first"])
            raise SceneError(
                f"{q}: starts at frame {start} but {p} ends at {end}; parts in frame order: "
                f"{' '.join(str(x) for x, _ in order)}"
            )
    return manifests


def _differs(a: dict[str, Any], b: dict[str, Any]) -> str:
    """Which of the work's keys two manifests disagree on, with the first scene value that does."""
    said = []
    for key, what in (("cappa", "cappa version"), ("pass", "pass")):
        if a.get(key) != b.get(key):
            said.append(f"{what} {b.get(key)} vs {a.get(key)}")
    if a.get("scene_hash") != b.get("scene_hash"):
        where = _first_difference(a.get("scene"), b.get("scene"))
        said.append(f"scene ({where})" if where else "scene (its assets' content)")
    return ", ".join(said)


def _first_difference(a: object, b: object, path: str = "") -> str | None:
    """`key.path b vs a` for the first value that differs between two resolved scenes."""
    if isinstance(a, dict) and isinstance(b, dict):
        for key in [*a, *(k for k in b if k not in a)]:
            found = _first_difference(a.get(key), b.get(key), f"{path}.{key}" if path else key)
            if found:
                return found
        return None
    if a != b and path not in ("name",):
        return f"{path} {json.dumps(b)} vs {json.dumps(a)}"
    return None


def _frames(first: int, last: int) -> str:
    return f"frame {first}" if first == last else f"frames {first}-{last}"


def check_whole(
    parts: list[Path], manifests: list[dict[str, Any] | None], span: range | None = None
) -> None:
    """A join that is not an excerpt holds every frame of `span` (default: the whole clip its
    parts' manifests name); else refused, naming the frames that are missing."""
    for part, record in zip(parts, manifests, strict=True):
        if record is None or not isinstance(record.get("total_frames"), int):
            raise SceneError(
                f"{part}: no manifest ({manifest_path(part)}) says which frames of which clip it "
                "holds; join it with --excerpt to take the parts as they are"
            )
    known = typing.cast(list[dict[str, Any]], manifests)
    wanted = span if span is not None else range(known[0]["total_frames"])
    first, last = known[0]["frames"]["first"], known[-1]["frames"]["last"]
    missing = [
        _frames(a, b) for a, b in ((wanted.start, first - 1), (last + 1, wanted.stop - 1)) if a <= b
    ]
    if missing:
        whole = _frames(wanted.start, wanted.stop - 1)
        raise SceneError(
            f"concat: {' and '.join(missing)} of the clip's {whole} are missing: no part holds "
            "them; give every part, or --excerpt to join only these"
        )


def concat(parts: list[Path], output: Path, excerpt: bool = False) -> dict[str, Any]:
    """Join `parts` into `output` atomically; returns the joined file's manifest data. Unless
    `excerpt`, the parts must make the whole clip."""
    parts, output = [Path(p) for p in parts], Path(output)
    if not format_of(output).joinable:
        raise SceneError(f"-o {output}: concat writes an .mp4")
    record_file = manifest_path(output)
    check_not_inputs(output, record_file, [*parts, *(manifest_path(p) for p in parts)])
    check_in_the_way(output, [record_file])
    with claim(output, stale=[output.name, record_file.name]):
        return join_parts(parts, output, excerpt)


def join_parts(
    parts: list[Path],
    output: Path,
    excerpt: bool = False,
    span: range | None = None,
    run: tuple[float, int] | None = None,
) -> dict[str, Any]:
    """`concat` for a caller that has claimed `output` already; `span`: the frames the join must
    hold (default: the clip's); `run`: the time the parts took together and the frames they drew,
    where one run made them."""
    record_file = manifest_path(output)
    manifests = check_parts(parts)
    if not excerpt:
        check_whole(parts, manifests, span)
    counts = []
    for part, record in zip(parts, manifests, strict=True):
        counts.append(count_frames(part))
        if record is not None and counts[-1] != record["frames"]["count"]:
            raise SceneError(
                f"{part}: holds {counts[-1]} frames, its manifest says "
                f"{record['frames']['count']} (truncated?)"
            )
    _say_what_is_replaced(output, manifests, sum(counts))
    temp = temporary_beside(output)
    listing = temporary_beside(output, suffix=".txt")
    try:
        ffmpeg.join(parts, temp, listing, _fps(parts[0], manifests[0]), output)
        check_video(temp, output, sum(counts), *stream_info(parts[0])["size"])
        joined = count_frames(temp)
        if joined != sum(counts):
            raise EncoderError(
                f"{output}: the join has {joined} frames, the parts {sum(counts)} "
                f"({', '.join(f'{p}: {c}' for p, c in zip(parts, counts, strict=True))})"
            )
        record = _joined_manifest(parts, manifests, output, counts, temp, run)
        record_temp = manifest.write_temporary(record_file, record)
    except BaseException:
        discard(temp)
        raise
    finally:
        discard(listing)
    commit([(temp, output), (record_temp, record_file)])
    return record


def _fps(part: Path, record: dict[str, Any] | None) -> float:
    """The parts' frame rate: as their scene says, else as the first part's stream says."""
    try:
        return float(record["scene"]["output"]["fps"])  # type: ignore[index]
    except (TypeError, KeyError, ValueError):
        rate = ffmpeg.frame_rate(part).split(" ", 1)[0]
        return float(rate[:-1]) * 1000 if rate.endswith("k") else float(rate)


def _say_what_is_replaced(
    output: Path, manifests: list[dict[str, Any] | None], frames: int
) -> None:
    """A join that holds less than the complete output it replaces (fewer frames, or not all of
    its frames: some of the shards only) still replaces it, as asked, and says so."""
    earlier = manifest.read(manifest_path(output)) if output.exists() else None
    if earlier is None or not earlier.get("complete"):
        return
    held = earlier["frames"]
    known = [m for m in manifests if m is not None]
    if len(known) == len(manifests):  # the join's frames are known, not only counted
        first, last = known[0]["frames"]["first"], known[-1]["frames"]["last"]
        if first <= held["first"] and held["last"] <= last:
            return
        joined = f"frames {first}-{last}"
    elif frames >= held["count"]:
        return
    else:
        joined = f"{frames} frames"
    warn(f"{output}: replacing its frames {held['first']}-{held['last']} with the join's {joined}")


def _joined_manifest(
    parts: list[Path],
    manifests: list[dict[str, Any] | None],
    output: Path,
    counts: list[int],
    content: Path,
    run: tuple[float, int] | None,
) -> dict[str, Any]:
    known = [m for m in manifests if m is not None]
    if len(known) == len(manifests):
        record = manifest.merge(known, output, content, *(run or (None, None)))
    else:  # an excerpt of parts from elsewhere: what is known is what the file holds
        total = sum(counts)
        record = {"output": str(output), "done": True, "complete": False, "excerpt": True}
        record.update(manifest.describe_content(content))
        record["frames"] = {"first": 0, "last": total - 1, "count": total}
    record["parts"] = [str(p) for p in parts]
    return record
