"""The manifest beside every output (OUT.json): what was rendered, from what, and is it done.

`--resume` trusts an output only when its manifest says it is complete, for the same resolved scene
(hashed with the assets' contents, not their paths, so two checkouts agree), the same frames, the
same pass and the same cappa version, and the file on disk is the size the manifest recorded.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import os
import platform
from datetime import UTC, datetime
from pathlib import Path

from . import __version__
from .scene import Scene
from .sinks import temporary_beside


def scene_dict(scene: Scene) -> dict:
    """The resolved scene as plain JSON data (asset paths absolute)."""
    return json.loads(json.dumps(dataclasses.asdict(scene)))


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


def scene_hash(scene: Scene) -> str:
    """sha256 of the resolved scene, assets by content (not path); the name draws nothing."""
    data = scene_dict(scene)
    data.pop("name", None)
    t, b = data["terrain"], data["balloons"]
    t["heightmap"] = file_digest(t["heightmap"])
    t["textures"] = [file_digest(p) for p in t["textures"]]
    b["basket_texture"] = file_digest(b["basket_texture"])
    b["envelope_textures"] = [file_digest(p) for p in b["envelope_textures"]]
    canonical = json.dumps(data, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(canonical.encode()).hexdigest()


def manifest_path(output: Path, frames: range | None = None, total: int | None = None) -> Path:
    """OUT.json; a PNG sequence rendered in part has one per part (OUT.A-B.json), so shards
    writing into the same numbered pattern never overwrite each other's manifest."""
    output = Path(output)
    partial = frames is not None and total is not None and len(frames) != total
    if output.suffix.lower() == ".png" and partial:
        return output.with_name(f"{output.name}.{frames[0]}-{frames[-1]}.json")
    return output.with_name(output.name + ".json")


def frames_entry(frames: range) -> dict:
    return {"first": frames[0], "last": frames[-1], "count": len(frames)}


def work(scene: Scene, frames: range, pass_name: str) -> dict:
    """What identifies a render's work: cappa version, scene hash, pass and frames."""
    return {
        "cappa": __version__,
        "scene_hash": scene_hash(scene),
        "pass": pass_name,
        "frames": frames_entry(frames),
    }


def new_manifest(scene: Scene, source: str, overrides, output: Path, key: dict, gl: dict) -> dict:
    """An incomplete manifest for the work `key` (from `work`)."""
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
        "scene": scene_dict(scene),
    }


def finish(manifest: dict, output: Path, wall_s: float, first_frame_s: float) -> dict:
    frames = manifest["frames"]["count"]
    manifest = dict(manifest, complete=True, finished=_now())
    manifest["timings"] = {
        "wall_s": round(wall_s, 3),
        "fps": round(frames / wall_s, 3) if wall_s > 0 else None,
        "first_frame_s": round(first_frame_s, 3),
    }
    if output.suffix.lower() != ".png":
        manifest["size_bytes"] = output.stat().st_size
    return manifest


def merge(parts: list[dict], output: Path) -> dict:
    """One manifest for consecutive parts of the same work (a join, or a chunked render)."""
    head, tail = parts[0], parts[-1]
    record = dict(head, output=str(output), complete=all(p.get("complete") for p in parts))
    record["frames"] = {
        "first": head["frames"]["first"],
        "last": tail["frames"]["last"],
        "count": sum(p["frames"]["count"] for p in parts),
    }
    record["finished"] = tail.get("finished")
    wall = sum((p.get("timings") or {}).get("wall_s") or 0 for p in parts)
    record["timings"] = {"wall_s": round(wall, 3), "parts": [p.get("timings") for p in parts]}
    record.pop("size_bytes", None)
    if output.suffix.lower() != ".png":
        record["size_bytes"] = output.stat().st_size
    return record


def write(path: Path, manifest: dict) -> None:
    """Atomically, like every output."""
    temp = temporary_beside(path)
    try:
        temp.write_text(json.dumps(manifest, indent=2) + "\n")
        os.replace(temp, path)
    except BaseException:
        temp.unlink(missing_ok=True)
        raise


def read(path: Path) -> dict | None:
    try:
        data = json.loads(Path(path).read_text())
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) else None


def same_work(manifest: dict | None, expected: dict) -> bool:
    """Does this manifest describe the same work (scene, pass, version) as `expected` (`work`)?"""
    if manifest is None:
        return False
    return all(manifest.get(k) == expected[k] for k in ("cappa", "scene_hash", "pass"))


def is_complete_output(manifest: dict | None, expected: dict, output: Path) -> bool:
    """A finished video/GIF of exactly the expected work and frames, intact on disk."""
    if not same_work(manifest, expected) or not manifest.get("complete"):
        return False
    if manifest.get("frames") != expected["frames"]:
        return False
    try:
        return output.stat().st_size == manifest.get("size_bytes")
    except OSError:
        return False


def frames_done(output: Path, expected: dict, frame_path) -> set[int]:
    """Frames of a PNG sequence already on disk from the same work: any manifest of this pattern
    (complete or not; each PNG is renamed into place only when whole) that covers them."""
    folder, prefix = output.parent, output.name + "."
    done: set[int] = set()
    if not folder.is_dir():
        return done
    for entry in folder.iterdir():
        if not (entry.name.startswith(prefix) and entry.name.endswith(".json")):
            continue
        manifest = read(entry)
        if not same_work(manifest, expected):
            continue
        span = manifest.get("frames") or {}
        first, last = span.get("first"), span.get("last")
        if not (isinstance(first, int) and isinstance(last, int)):
            continue
        done.update(k for k in range(first, last + 1) if frame_path(k).is_file())
    return done


def _now() -> str:
    return datetime.now(UTC).isoformat(timespec="seconds")
