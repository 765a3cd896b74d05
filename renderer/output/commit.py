"""How an output reaches its path: written beside it under a temporary name, fsynced, then renamed.

An output and its manifest are one commit: both are complete in their temporary files before
either is renamed, and if the second rename fails the first is put back from a hard-linked backup,
so a failure at any step leaves the earlier pair byte-identical. Interrupts wait until the renames
are done. One writer per output: `claim` holds a lock file beside the target for the whole run and
removes what a killed run left behind (its temporary files) before anything is written.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import os
import re
import shutil
import tempfile
from collections.abc import Iterable, Iterator
from pathlib import Path

from renderer.errors import OutputBusy, OutputError, SceneError
from renderer.interrupts import during

_UMASK = os.umask(0)
os.umask(_UMASK)
_MARK = ".partial"  # every temporary name has it: `.TARGET.XXXXXXXX.partial[.ext]`
_LIVE: set[Path] = set()  # this process's temporaries not yet committed or removed
_TEMP = re.compile(r"^\.(?P<target>.+)\.[a-z0-9_]{8}\.partial(?:-old)?(?:\.[^.]*)?$")


def cause(exc: OSError) -> str:
    """Why, in the words of the OS (a file-size limit is named as such)."""
    words = exc.strerror or str(exc)
    if exc.errno == errno.EFBIG:
        words += " (the file-size limit, ulimit -f)"
    return words


def output_error(path: Path | str, exc: OSError) -> OutputError:
    """One line for a write that failed: which output, and why."""
    where = f" ({exc.filename})" if exc.filename and str(exc.filename) != str(path) else ""
    return OutputError(f"cannot write {path}: {cause(exc)}{where}")


@contextlib.contextmanager
def writing(path: Path | str) -> Iterator[None]:
    """Turn an OSError while writing `path` into its one-line OutputError."""
    try:
        yield
    except OSError as exc:
        raise output_error(path, exc) from None


def temporary_beside(target: Path, suffix: str | None = None, folder: bool = False) -> Path:
    """A fresh hidden name in the target's folder (same file system, so the rename is atomic),
    remembered until it is committed or removed, so an interrupt anywhere leaves none behind
    (`remove_temporaries`)."""
    target = Path(target)
    with writing(target), during("committing"):
        target.parent.mkdir(parents=True, exist_ok=True)
        tail = _MARK + (target.suffix if suffix is None else suffix)
        if folder:
            name = tempfile.mkdtemp(prefix=f".{target.name}.", suffix=tail, dir=target.parent)
        else:
            fd, name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=tail, dir=target.parent)
            os.close(fd)
            os.chmod(name, 0o666 & ~_UMASK)  # what open() would have made, not mkstemp's 0600
        _LIVE.add(Path(name))
    return Path(name)


def remove_temporaries() -> None:
    """Remove every temporary file this process made and did not commit (at exit, or when a
    worker's job stops)."""
    for path in list(_LIVE):
        if path.is_dir() and not path.is_symlink():
            shutil.rmtree(path, ignore_errors=True)
        else:
            path.unlink(missing_ok=True)
        _LIVE.discard(path)


def fsync_file(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def fsync_folder(folder: Path) -> None:
    """Make renames in `folder` durable (not every file system can: those say EINVAL)."""
    fd = os.open(folder, os.O_RDONLY)
    try:
        os.fsync(fd)
    except OSError as exc:
        if exc.errno not in (errno.EINVAL, errno.ENOTSUP, errno.EBADF):
            raise
    finally:
        os.close(fd)


def commit(pairs: Iterable[tuple[Path, Path]]) -> None:
    """Rename each complete temporary file onto its target, all or none.

    Every temporary file is fsynced first; then each target that exists is hard-linked to a
    backup name and replaced. If any step fails, the targets already replaced get their backups
    back (or are removed where there was none) and the temporary files are deleted.
    """
    pairs = [(Path(t), Path(p)) for t, p in pairs]
    single = len(pairs) == 1  # one rename is atomic by itself: nothing to put back
    replaced: list[tuple[Path, Path | None]] = []
    backups: list[Path] = []
    with during("committing"):
        try:
            for temp, target in pairs:
                with writing(target):
                    fsync_file(temp)
            for temp, target in pairs:
                with writing(target):
                    backup = None if single else _backup(target)
                    if backup is not None:
                        backups.append(backup)
                    os.replace(temp, target)
                _LIVE.discard(temp)
                replaced.append((target, backup))
            for folder in {target.parent for _, target in pairs}:
                with writing(folder):
                    fsync_folder(folder)
        except BaseException:
            for target, backup in reversed(replaced):
                with contextlib.suppress(OSError):
                    if backup is not None:
                        os.replace(backup, target)
                    else:
                        target.unlink()
            for temp, _ in pairs:
                temp.unlink(missing_ok=True)
            raise
        finally:
            for backup in backups:
                backup.unlink(missing_ok=True)


def _backup(target: Path) -> Path | None:
    """A second name for the target's current file (no copy where the file system links)."""
    if not target.is_file():
        return None
    backup = temporary_beside(target, suffix="-old")
    backup.unlink()
    try:
        os.link(target, backup)
    except OSError:
        shutil.copy2(target, backup)
    return backup


def discard(*paths: Path | None) -> None:
    for path in paths:
        if path is not None:
            Path(path).unlink(missing_ok=True)


def clean_stale(folder: Path, targets: Iterable[str]) -> int:
    """Remove the temporary files and folders that runs killed before cleaning up left for these
    target names (only ever called while their lock is held). Returns how many."""
    names = set(targets)
    removed = 0
    try:
        entries = list(os.scandir(folder))
    except OSError:
        return 0
    for entry in entries:
        match = _TEMP.match(entry.name)
        if match and match.group("target") in names:
            if entry.is_dir(follow_symlinks=False):
                shutil.rmtree(entry.path, ignore_errors=True)
            else:
                Path(entry.path).unlink(missing_ok=True)
            removed += 1
    return removed


def lock_path(target: Path) -> Path:
    return target.with_name(f".{target.name}.lock")


@contextlib.contextmanager
def locked(target: Path) -> Iterator[None]:
    """Hold the target's lock file for the block; a second writer is refused at once."""
    path = lock_path(target)
    while True:
        with writing(target):
            fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o666 & ~_UMASK)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            raise OutputBusy(
                f"{target}: another cappa process is writing it now (it holds {path}); "
                "wait for it to finish or choose another output"
            ) from None
        try:
            same = os.fstat(fd).st_ino == os.stat(path).st_ino
        except FileNotFoundError:
            same = False
        if same:
            break
        os.close(fd)  # the previous holder removed the file as we opened it: take the new one
    try:
        yield
    finally:
        with contextlib.suppress(OSError):
            os.unlink(path)
        os.close(fd)


def check_target(target: Path) -> None:
    """A file output's path must name a file (or nothing yet) in a folder: usage errors, exit 2."""
    if "\0" in str(target):
        raise SceneError(f"-o {target!r}: a path cannot contain a NUL byte")
    for parent in target.parents:
        if parent.exists():
            if not parent.is_dir():
                raise SceneError(f"-o {target}: {parent} is a file, not a folder")
            break
    if target.is_dir():
        raise SceneError(f"-o {target}: is a folder; name a file inside it")
    if target.exists() and not target.is_file():
        raise SceneError(f"-o {target}: is not a regular file (a device or a pipe); cannot replace")


@contextlib.contextmanager
def claim(target: Path, stale: Iterable[str] = ()) -> Iterator[None]:
    """Make `target` ours for the block: a sane path, its folder, the lock, no stale temporaries
    (those of `target` and of the other names in `stale`, e.g. its manifest)."""
    target = Path(target)
    check_target(target)
    with writing(target):
        target.parent.mkdir(parents=True, exist_ok=True)
    with locked(target):
        clean_stale(target.parent, {target.name, *stale})
        yield
