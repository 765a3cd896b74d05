"""ffmpeg as cappa runs it: the binary, its failures in a line, stream-copy joins, frame counts."""

from __future__ import annotations

import errno
import os
import re
import signal
import subprocess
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
    import imageio_ffmpeg

    path: str = imageio_ffmpeg.get_ffmpeg_exe()
    return path


def reason(stderr: str, returncode: int | None) -> str:
    """The lines of ffmpeg's stderr that say why it failed, in one line (no banner, no stats)."""
    lines: list[str] = []
    for raw in stderr.splitlines():
        line = _ADDRESS.sub("", raw.strip())
        if line and not _NOISE.match(raw) and not _NOISE.match(line) and line not in lines:
            lines.append(line)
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


def run(args: list[str], what: str) -> subprocess.CompletedProcess[str]:
    """ffmpeg with `args`; an EncoderError saying `what` failed, and why, if it does."""
    done = subprocess.run([exe(), "-hide_banner", *args], capture_output=True, text=True)
    if done.returncode != 0:
        raise EncoderError(f"{what}: {reason(done.stderr, done.returncode)}")
    return done


def join(parts: list[Path], output: Path, listing: Path) -> None:
    """Stream-copy the video of `parts` into one MP4 at `output` (the concat demuxer; `listing`
    is a scratch file for its list). Joining joins is bit-exact: the same packets make the same
    file however they were grouped into parts (nothing of the first part's own header is carried
    over: no metadata, no bitrate box, which ffmpeg would take from it)."""
    with open(listing, "w") as f:
        for part in parts:
            quoted = str(Path(part).resolve()).replace("'", "'\\''")
            f.write(f"file '{quoted}'\n")
    run(
        ["-loglevel", "error", "-y", "-f", "concat", "-safe", "0", "-i", str(listing),
         "-map", "0:v", "-map_metadata", "-1", "-c", "copy", *BITEXACT, "-write_btrt", "0",
         "-movflags", "+faststart", "-f", "mp4", str(output)],
        f"cannot join into {output}",
    )  # fmt: skip


def count_frames(path: Path) -> int:
    """The video frames in a file, counted by copying its packets to the null muxer: no decoding
    (imageio_ffmpeg.count_frames_and_secs decodes every frame, 10× slower)."""
    command = ["-i", str(path), "-map", "0:v:0", "-c", "copy", "-f", "null", "-"]
    done = subprocess.run([exe(), "-hide_banner", *command], capture_output=True, text=True)
    found = re.findall(r"frame=\s*(\d+)", done.stderr)
    if done.returncode != 0 or not found:
        raise EncoderError(f"{path}: not a readable video: {reason(done.stderr, done.returncode)}")
    return int(found[-1])
