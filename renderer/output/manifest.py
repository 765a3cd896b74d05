"""The manifest beside every output (OUT.json): what was rendered, from what, and is it done.

`--resume` trusts an output only when its manifest says it is complete, for the same resolved scene
(hashed with the assets' contents, not their paths, so two checkouts agree), the same frames, the
same pass and the same cappa version, and the file on disk has the sha256 the manifest recorded.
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
import time
from collections.abc import Callable, Iterator, Sequence
from datetime import UTC, datetime
from pathlib import Path
from typing import Any, TypeGuard

from renderer import __version__
from renderer.errors import SceneError
from renderer.output.commit import commit, open_temporary, temporary_beside, writing
from renderer.output.sinks import frame_number
from renderer.scene.assets import asset_values, map_assets
from renderer.scene.model import Scene

Record = dict[str, Any]  # a manifest, as JSON data
MAX_BYTES = 4 << 20  # a manifest is a few KB; a bigger file is not one of ours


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
    """An incomplete manifest for the work `key` (from `work`)."""
    now = time.time_ns()
    return {
        **key,
        "complete": False,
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


def finish(
    manifest: Record, output: Path, wall_s: float, first_frame_s: float, content: Path | None = None
) -> Record:
    """The complete manifest; `content`: the finished file of a single-file output (still under
    its temporary name), whose size and sha256 it records."""
    frames = manifest["frames"]["count"]
    manifest = dict(manifest, complete=True, finished=_now())
    manifest["timings"] = {
        "wall_s": round(wall_s, 3),
        "fps": round(frames / wall_s, 3) if wall_s > 0 else None,
        "first_frame_s": round(first_frame_s, 3),
    }
    if content is not None:
        manifest.update(describe_content(content))
    return manifest


def describe_content(content: Path) -> Record:
    return {"size_bytes": content.stat().st_size, "sha256": content_digest(content)}


def merge(parts: list[Record], output: Path, content: Path | None = None) -> Record:
    """One manifest for consecutive parts of the same work (a join, or a chunked render)."""
    head, tail = parts[0], parts[-1]
    record = dict(head, output=str(output), complete=all(p.get("complete") for p in parts))
    record["frames"] = {
        "first": head["frames"]["first"],
        "last": tail["frames"]["last"],
        "count": sum(p["frames"]["count"] for p in parts),
    }
    record["finished"] = tail.get("finished")
    starts = [p["started_ns"] for p in parts if isinstance(p.get("started_ns"), int)]
    record["started_ns"] = min(starts) if len(starts) == len(parts) else None
    record["runs_ns"] = sorted({r for p in parts for r in runs_began(p)})  # each part's own
    wall = sum((p.get("timings") or {}).get("wall_s") or 0 for p in parts)
    record["timings"] = {"wall_s": round(wall, 3), "parts": [p.get("timings") for p in parts]}
    record.pop("size_bytes", None)
    record.pop("sha256", None)
    if content is not None:
        record.update(describe_content(content))
    return record


def write_temporary(path: Path, manifest: Record) -> Path:
    """The manifest, complete, in a temporary file beside `path` (committed with its output)."""
    temp = temporary_beside(path)
    try:
        with writing(path), open_temporary(temp) as f:
            f.write((json.dumps(manifest, indent=2) + "\n").encode())
    except BaseException:
        temp.unlink(missing_ok=True)
        raise
    return temp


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
        if Path(path).stat().st_size > MAX_BYTES:
            problem = f"larger than {MAX_BYTES >> 20} MB"
        else:
            data: Record = json.loads(Path(path).read_bytes())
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
    if not same_work(manifest, expected) or not manifest.get("complete"):
        return False
    if manifest.get("frames") != expected["frames"] or manifest.get("sha256") is None:
        return False
    try:
        if output.stat().st_size != manifest.get("size_bytes"):
            return False  # cheap to see; the hash below is what decides
        return bool(content_digest(output) == manifest["sha256"])
    except OSError:
        return False


def frames_done(output: Path, expected: Record, frame_path: Callable[[int], Path]) -> set[int]:
    """Frames of a PNG sequence already on disk from the same work: the expected frames whose
    file, whole (ending with its IEND), was last written by a run of this work. The writer is
    told by the clock: of the runs whose manifests in the folder name that file for a frame in
    their span (any pattern: f_#.png and f_##.png both make f_10.png), the one that began last
    before the file was written. A run stopped part-way is taken to have written all its span,
    so a frame it may have reached is drawn again; so is one a file system's coarse times make
    look older than its run."""
    runs = [
        (began, same_work(m, expected), Path(str(m.get("output"))).name, m["frames"])
        for m in _records(output.parent)
        if isinstance(m.get("frames"), dict)
        for began in runs_began(m)
    ]
    wanted = expected["frames"]
    done: set[int] = set()
    for k in range(wanted["first"], wanted["last"] + 1):
        path = frame_path(k)
        try:
            written = path.stat().st_mtime_ns
        except OSError:
            continue
        writers = [
            (began, ours)
            for began, ours, pattern, span in runs
            if began <= written
            and span.get("first", 0) <= k <= span.get("last", -1)
            and frame_number(pattern, path.name) == k
        ]
        if writers and max(writers)[1] and _ends_whole(path):
            done.add(k)
    return done


def runs_began(manifest: Record) -> list[int]:
    """When each run that wrote into a manifest's work began (a resumed work has several; a
    manifest of before they were kept, its work's start)."""
    runs = manifest.get("runs_ns")
    if isinstance(runs, list) and all(isinstance(r, int) for r in runs):
        return runs
    began = manifest.get("started_ns")
    return [began] if isinstance(began, int) else []


def work_runs(output: Path, expected: Record) -> list[int]:
    """Every run's start of the same work at this sequence's pattern, earliest (the work's own
    start) first: a render that resumes it keeps them, so the frames they wrote stay this
    work's."""
    return sorted({r for m in _same_work(output, expected) for r in runs_began(m)})


def _ends_whole(path: Path) -> bool:
    """A PNG that ends with its IEND chunk (a frame cut short since it was written does not)."""
    try:
        with open(path, "rb") as f:
            f.seek(-12, os.SEEK_END)
            return f.read(12) == b"\x00\x00\x00\x00IEND\xaeB`\x82"
    except OSError:
        return False


def _records(folder: Path, prefix: str = "") -> Iterator[Record]:
    """Every manifest in a folder that can be read (whose file name starts with `prefix`)."""
    if folder.is_dir():
        for entry in folder.iterdir():
            if entry.name.startswith(prefix) and entry.name.endswith(".json"):
                manifest = read(entry)
                if manifest is not None:
                    yield manifest


def _same_work(output: Path, expected: Record) -> Iterator[Record]:
    """The manifests of a sequence's pattern that describe `expected`'s work and its start."""
    for manifest in _records(output.parent, output.name + "."):
        if same_work(manifest, expected) and isinstance(manifest.get("started_ns"), int):
            yield manifest


def _now() -> str:
    return datetime.now(UTC).isoformat(timespec="seconds")
