"""Where the shaders, scenes and assets are, in a checkout and in an installed wheel alike, and
where what is worth keeping between runs (bakes, the scene's validator) is kept."""

import contextlib
import errno
import hashlib
import os
import stat
import tempfile
from pathlib import Path

_PACKAGE = Path(__file__).resolve().parent
# An installed wheel carries them under renderer/_data; a checkout (or editable install) has them
# at the top level of the repository.
_ROOT = _PACKAGE / "_data" if (_PACKAGE / "_data").is_dir() else _PACKAGE.parent

GLSL_DIR = _ROOT / "glsl"
SCENES_DIR = _ROOT / "scenes"
ASSETS_DIR = _ROOT / "assets"
DEFAULT_SCENE = SCENES_DIR / "cappadocia.yaml"


def bundled_scenes() -> dict[str, Path]:
    """The scenes that come with cappa, by name (a file's stem): `cappa render NAME` finds them."""
    return {path.stem: path for path in sorted(SCENES_DIR.glob("*.yaml"))}


def find_asset(name: str, *folders: Path | None) -> Path | None:
    """Resolve an asset path: absolute, else in the first of `folders` (those not None) that
    has it, else in the bundled assets. Whatever is there is found (a folder, a FIFO): the image
    check then says what it is."""
    path = Path(name).expanduser()
    if path.is_absolute():
        return path if path.exists() else None
    for folder in (*folders, ASSETS_DIR):
        if folder is not None and (folder / path).exists():
            return (folder / path).resolve()
    return None


def cache_path(kind: str, key: bytes, suffix: str) -> Path:
    """Where something made from `key` is kept between runs: under $CAPPA_CACHE, else the user's
    cache folder (~/.cache/cappa), in a file named by the key's sha256."""
    root = os.environ.get("CAPPA_CACHE") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.join(Path.home(), ".cache"), "cappa"
    )
    return Path(root) / kind / f"{hashlib.sha256(key).hexdigest()[:32]}{suffix}"


def read_bounded(path: Path, limit: int) -> bytes:
    """The bytes of `path`, read as untrusted input: only a regular file (not through a link,
    and without blocking on a FIFO), of at most `limit` bytes. An OSError that says why not
    (FileNotFoundError where there is nothing)."""
    fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_CLOEXEC)
    with open(fd, "rb") as f:
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            raise OSError(errno.EINVAL, "not a regular file", str(path))
        data = f.read(limit + 1)
    if len(data) > limit:
        raise OSError(errno.EFBIG, f"larger than {limit} bytes", str(path))
    return data


def store(path: Path, data: bytes) -> None:
    """Write a cache file atomically (a reader sees all of it or none); a cache that cannot be
    written is only slower, so a failure is ignored."""
    temporary = None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        handle, temporary = tempfile.mkstemp(dir=path.parent, suffix=".tmp")
        with os.fdopen(handle, "wb") as f:
            f.write(data)
        os.replace(temporary, path)
    except OSError:
        if temporary:
            with contextlib.suppress(OSError):
                os.unlink(temporary)
