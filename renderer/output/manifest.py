"""The manifest beside every output (OUT.json): what was rendered, from what, and is it done.

`--resume` trusts an output only when its manifest says it is done, for the same resolved scene
(hashed with the assets' contents, not their paths, so two checkouts agree), the same frames, the
same pass and the same cappa version, and the file on disk has the sha256 the manifest recorded.
A PNG sequence's manifest records each frame's sha256 as the frame lands (`FrameJournal`), so a
frame is the work's own when its content is what the work wrote, whoever wrote there since.
A manifest is read through a schema: one that does not fit it (hand-edited, truncated, another
tool's) is no manifest at all, so it can never make cappa skip work or do unbounded work.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import os
import platform
import stat
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from datetime import UTC, datetime
from pathlib import Path
from typing import Any, TypeGuard

from renderer import __version__
from renderer.errors import SceneError
from renderer.output.commit import commit, temporary_holding
from renderer.resources import read_bounded
from renderer.scene.assets import asset_values, map_assets
from renderer.scene.model import Scene

Record = dict[str, Any]  # a manifest, as JSON data
MAX_BYTES = 64 << 20  # a few KB, and ~50 bytes a frame of a sequence: past this, not one of ours
FRAME_DIGEST = 32  # hex digits of a frame's sha256 a sequence's manifest keeps (128 bits)
JOURNAL_S = 2.0  # a sequence's manifest is rewritten with its new frames at most this often


def scene_dict(scene: Scene) -> Record:
    """The resolved scene as plain JSON data (asset paths absolute)."""
    data: Record = json.loads(json.dumps(dataclasses.asdict(scene)))
    return data


@functools.lru_cache(maxsize=64)
def _file_digest(path: str, mtime_ns: int, size: int) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def file_digest(path: str | Path) -> str:
    st = os.stat(path)
    return _file_digest(str(path), st.st_mtime_ns, st.st_size)


def content_digest(path: str | Path) -> str:
    """sha256 of a file as it is now (never cached: this is what --resume trusts)."""
    return _file_digest.__wrapped__(str(path), 0, 0)


def input_files(scene: Scene) -> list[str]:
    """The asset files a scene reads (an output must never replace one)."""
    return asset_values(scene)


def scene_hash(scene: Scene) -> str:
    """sha256 of the resolved scene, assets by content (not path); the name draws nothing."""
    data = scene_dict(map_assets(scene, lambda path, _: file_digest(path)))
    data.pop("name", None)
    canonical = json.dumps(data, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(canonical.encode()).hexdigest()


def manifest_path(output: Path, frames: range | None = None, total: int | None = None) -> Path:
    from renderer.output.formats import manifest_path as path_of

    return path_of(output, frames, total)


def frames_entry(frames: range) -> Record:
    return {"first": frames[0], "last": frames[-1], "count": len(frames)}


def work(scene: Scene, frames: range, pass_name: str) -> Record:
    """What identifies a render's work: cappa version, scene hash, pass and frames."""
    return {
        "cappa": __version__,
        "scene_hash": scene_hash(scene),
        "pass": pass_name,
        "frames": frames_entry(frames),
    }


def new_manifest(
    scene: Scene,
    source: str,
    overrides: Sequence[str],
    output: Path,
    key: Record,
    gl: Record,
) -> Record:
    """An unfinished manifest for the work `key` (from `work`)."""
    now = time.time_ns()
    return {
        **key,
        "done": False,  # every frame of `frames` is there
        "complete": False,  # done, and `frames` is the whole clip
        "excerpt": not _whole_clip(key["frames"], scene.output.frames),
        "output": str(output),
        "scene_source": source,
        "overrides": list(overrides),
        "seed": scene.seed,
        "total_frames": scene.output.frames,
        "gl": gl,
        "host": platform.node(),
        "started": _now(),
        # The clock when the work began: a PNG sequence's frames of this work are files written
        # after it (frames_done), not those of an earlier render to the same pattern.
        "started_ns": now,
        "runs_ns": [now],  # when each run of the work began (resumed: several)
        "scene": scene_dict(scene),
    }


def _whole_clip(frames: Record, total: object) -> bool:
    return bool(frames["first"] == 0 and frames["count"] == total)


def is_done(manifest: Record) -> bool:
    """Every frame the manifest names is there (a shard's or an excerpt's too; a manifest of
    before `done` was kept said so by `complete`)."""
    return manifest.get("done", manifest.get("complete")) is True


