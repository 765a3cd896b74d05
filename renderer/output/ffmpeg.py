"""ffmpeg as cappa runs it: the binary, its failures in a line, stream-copy joins, frame counts."""

from __future__ import annotations

import contextlib
import errno
import os
import re
import signal
import subprocess
import tempfile
import time
from pathlib import Path

from renderer.errors import EncoderError

_ADDRESS = re.compile(r"^(\[[^\]]*@ 0x[0-9a-f]+\]\s*)+")  # "[mp4 @ 0x55d…] " before a message
_NOISE = re.compile(  # what follows the cause: ffmpeg winding down, stats, stream listings
    r"^(Conversion failed!|Error (opening|while|closing|writing)|Exiting normally|Task finished|"
    r"Terminating thread|Nothing was written|Input #|Output #|Stream mapping|Press \[q\]|"
    r"frame=|\s)",
)
_SIGNALS = {
    signal.SIGXFSZ: "the file-size limit (ulimit -f) was reached",
    signal.SIGKILL: "it was killed",
    signal.SIGSEGV: "it crashed",
}
# The same bytes for the same packets: no encoder/version tags, no creation time.
BITEXACT = ["-fflags", "+bitexact", "-flags:v", "+bitexact"]


def exe() -> str:
    """The ffmpeg to run (imageio-ffmpeg's, or $IMAGEIO_FFMPEG_EXE): an EncoderError, one line,
    where there is none to run."""
    import imageio_ffmpeg

    try:
        path: str = imageio_ffmpeg.get_ffmpeg_exe()
    except RuntimeError as exc:
        raise EncoderError(f"no ffmpeg: {exc}") from None
    if not (os.path.isfile(path) and os.access(path, os.X_OK)):
        raise EncoderError(f"no ffmpeg: {path} is not an executable file (IMAGEIO_FFMPEG_EXE?)")
    return path


def url(path: Path | str) -> str:
    """A file name as ffmpeg must be given it: ffmpeg reads names as URLs, so `12:30.mp4` would
    be the protocol `12`; `file:` makes any name a file's."""
    return "file:" + os.fspath(path)


def reason(stderr: str, returncode: int | None) -> str:
    """The lines of ffmpeg's stderr that say why it failed, in one line (no banner, no stats)."""
    lines: list[str] = []
    for raw in stderr.splitlines():
        line = _ADDRESS.sub("", raw.strip())
        if line and not _NOISE.match(raw) and not _NOISE.match(line) and line not in lines:
            lines.append(line)
    if not lines:  # only ffmpeg's own summary: it says why too ("Error opening …: Permission …")
        stripped = (_ADDRESS.sub("", raw.strip()) for raw in stderr.splitlines())
        lines = list(dict.fromkeys(line for line in stripped if line.startswith("Error")))
    said = "; ".join(lines[:2])  # the first lines say why; the rest is consequence
    if returncode is not None and returncode < 0:
        try:
            sig = signal.Signals(-returncode)
            died = f"ffmpeg was stopped by {sig.name}: {_SIGNALS.get(sig, 'a signal')}"
        except ValueError:
            died = f"ffmpeg was stopped by signal {-returncode}"
        return f"{died}; {said}" if said else died
    if said or not returncode:
        return said or f"ffmpeg exit status {returncode}"
    # ffmpeg exits with its error code, a negated errno, modulo 256: 228 is -28, ENOSPC.
    code = 256 - returncode
    why = f": {os.strerror(code)}" if code in errno.errorcode else ""
    return f"ffmpeg exit status {returncode}{why}"


STALL_S = 300.0  # no input taken and no CPU used this long: stopped or hung (an 8K frame at
POLL_S = 1.0  # x264's slowest presets takes well under a minute here)


def _group_cpu_ticks(group: int) -> int | None:
    """The CPU time so far of every process in a process group (ffmpeg's: ffmpeg, or a wrapper
    script and the ffmpeg it runs), in clock ticks; None without Linux's /proc."""
    total, seen = 0, False
    try:
        entries = os.scandir("/proc")
    except OSError:
        return None
    with entries:
        for entry in entries:
            if not entry.name.isdigit():
                continue
            try:
                with open(f"/proc/{entry.name}/stat", "rb") as stat:
                    fields = stat.read().rsplit(b")", 1)[1].split()
            except OSError:  # gone meanwhile
                continue
            if int(fields[2]) == group:  # pgrp; utime and stime are fields 14 and 15
                total, seen = total + int(fields[11]) + int(fields[12]), True
    return total if seen else None


def kill_group(process: subprocess.Popen) -> None:  # type: ignore[type-arg]
    """SIGKILL a process started in a session of its own, and its group: a wrapper script's
    ffmpeg too. (While the leader lives, the group's id is its pid, so no other is hit.)"""
    if process.poll() is None:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(process.pid, signal.SIGKILL)


class Watch:
    """Whether an ffmpeg started in a session of its own is getting anywhere: it is, while it
    takes input (`moved`) or its process group uses CPU. Once it has done neither for STALL_S
    (stopped, or hung on something), `idle` kills the group and raises an EncoderError. Where
    the CPU cannot be read (no /proc), nothing is judged."""

    def __init__(self, process: subprocess.Popen, doing: str):  # type: ignore[type-arg]
        """`doing`: what a stall fails, as its error says it ("cannot join into v.mp4")."""
        self.process, self.doing = process, doing
        self.last, self.ticks = time.monotonic(), _group_cpu_ticks(process.pid)

    def moved(self) -> None:
        self.last = time.monotonic()

    def idle(self) -> None:
        now, ticks = time.monotonic(), _group_cpu_ticks(self.process.pid)
        if ticks is None:
            return
        if ticks != self.ticks:
            self.last, self.ticks = now, ticks
        elif now - self.last > STALL_S:
            kill_group(self.process)
            self.process.wait()
            raise EncoderError(
                f"{self.doing}: ffmpeg took no input and used no CPU for {STALL_S:g} s "
                "(stopped, or hung), so it was killed"
            )

    def wait(self) -> int:
        """Its exit status, once it exits."""
        while True:
            try:
                return self.process.wait(POLL_S)
            except subprocess.TimeoutExpired:
                self.idle()


