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
import hashlib
import os
import re
import shutil
import stat
import tempfile
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import BinaryIO

from renderer.errors import OutputBusy, OutputError, SceneError
from renderer.interrupts import during

_UMASK = os.umask(0)
os.umask(_UMASK)
_MARK = ".partial"  # every temporary name has it: `.TARGET.XXXXXXXX.partial[.ext]`
_LIVE: set[Path] = set()  # this process's temporaries not yet committed or removed
_TEMP = re.compile(r"^\.(?P<target>.+)\.[a-z0-9_]{8}\.partial(?:-old)?(?:\.[^.]*)?$")
NAME_MAX = 255  # bytes in a file name, on every common file system
_TAIL_MAX = 16  # bytes of a temporary's suffix kept ('.mp4', '-old'); a longer one is dropped
# A hidden name is `.` + the target's name (shortened past this) + `.XXXXXXXX.partial` + a tail.
_SHORT_MAX = NAME_MAX - len(".") - len(".XXXXXXXX.partial") - _TAIL_MAX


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


def short_name(name: str) -> str:
    """A target's name as its hidden names carry it: itself, or where it is too long for a
    temporary's name to stay within NAME_MAX bytes, its first bytes and a hash of the whole
    (so two long names never share their temporaries)."""
    raw = os.fsencode(name)
    if len(raw) <= _SHORT_MAX:
        return name
    tag = "~" + hashlib.sha256(raw).hexdigest()[:8]
    return os.fsdecode(raw[: _SHORT_MAX - len(tag)]) + tag


def hidden_name(target: Path, tail: str) -> Path:
    """`.NAME{tail}` beside the target (its lock, its parts folder), within NAME_MAX bytes."""
    return target.with_name(f".{short_name(target.name)}{tail}")


def temporary_beside(target: Path, suffix: str | None = None, folder: bool = False) -> Path:
    """A fresh hidden name in the target's folder (same file system, so the rename is atomic),
    made only as a new file or folder (never through a link planted there), within NAME_MAX
    bytes, and remembered until it is committed or removed, so an interrupt anywhere leaves none
    behind (`remove_temporaries`)."""
    target = Path(target)
    with writing(target), during("committing"):
        target.parent.mkdir(parents=True, exist_ok=True)
        ending = target.suffix if suffix is None else suffix
        tail = _MARK + (ending if len(os.fsencode(ending)) <= _TAIL_MAX else "")
        prefix = f".{short_name(target.name)}."
        if folder:
            name = tempfile.mkdtemp(prefix=prefix, suffix=tail, dir=target.parent)
        else:  # mkstemp: O_CREAT | O_EXCL, which never follows a link
            fd, name = tempfile.mkstemp(prefix=prefix, suffix=tail, dir=target.parent)
            try:
                os.fchmod(fd, 0o666 & ~_UMASK)  # what open() would have made, not mkstemp's 0600
            finally:
                os.close(fd)
        _LIVE.add(Path(name))
    return Path(name)


def open_temporary(path: Path) -> BinaryIO:
    """A temporary made by `temporary_beside`, opened to write, never through a link."""
    fd = os.open(path, os.O_WRONLY | os.O_TRUNC | os.O_NOFOLLOW | os.O_CLOEXEC)
    return os.fdopen(fd, "wb")


def temporary_holding(target: Path, data: bytes | memoryview) -> Path:
    """`data` in a fresh temporary beside `target` (to commit), removed if it cannot be written
    whole."""
    temp = temporary_beside(target)
    try:
        with writing(target), open_temporary(temp) as f:
            f.write(data)
    except BaseException:
        discard(temp)
        raise
    return temp


def is_own_folder(path: Path) -> bool:
    """Is `path` a real folder (not a link) of this user's?"""
    try:
        info = os.lstat(path)
    except OSError:
        return False
    return stat.S_ISDIR(info.st_mode) and info.st_uid == os.geteuid()


