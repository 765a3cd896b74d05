"""The files a scene names, found and checked: each asset name becomes an absolute path, or one
line naming the key that points nowhere or at an image that cannot be one."""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from renderer.errors import SceneError
from renderer.resources import find_asset
from renderer.scene.assets import KeyPath, map_assets
from renderer.scene.images import check_heights, open_image, require_square, verify_image
from renderer.scene.model import Scene
from renderer.scene.origins import dotted, given_by_override, origin_of
from renderer.scene.yaml_reader import Where, one_line

MAX_ARRAY_PIXELS = 64 << 20  # the envelopes' texture array: 256 MB as RGBA

# Files this process has checked whole, by what identifies their content on disk: a sweep of
# variants loads the same assets for every variant. Any write to a file changes its ctime.
_VERIFIED: set[tuple[str, int, int, int, int, int]] = set()


def _identity(path: str) -> tuple[str, int, int, int, int, int]:
    info = os.stat(path)
    return (path, info.st_dev, info.st_ino, info.st_size, info.st_mtime_ns, info.st_ctime_ns)


def resolve_assets(
    scene: Scene, where: Where, base_dir: Path | None, command_dir: Path | None = None
) -> Scene:
    """Replace asset names by absolute paths, or fail naming the key that points nowhere or at
    an image that cannot be one (its header read and its size checked, then, with every size
    within its limits, the whole file: images.verify_image). A relative path is from `base_dir`
    (the scene file's folder), or from `command_dir` (default: the current folder) where an
    override on the command line gave it."""

    sizes: dict[KeyPath, tuple[int, int]] = {}
    to_check: list[tuple[str, str, str]] = []  # (origin, field, path): whole files, checked last

    def find(name: str, path: KeyPath) -> str:
        origin, field = origin_of(path, where), dotted(path)
        at = str(origin)
        try:
            given = given_by_override(origin)  # on the command line: from where it was given
            found = find_asset(name, *([command_dir or Path.cwd()] if given else []), base_dir)
        except (OSError, ValueError, RuntimeError) as exc:  # a name too long, ~nobody/, …
            raise SceneError(f"{at}: {field}: cannot open '{name}': {one_line(exc)}") from None
        if found is None:
            raise SceneError(f"{at}: {field}: file not found: '{name}'")
        try:
            with open_image(str(found), field) as image:
                if path == ("terrain", "heightmap"):
                    require_square(image, str(found), field)
                sizes[path] = image.size
        except SceneError as exc:
            raise SceneError(f"{at}: {exc}") from None
        to_check.append((at, field, str(found)))
        return str(found)

    resolved = map_assets(scene, find)
    # The envelopes are one texture array, every layer the first one's size.
    first = ("balloons", "envelope_textures", 0)
    count = len(scene.balloons.envelope_textures)
    layers = count * sizes[first][0] * sizes[first][1]
    if layers > MAX_ARRAY_PIXELS:
        width, height = sizes[first]
        raise SceneError(
            f"{origin_of(first, where)}: balloons.envelope_textures: {count}"
            f" layers of {width}x{height} are more than {MAX_ARRAY_PIXELS >> 20} Mpixels in all"
        )

    # Only within every size limit is each file read whole (images.verify_image), on threads:
    # inflating is most of it and zlib lets go of the GIL. The first failure in order is said.
    def check(at: str, field: str, found: str) -> None:
        try:
            identity = _identity(found)
        except OSError:
            identity = None  # open_image says why
        if identity in _VERIFIED:
            return
        try:
            with open_image(found, field) as image:
                verify_image(image, found, field)
                # The values' range of a float or 32-bit map: decoded just now (verify_image
                # decodes every format but PNG, whose 16 bits cannot leave the range).
                if field == "terrain.heightmap" and image.format != "PNG":
                    check_heights(image, found, field)
        except SceneError as exc:
            raise SceneError(f"{at}: {exc}") from None
        if identity is not None:
            _VERIFIED.add(identity)

    with ThreadPoolExecutor(min(4, len(to_check) or 1)) as pool:
        for done in [pool.submit(check, *item) for item in to_check]:
            done.result()
    return resolved