def finish(
    manifest: Record,
    output: Path,
    wall_s: float,
    first_frame_s: float,
    content: Path | None = None,
    drawn: int | None = None,
) -> Record:
    """The finished manifest: done, and complete only if it holds the whole clip; `content`: the
    finished file of a single-file output (still under its temporary name), whose size and sha256
    it records; `drawn`: the frames this run drew (fewer than `frames` where it resumed)."""
    frames = manifest["frames"]["count"]
    whole = _whole_clip(manifest["frames"], manifest.get("total_frames"))
    manifest = dict(manifest, done=True, complete=whole, excerpt=not whole, finished=_now())
    manifest["drawn"] = frames if drawn is None else drawn
    manifest["timings"] = {
        "wall_s": round(wall_s, 3),
        "fps": round(manifest["drawn"] / wall_s, 3) if wall_s > 0 else None,
        "first_frame_s": round(first_frame_s, 3),
    }
    if content is not None:
        manifest.update(describe_content(content))
    return manifest


def describe_content(content: Path) -> Record:
    return {"size_bytes": content.stat().st_size, "sha256": content_digest(content)}


def merge(
    parts: list[Record],
    output: Path,
    content: Path | None = None,
    wall_s: float | None = None,
    drawn: int | None = None,
) -> Record:
    """One manifest for consecutive parts of the same work (a join, or a chunked render);
    `wall_s` and `drawn`: the time the whole took and the frames it drew, where one run made it
    (its parts may have run side by side, or been finished by an earlier run)."""
    head, tail = parts[0], parts[-1]
    frames = {
        "first": head["frames"]["first"],
        "last": tail["frames"]["last"],
        "count": sum(p["frames"]["count"] for p in parts),
    }
    done = all(map(is_done, parts))
    whole = done and _whole_clip(frames, head.get("total_frames"))
    record: Record = dict(head, output=str(output), done=done, complete=whole, excerpt=not whole)
    record["frames"] = frames
    record["finished"] = tail.get("finished")
    if drawn is None:
        drawn = sum(d for p in parts if isinstance(d := p.get("drawn"), int))
    record["drawn"] = drawn
    starts = [p["started_ns"] for p in parts if isinstance(p.get("started_ns"), int)]
    record["started_ns"] = min(starts) if len(starts) == len(parts) else None
    record["runs_ns"] = sorted({r for p in parts for r in runs_began(p)})  # each part's own
    timings: Record = {
        "parts_wall_s": round(sum((p.get("timings") or {}).get("wall_s") or 0 for p in parts), 3),
        "parts": [p.get("timings") for p in parts],
    }
    if wall_s is not None:
        fps = round(record["drawn"] / wall_s, 3) if wall_s > 0 else None
        timings.update(wall_s=round(wall_s, 3), fps=fps)
    record["timings"] = timings
    digests = {k: v for p in parts for k, v in (p.get("frame_sha256") or {}).items()}
    if digests:  # a sequence's chunks: every frame's
        record["frame_sha256"] = digests
    record.pop("size_bytes", None)
    record.pop("sha256", None)
    if content is not None:
        record.update(describe_content(content))
    return record


def write_temporary(path: Path, manifest: Record) -> Path:
    """The manifest, complete, in a temporary file beside `path` (committed with its output)."""
    return temporary_holding(path, (json.dumps(manifest, indent=2) + "\n").encode())


def write(path: Path, manifest: Record) -> None:
    """Atomically, like every output."""
    commit([(write_temporary(path, manifest), path)])


def check(data: object) -> str | None:
    """None if `data` is a manifest cappa can trust the shape of, else the first problem."""
    from renderer.output.manifest_shape import problem  # pydantic: only where one is read

    return problem(data)


def read(path: Path, strict: bool = False) -> Record | None:
    """The manifest at `path`, or None if there is none or (unless `strict`: a SceneError) it is
    not a valid one."""
    problem = None
    try:
        data: Record = json.loads(read_bounded(Path(path), MAX_BYTES))
        problem = check(data)
    except FileNotFoundError:
        return None
    except (OSError, ValueError, RecursionError) as exc:
        problem = f"unreadable ({exc.strerror if isinstance(exc, OSError) else 'not JSON'})"
    if problem is None:
        return data
    if strict:
        raise SceneError(f"{path}: not a valid cappa manifest: {problem}")
    return None