def own_folder(path: Path) -> None:
    """Make the hidden working folder `path` (a render's parts), or take the one there if it is
    a real folder of this user's: never a link planted in its place, nor another's folder."""
    with writing(path):
        try:
            os.mkdir(path, 0o777 & ~_UMASK)
            return
        except FileExistsError:
            info = os.lstat(path)
    if not stat.S_ISDIR(info.st_mode) or info.st_uid != os.geteuid():
        what = "a link" if stat.S_ISLNK(info.st_mode) else "not a folder of this user's"
        raise OutputError(f"{path}: {what}, where cappa keeps its work; not used (remove it)")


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
    """A second name for the target's current file (no copy where the file system links); a
    link there is kept as the link, never followed."""
    if not (target.is_file() or target.is_symlink()):
        return None
    backup = temporary_beside(target, suffix="-old")
    backup.unlink()
    try:
        os.link(target, backup, follow_symlinks=False)
    except OSError:
        shutil.copy2(target, backup, follow_symlinks=False)
    return backup


def discard(*paths: Path | None) -> None:
    for path in paths:
        if path is not None:
            Path(path).unlink(missing_ok=True)


def clean_stale(folder: Path, targets: Iterable[str]) -> int:
    """Remove the temporary files and folders that runs killed before cleaning up left for these
    target names (only ever called while their lock is held). Returns how many."""
    names = {short_name(name) for name in targets}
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
    return hidden_name(target, ".lock")


def _open_lock(path: Path, target: Path) -> int:
    """The lock file, opened without following a link and without blocking (a FIFO planted
    there), and only if it is a regular file: created new, or one a killed run left."""
    flags = os.O_RDWR | os.O_CREAT | os.O_CLOEXEC | os.O_NOFOLLOW | os.O_NONBLOCK
    try:
        fd = os.open(path, flags, 0o666 & ~_UMASK)
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            raise OutputError(
                f"cannot write {target}: its lock {path} is a link; not followed (remove it)"
            ) from None
        raise output_error(target, exc) from None
    if not stat.S_ISREG(os.fstat(fd).st_mode):
        os.close(fd)
        raise OutputError(f"cannot write {target}: its lock {path} is not a regular file")
    return fd


@contextlib.contextmanager
def locked(target: Path) -> Iterator[None]:
    """Hold the target's lock file for the block; a second writer is refused at once."""
    path = lock_path(target)
    while True:
        fd = _open_lock(path, target)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            raise OutputBusy(
                f"{target}: another cappa process is writing it now (it holds {path}); "
                "wait for it to finish or choose another output"
            ) from None
        try:
            same = os.fstat(fd).st_ino == os.lstat(path).st_ino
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
    check_name_length(target, target.name)
    for parent in target.parents:
        if parent.exists():
            if not parent.is_dir():
                raise SceneError(f"-o {target}: {parent} is a file, not a folder")
            break
    if target.is_dir():
        raise SceneError(f"-o {target}: is a folder; name a file inside it")
    if target.exists() and not target.is_file():
        raise SceneError(f"-o {target}: is not a regular file (a device or a pipe); cannot replace")


def check_name_length(target: Path, name: str) -> None:
    """A name that `target` needs (its own, its manifest's) must fit in a folder (exit 2)."""
    length = len(os.fsencode(name))
    if length > NAME_MAX:
        whose = "its name" if name == target.name else f"the name of a file it writes ({name})"
        raise SceneError(
            f"-o {target}: {whose} is {length} bytes, more than a file name may have ({NAME_MAX})"
        )


@contextlib.contextmanager
def claim(target: Path, stale: Iterable[str] = ()) -> Iterator[None]:
    """Make `target` ours for the block: a sane path, its folder, the lock, no stale temporaries
    (those of `target` and of the other names in `stale`, e.g. its manifest)."""
    target, stale = Path(target), list(stale)
    check_target(target)
    for name in stale:
        check_name_length(target, name)
    with writing(target):
        target.parent.mkdir(parents=True, exist_ok=True)
    with locked(target):
        clean_stale(target.parent, {target.name, *stale})
        yield
