"""What lies around cappa, made hostile for real: an ffmpeg that lies, names of any bytes, links
planted in the output folder, a cluster that is not one, a cache that is untrusted input. Each
ends in one line naming the path and the cause, the promised exit status, no traceback, the
earlier output byte-identical and nothing left behind."""

from __future__ import annotations

import hashlib
import sys
from pathlib import Path

import pytest

from renderer.resources import DEFAULT_SCENE
from tests.conftest import SMALL, cappa

SEGMENTS = [*SMALL, "output.segment=3"]


def digests(folder: Path) -> dict[str, str]:
    """Everything in a folder (hidden too) by name: a file's sha256, else what it is."""
    return {
        p.name: hashlib.sha256(p.read_bytes()).hexdigest()
        if p.is_file() and not p.is_symlink()
        else ("link" if p.is_symlink() else "folder")
        for p in folder.iterdir()
    }


def one_line_error(done, *words: str) -> str:
    """The command's stderr is one error line naming `words` (no traceback)."""
    lines = [line for line in done.stderr.splitlines() if line.startswith("cappa: error")]
    assert "Traceback" not in done.stderr, done.stderr
    assert len(lines) == 1, done.stderr
    for word in words:
        assert word in lines[0], done.stderr
    return lines[0]


# --- a tool in the chain that lies ---------------------------------------------------------------


@pytest.fixture
def lying_ffmpeg(tmp_path):
    """An ffmpeg that lies when it writes a file (not when it reads one): `empty` takes its input
    and writes nothing, exit 0; `short` writes only the first frame, exit 0."""
    import imageio_ffmpeg

    real, script = imageio_ffmpeg.get_ffmpeg_exe(), tmp_path / "bin" / "ffmpeg"
    script.parent.mkdir()
    script.write_text(
        f"#!{sys.executable}\nimport os, sys\nargs = sys.argv[1:]\n"
        "writes = args[-1] != '-' and '-f' in args and args[args.index('-f') + 1] != 'null'\n"
        "if writes and os.environ['LIE'] == 'empty':\n"
        "    sys.stdin.buffer.read()\n"
        "    open(args[-1][5:] if args[-1].startswith('file:') else args[-1], 'wb').close()\n"
        "    sys.exit(0)\n"
        "if writes and os.environ['LIE'] == 'short':\n"
        "    args = [*args[:-1], '-frames:v', '1', args[-1]]\n"
        f"os.execv({real!r}, [{real!r}, *args])\n"
    )
    script.chmod(0o755)
    return lambda lie: {"IMAGEIO_FFMPEG_EXE": str(script), "LIE": lie}


@pytest.mark.parametrize("lie", ["empty", "short"])
@pytest.mark.parametrize(
    "name, how",
    [("v.mp4", ["--jobs", "1"]), ("v.gif", ["--jobs", "1"]), ("v.mp4", ["--jobs", "2"])],
)
def test_a_lying_ffmpeg_never_replaces_a_good_output(tmp_path, lying_ffmpeg, name, how, lie):
    out = tmp_path / "out"
    out.mkdir()
    render = ["render", DEFAULT_SCENE, *SEGMENTS, "--frames", 8, "-o", out / name, "--quiet"]
    assert cappa(*render, "--jobs", 1).returncode == 0
    before = digests(out)
    done = cappa(*render, *how, env=lying_ffmpeg(lie))
    assert done.returncode == 1
    one_line_error(done, "ffmpeg", name, "nothing replaced")
    assert digests(out) == before  # the earlier pair as it was, nothing left beside it
    resumed = cappa(*render, "--resume", "--jobs", 1)
    assert resumed.returncode == 0 and digests(out) == before


@pytest.mark.parametrize("lie", ["empty", "short"])
def test_a_lying_ffmpeg_in_a_join_never_replaces_a_good_output(tmp_path, lying_ffmpeg, lie):
    out = tmp_path / "out"
    out.mkdir()
    for i in (1, 2):
        shard = ["--shard", f"{i}/2", "-o", out / "v.mp4"]
        assert cappa("render", DEFAULT_SCENE, *SEGMENTS, "--frames", 6, *shard).returncode == 0
    parts = [out / "v.part1of2.mp4", out / "v.part2of2.mp4"]
    assert cappa("concat", *parts, "-o", out / "v.mp4").returncode == 0
    before = digests(out)
    done = cappa("concat", *parts, "-o", out / "v.mp4", env=lying_ffmpeg(lie))
    assert done.returncode == 1
    one_line_error(done, "v.mp4")
    assert digests(out) == before