def same_work(manifest: Record | None, expected: Record) -> TypeGuard[Record]:
    """Does this manifest describe the same work (scene, pass, version) as `expected` (`work`)?"""
    if manifest is None:
        return False
    return all(manifest.get(k) == expected[k] for k in ("cappa", "scene_hash", "pass"))


def is_complete_output(manifest_file: Path, expected: Record, output: Path) -> bool:
    """Whether `manifest_file` records a finished video/GIF of exactly the expected work and
    frames, and `output` is that file, intact on disk."""
    manifest = read(manifest_file)
    if not same_work(manifest, expected) or not is_done(manifest):
        return False
    if manifest.get("frames") != expected["frames"] or manifest.get("sha256") is None:
        return False
    try:
        if output.stat().st_size != manifest.get("size_bytes"):
            return False  # cheap to see; the hash below is what decides
        return bool(content_digest(output) == manifest["sha256"])
    except OSError:
        return False


def frames_done(
    output: Path, expected: Record, digest_of: Callable[[int], str | None]
) -> dict[int, str]:
    """Frames of a PNG sequence already on disk from the same work, with their digests: the
    expected frames whose file holds what a manifest of this work in the folder (any pattern:
    f_#.png and f_##.png both make f_10.png) recorded for that frame. Told by content, never by
    the clock: a frame another scene, a still or a damaged write left there is drawn again."""
    recorded: dict[int, set[str]] = {}
    for m in _records(output.parent):
        if same_work(m, expected):
            for key, digest in (m.get("frame_sha256") or {}).items():
                recorded.setdefault(int(key), set()).add(digest)
    wanted = expected["frames"]
    done: dict[int, str] = {}
    for k in range(wanted["first"], wanted["last"] + 1):
        if k in recorded:
            digest = digest_of(k)  # frame_digest of its file (or of its files)
            if digest in recorded[k]:
                done[k] = digest
    return done


def frame_digest(path: Path) -> str | None:
    """A frame file's digest as a sequence's manifest records it; None unless it is a regular
    file (not a link, nor a FIFO, which would block) that can be read."""
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_CLOEXEC)
    except OSError:
        return None
    with open(fd, "rb") as f:
        try:
            if not stat.S_ISREG(os.fstat(f.fileno()).st_mode):
                return None
            digest = hashlib.sha256()
            for block in iter(lambda: f.read(1 << 20), b""):
                digest.update(block)
        except OSError:
            return None
    return digest.hexdigest()[:FRAME_DIGEST]


class FrameJournal:
    """A sequence's manifest kept up to date as its frames land: each frame's digest is noted
    (from the writer threads) and the manifest, still incomplete, rewritten at most every
    JOURNAL_S and always by `flush`, so a render stopped part-way leaves a manifest that names
    the frames it finished, by content, for `--resume`."""

    def __init__(self, path: Path, record: Record, done: dict[int, str]):
        self.path, self.record = path, record
        record["frame_sha256"] = {str(k): digest for k, digest in sorted(done.items())}
        self.lock = threading.Lock()
        self.written = time.monotonic()

    def note(self, frame: int, digest: str) -> None:
        with self.lock:
            self.record["frame_sha256"][str(frame)] = digest[:FRAME_DIGEST]
            if time.monotonic() - self.written >= JOURNAL_S:
                self._write()

    def flush(self) -> None:
        with self.lock:
            self._write()

    def _write(self) -> None:
        write(self.path, self.record)
        self.written = time.monotonic()


def runs_began(manifest: Record) -> list[int]:
    """When each run that wrote into a manifest's work began (a resumed work has several; a
    manifest of before they were kept, its work's start)."""
    runs = manifest.get("runs_ns")
    if isinstance(runs, list) and all(isinstance(r, int) for r in runs):
        return runs
    began = manifest.get("started_ns")
    return [began] if isinstance(began, int) else []


def _records(folder: Path) -> Iterator[Record]:
    """Every manifest in a folder that can be read."""
    if folder.is_dir():
        for entry in folder.iterdir():
            if entry.name.endswith(".json"):
                manifest = read(entry)
                if manifest is not None:
                    yield manifest


def _now() -> str:
    return datetime.now(UTC).isoformat(timespec="seconds")