def run_status(args: list[str], doing: str, cwd: Path | None = None) -> tuple[int, str]:
    """ffmpeg with `args` (in folder `cwd`), watched: its exit status and stderr. Killed with its
    group if this is interrupted (it runs in a session of its own, as the encoders do)."""
    with tempfile.TemporaryFile() as log:
        try:
            process = subprocess.Popen(
                [exe(), "-hide_banner", *args],
                stdin=subprocess.DEVNULL,
                stdout=subprocess.DEVNULL,
                stderr=log,
                start_new_session=True,
                cwd=cwd,
            )
        except OSError as exc:
            raise EncoderError(f"{doing}: cannot run ffmpeg: {exc.strerror}") from None
        try:
            status = Watch(process, doing).wait()
        except BaseException:
            kill_group(process)
            process.wait()
            raise
        log.seek(0)
        return status, log.read().decode(errors="replace")


def run(args: list[str], what: str, cwd: Path | None = None) -> str:
    """ffmpeg with `args`; its stderr, or an EncoderError saying `what` failed, and why."""
    status, stderr = run_status(args, what, cwd)
    if status != 0:
        raise EncoderError(f"{what}: {reason(stderr, status)}")
    return stderr


def join(
    parts: list[Path], output: Path, listing: Path, fps: float, target: Path | None = None
) -> None:
    """Stream-copy the video of `parts` (at `fps`) into one MP4 at `output` (the concat demuxer;
    `listing` is a scratch file for its list, beside `output`; `target`: the path a failure
    names, where `output` is its temporary file). Joining joins is bit-exact: the same packets
    make the same file however they were grouped into parts (nothing of the first part's own
    header is carried over: no metadata, no bitrate box, which ffmpeg would take from it), and
    each packet's time is set from its number, frame n at n / fps (the demuxer would offset each
    part by its container's duration, whose rounding differs between a part of parts and its
    segments, and which shortened every segment's last frame).

    ffmpeg runs in the listing's folder and every name is given relative to it, as bytes, as a
    `file:` URL: a name of any bytes (not UTF-8, a `:`, a quote) is a file's, and a line break
    in the folders around it (the working folder's name) is no line of the list."""
    named = target or output
    folder = Path(listing).parent
    try:
        lines = [b"file " + list_entry(part, folder) + b"\n" for part in parts]
        flags = os.O_WRONLY | os.O_CREAT | os.O_TRUNC | os.O_NOFOLLOW | os.O_CLOEXEC
        with os.fdopen(os.open(listing, flags, 0o600), "wb") as f:  # never through a link
            f.writelines(lines)
    except OSError as exc:
        why = f"writing {listing}: {exc.strerror}"
        raise EncoderError(f"cannot join into {named}: {why}") from None
    dts = f"STARTDTS+round(N/({fps!r}*TB))"  # (PTS-DTS: the frame's reordering delay)
    retime = f"setts=dts={dts}:pts=PTS-DTS+{dts}"
    run(
        ["-loglevel", "error", "-y", "-f", "concat", "-safe", "0", "-i", url(Path(listing).name),
         "-map", "0:v", "-map_metadata", "-1", "-c", "copy", "-bsf:v", retime, *BITEXACT,
         "-write_btrt", "0", "-movflags", "+faststart", "-f", "mp4",
         url(os.path.relpath(output, folder))],
        f"cannot join into {named}", cwd=folder,
    )  # fmt: skip


def list_entry(part: Path | str, folder: Path) -> bytes:
    """A part's name in a concat list read in `folder`: quoted, as a `file:` URL of its path
    from there (a line break in it cannot be written in the list: an EncoderError)."""
    name = os.fsencode(url(os.path.relpath(part, folder)))
    if b"\n" in name or b"\r" in name:
        raise EncoderError(f"cannot join {os.fsdecode(name)!r}: a line break in its name")
    return b"'" + name.replace(b"'", b"'\\''") + b"'"


def frame_rate(path: Path) -> str:
    """A video's nominal frame rate and time base as ffmpeg reads them ('30 tbr, 15360 tbn'):
    what two parts must share to join. Not the average rate, which a part ending on a short
    segment has a little off its nominal one (30.02 for 20 + 10 frames at 30)."""
    status, stderr = run_status(["-i", url(path)], f"{path}: cannot read its stream")
    found = re.search(r"Video: .*?([\d.]+k? tbr), ([\d.]+k? tbn)", stderr)
    if not found:
        raise EncoderError(f"{path}: not a readable video: {reason(stderr, status)}")
    return f"{found.group(1)}, {found.group(2)}"


def count_frames(path: Path) -> int:
    """The video frames in a file, counted by copying its packets to the null muxer: no decoding
    (imageio_ffmpeg.count_frames_and_secs decodes every frame, 10× slower)."""
    command = ["-i", url(path), "-map", "0:v:0", "-c", "copy", "-f", "null", "-"]
    status, stderr = run_status(command, f"{path}: cannot count its frames")
    found = re.findall(r"frame=\s*(\d+)", stderr)
    if status != 0 or not found:
        raise EncoderError(f"{path}: not a readable video: {reason(stderr, status)}")
    return int(found[-1])
