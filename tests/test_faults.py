"""Faults, as a user or an attacker meets them: signals in every command, a parent killed under
its workers, outputs that cannot be written. Each leaves one line, the right exit status and no
half-made file; an earlier good output survives."""

from __future__ import annotations

import json
import os
import re
import resource
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from renderer.output.ffmpeg import count_frames
from renderer.output.formats import FORMATS
from renderer.resources import DEFAULT_SCENE
from tests.conftest import SMALL, _command, _env, cappa

SEGMENTS = [*SMALL, "output.segment=3"]


def start(*args, env=None) -> subprocess.Popen:
    return subprocess.Popen(
        _command(args), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=_env(env)
    )


def wait_for(condition, timeout=120) -> None:
    deadline = time.time() + timeout
    while not condition():
        assert time.time() < deadline, "timed out"
        time.sleep(0.05)


def leftovers(folder: Path) -> list[str]:
    """Hidden working files: temporaries, lists, locks (the parts folder is kept on purpose)."""
    return sorted(
        p.name for p in folder.iterdir() if p.name.startswith(".") and "parts" not in p.name
    )


@pytest.fixture
def slow_joins(tmp_path):
    """An ffmpeg that, asked to join parts (not a render's own segments), first says so and then
    waits a minute."""
    import imageio_ffmpeg

    real, folder = imageio_ffmpeg.get_ffmpeg_exe(), tmp_path / "bin"
    folder.mkdir()
    marker, wrapper = folder / "joining", folder / "ffmpeg"
    wrapper.write_text(
        f"#!{sys.executable}\nimport os, sys, time\n"
        "listing = sys.argv[sys.argv.index('-i') + 1] if 'concat' in sys.argv else None\n"
        "listing = listing and listing.removeprefix('file:')  # a URL, in ffmpeg's folder\n"
        "if listing and 'segment-' not in open(listing).read():\n"
        f"    open({str(marker)!r}, 'w').close()\n    time.sleep(60)\n"
        f"os.execv({real!r}, [{real!r}, *sys.argv[1:]])\n"
    )
    wrapper.chmod(0o755)
    return {"IMAGEIO_FFMPEG_EXE": str(wrapper)}, marker


# --- signals -------------------------------------------------------------------------------------


@pytest.mark.cli
def test_sigterm_during_concat_exits_130_and_leaves_nothing(tmp_path, slow_joins):
    env, marker = slow_joins
    out = tmp_path / "out"
    out.mkdir()
    for i in (1, 2):
        done = cappa("render", DEFAULT_SCENE, *SEGMENTS, "--frames", 6, "--shard", f"{i}/2",
                     "-o", out / "v.mp4")  # fmt: skip
        assert done.returncode == 0, done.stderr
    (out / "joined.mp4").write_bytes(b"an earlier good join")
    process = start("concat", out / "v.part1of2.mp4", out / "v.part2of2.mp4",
                    "-o", out / "joined.mp4", env=env)  # fmt: skip
    wait_for(marker.exists)
    assert leftovers(out)  # the list, the lock: the join is under way
    process.send_signal(signal.SIGTERM)
    _, stderr = process.communicate(timeout=60)
    assert process.returncode == 130 and "Traceback" not in stderr, stderr
    assert (out / "joined.mp4").read_bytes() == b"an earlier good join"
    assert leftovers(out) == [] and not (out / "joined.mp4.json").exists()


@pytest.mark.cli
def test_sigterm_during_the_join_of_jobs_keeps_the_chunks_for_resume(tmp_path, slow_joins):
    env, marker = slow_joins
    out = tmp_path / "out"
    args = ["render", DEFAULT_SCENE, *SEGMENTS, "--frames", 6, "--jobs", 2, "-o", out / "v.mp4"]
    process = start(*args, env=env)
    wait_for(marker.exists)
    process.send_signal(signal.SIGTERM)
    _, stderr = process.communicate(timeout=60)
    assert process.returncode == 130 and "Traceback" not in stderr, stderr
    assert leftovers(out) == [] and not (out / "v.mp4").exists()
    parts = sorted(p.name for p in (out / ".v.mp4.parts").iterdir())
    assert parts == ["part-0000000-0000002.mp4", "part-0000000-0000002.mp4.json",
                     "part-0000003-0000005.mp4", "part-0000003-0000005.mp4.json"]  # fmt: skip
    resumed = cappa(*args, "--resume", "--json")
    assert resumed.returncode == 0, resumed.stderr
    assert json.loads(resumed.stdout)["frames"] == 0  # both chunks reused, only joined
    assert sorted(p.name for p in out.iterdir()) == ["v.mp4", "v.mp4.json"]


_PROGRESS = re.compile(r"frame \d+/\d+\b")  # a log line of render's progress (not a terminal)


@pytest.mark.cli
@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGINT])
@pytest.mark.parametrize("command", ["still", "validate", "render"])
def test_sigterm_at_any_moment_of_a_short_command_is_an_interrupt(tmp_path, command, signum):
    """From start-up and scene loading to the end: 130 (or done), one line, nothing half-made;
    Ctrl-C (SIGINT) as SIGTERM, also in the imports before any command runs."""
    out = tmp_path / ("s.png" if command == "still" else "v.mp4")
    args = {"still": ["-o", out], "validate": [], "render": ["--frames", 3, "-o", out]}[command]
    codes = []
    for delay in (0.0, 0.5, 1.5, 3.0):
        process = start(command, DEFAULT_SCENE, "--size", "640x360", *args)
        wait_for(lambda pid=process.pid: _catches_sigterm(pid))  # past the interpreter start-up
        time.sleep(delay)
        process.send_signal(signum)
        _, stderr = process.communicate(timeout=120)
        codes.append(process.returncode)
        assert process.returncode in (0, 130) and "Traceback" not in stderr, stderr
        assert leftovers(tmp_path) == []
        if process.returncode == 130:  # one line says so, after any progress lines
            said = [s for s in stderr.splitlines() if s.strip() and not _PROGRESS.match(s)]
            assert len(said) == 1, stderr
            assert said[0] == "cappa: interrupted" or said[0].endswith("interrupted by SIGTERM")
            assert signum == signal.SIGTERM or said[0] == "cappa: interrupted"
            # Nothing half-made: no output, or (a signal in the instant after the last rename,
            # delivered as the rename returns) the whole new one with its complete manifest.
            assert not out.exists() or _whole(out), out
        out.unlink(missing_ok=True)
        (tmp_path / (out.name + ".json")).unlink(missing_ok=True)
    assert 130 in codes


@pytest.mark.cli
@pytest.mark.parametrize(
    "raised, interrupt",
    [
        ("KeyboardInterrupt()", True),
        # Python wraps a Ctrl-C that lands in a class's __set_name__ (CI met one in an import)
        ("RuntimeError('Error calling __set_name__') from KeyboardInterrupt()", True),
        ("RuntimeError('a bug')", False),
    ],
)
def test_an_interrupt_in_the_imports_is_one_line_even_when_python_wraps_it(raised, interrupt):
    probe = f"import cli\nraise {raised}\n"
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, env=_env())
    if interrupt:
        assert done.returncode == 130 and done.stderr == "cappa: interrupted\n", done.stderr
    else:  # a real error is still Python's to show
        assert done.returncode == 1 and "Traceback" in done.stderr and "a bug" in done.stderr


def _whole(out: Path) -> bool:
    """A still's PNG that decodes whole, or a video as long as its complete manifest says."""
    if out.suffix == ".png":
        return np.asarray(Image.open(out)).shape[:2] == (360, 640)
    record = json.loads(out.with_name(out.name + ".json").read_text())
    return bool(record["complete"]) and count_frames(out) == record["frames"]["count"]


@pytest.mark.cli
def test_an_interrupt_just_after_the_last_rename_leaves_the_whole_output(tmp_path):
    """The race the test above can meet, made certain: SIGINT sent as the final commit returns."""
    probe = (
        "import os, signal, sys\n"
        "import renderer.output.commit as c\n"
        "def commit(pairs, _commit=c.commit):\n"
        "    _commit(pairs)\n"
        "    os.kill(os.getpid(), signal.SIGINT)\n"
        "c.commit = commit\n"
        "import renderer.output.sinks as sinks\n"
        "sinks.commit = commit\n"
        "from cli.main import main\n"
        "sys.argv[0] = 'cappa'\n"
        "main()\n"
    )
    out = tmp_path / "s.png"
    done = subprocess.run(
        [sys.executable, "-c", probe, "still", DEFAULT_SCENE, "--size", "640x360", "-o", out],
        capture_output=True, text=True, env=_env(),
    )  # fmt: skip
    assert done.returncode == 130 and done.stderr.strip() == "cappa: interrupted", done.stderr
    assert _whole(out) and leftovers(tmp_path) == []


def test_the_gl_work_holds_signals_back_until_it_returns(ctx):
    """A signal that lands inside Mesa can crash it; the GL calls run with SIGINT and SIGTERM
    blocked, and a signal sent meanwhile is delivered as they return."""
    from renderer.frame.state import frame_state
    from renderer.gl.renderer import Renderer
    from renderer.interrupts import held as signals_held
    from tests.conftest import tiny

    caught = []
    previous = signal.signal(signal.SIGTERM, lambda signum, _: caught.append(signum))
    try:

        @signals_held
        def work():
            signal.pthread_kill(threading.get_ident(), signal.SIGTERM)
            time.sleep(0.05)
            return list(caught), signal.SIGTERM in signal.sigpending()

        assert work() == ([], True)  # held back while it ran
        assert caught == [signal.SIGTERM]  # delivered as it returned
        scene = tiny("output.width=32", "output.height=18")
        renderer = Renderer(ctx, scene)
        masks = []
        renderer.balloons.draw = lambda frame, draw=renderer.balloons.draw: (
            masks.append(signal.pthread_sigmask(signal.SIG_BLOCK, [])),
            draw(frame),
        )
        renderer.render(frame_state(scene, 0.0, 0))
        assert {signal.SIGINT, signal.SIGTERM} <= masks[0]
        assert signal.SIGTERM not in signal.pthread_sigmask(signal.SIG_BLOCK, [])  # restored
    finally:
        signal.signal(signal.SIGTERM, previous)


def _catches_sigterm(pid: int) -> bool:
    """Has the process a SIGTERM handler yet (or has it ended)? /proc's SigCgt mask says."""
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return True
    caught = next(line for line in status.splitlines() if line.startswith("SigCgt:"))
    return bool(int(caught.split()[1], 16) & (1 << (signal.SIGTERM - 1)))


def _children(pid: int) -> set[int]:
    found = set()
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                found.add(int(entry.name))
    return found


@pytest.mark.cli
@pytest.mark.skipif(not Path("/proc").is_dir(), reason="reads /proc")
def test_workers_die_with_a_killed_parent_and_resume_cleans_up_after_it(tmp_path):
    out = tmp_path / "out"
    args = ["render", DEFAULT_SCENE, "--size", "320x180", "--frames", 600, "--jobs", 2,
            "-o", out / "v.mp4"]  # fmt: skip
    process = start(*args)
    parts = out / ".v.mp4.parts"
    wait_for(lambda: parts.is_dir() and len(list(parts.glob(".*partial*"))) >= 2)
    workers = _children(process.pid)
    assert len(workers) >= 2
    process.kill()
    process.communicate(timeout=60)
    wait_for(lambda: not any(Path(f"/proc/{w}").exists() for w in workers), timeout=30)
    # A second run (small, so it ends soon) takes the output over and clears what was left.
    small = ["render", DEFAULT_SCENE, *SEGMENTS, "--frames", 6, "--jobs", 2, "-o", out / "v.mp4"]
    again = cappa(*small)
    assert again.returncode == 0, again.stderr
    assert sorted(p.name for p in out.iterdir()) == ["v.mp4", "v.mp4.json"]


def test_an_idle_worker_ends_on_sigterm():
    import concurrent.futures as cf
    import multiprocessing

    from renderer.batch.jobs import worker_init

    spawn = multiprocessing.get_context("spawn")
    with cf.ProcessPoolExecutor(1, mp_context=spawn, initializer=worker_init,
                                initargs=(None, None, os.getpid())) as pool:  # fmt: skip
        pid = pool.submit(os.getpid).result(timeout=60)
        os.kill(pid, signal.SIGTERM)
        wait_for(lambda: not Path(f"/proc/{pid}").exists() or _zombie(pid), timeout=20)


def _zombie(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] == "Z"
    except OSError:
        return True


# --- outputs that cannot be written --------------------------------------------------------------


def _limit_file_size(size: int):
    return lambda: resource.setrlimit(resource.RLIMIT_FSIZE, (size, size))


# A process under a file-size limit writes no bytecode: CPython's cache write (_write_atomic) keeps
# the first `size` bytes of a longer .pyc and renames it into place, and every later subprocess
# of the session sharing the cache (conftest's PYTHONPYCACHEPREFIX) died on "marshal data too
# short" at start-up (76 failed where this test ran before the cache was full).
_NO_BYTECODE = {"PYTHONDONTWRITEBYTECODE": "1"}


@pytest.mark.cli
@pytest.mark.parametrize(
    "output", [f"f/f_##{f.suffix}" if f.sequence else f"v{f.suffix}" for f in FORMATS.values()]
)
def test_a_file_size_limit_is_one_line_naming_the_output_and_keeps_the_earlier_one(
    tmp_path, output
):
    target = tmp_path / output
    target.parent.mkdir(exist_ok=True)
    earlier = b"earlier good output"
    if "#" not in output:
        target.write_bytes(earlier)
    command = _command(["render", DEFAULT_SCENE, *SEGMENTS, "--frames", 9, "-o", target])
    done = subprocess.run(command, capture_output=True, text=True, env=_env(_NO_BYTECODE),
                          preexec_fn=_limit_file_size(2500), timeout=120)  # fmt: skip
    errors = [line for line in done.stderr.splitlines() if line.startswith("cappa:")]
    assert done.returncode == 1, done.stderr
    assert len(errors) == 1 and "Traceback" not in done.stderr
    assert "file-size limit" in errors[0] and str(target.parent) in errors[0], errors
    assert "-25" not in errors[0] and "ffmpeg version" not in errors[0]
    if "#" not in output:
        assert target.read_bytes() == earlier
    assert leftovers(target.parent) == []


@pytest.mark.cli
@pytest.mark.parametrize(
    "case", ["folder as file", "file as folder", "device", "still folder", "concat folder"]
)
def test_an_output_path_that_cannot_be_a_file_is_bad_usage_in_one_line(tmp_path, case):
    (tmp_path / "d.mp4").mkdir()
    (tmp_path / "plain").write_text("a file")
    (tmp_path / "s.png").mkdir()
    render = ["render", DEFAULT_SCENE, *SMALL, "--frames", 1]
    command = {
        "folder as file": [*render, "-o", tmp_path / "d.mp4"],
        "file as folder": [*render, "-o", tmp_path / "plain" / "v.mp4"],
        "device": [*render, "-o", "/dev/null"],
        "still folder": ["still", DEFAULT_SCENE, *SMALL, "-o", tmp_path / "s.png"],
        "concat folder": ["concat", tmp_path / "plain.mp4", "-o", tmp_path / "d.mp4"],
    }[case]  # fmt: skip
    done = cappa(*command)
    assert done.returncode == 2, done.stderr
    assert len(done.stderr.strip().splitlines()) == 1 and "Traceback" not in done.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d.mp4", "plain", "s.png"]


@pytest.mark.cli
@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_a_read_only_folder_is_a_failed_write_in_one_line(tmp_path):
    folder = tmp_path / "ro"
    folder.mkdir()
    folder.chmod(0o555)
    try:
        done = cappa("render", DEFAULT_SCENE, *SMALL, "--frames", 1, "-o", folder / "v.mp4")
    finally:
        folder.chmod(0o755)
    assert done.returncode == 1 and "Permission denied" in done.stderr
    assert len(done.stderr.strip().splitlines()) == 1


@pytest.mark.cli
def test_a_truncated_part_is_named_by_concat(tmp_path):
    for i in (1, 2):
        done = cappa("render", DEFAULT_SCENE, *SEGMENTS, "--frames", 6, "--shard", f"{i}/2",
                     "-o", tmp_path / "v.mp4")  # fmt: skip
        assert done.returncode == 0, done.stderr
    part = tmp_path / "v.part2of2.mp4"
    part.write_bytes(part.read_bytes()[: part.stat().st_size * 2 // 3])
    parts = [tmp_path / "v.part1of2.mp4", part]
    joined = cappa("concat", *parts, "-o", tmp_path / "j.mp4")
    assert joined.returncode == 2 and "v.part2of2.mp4" in joined.stderr, joined.stderr
    assert len(joined.stderr.strip().splitlines()) == 1
    (tmp_path / "v.part2of2.mp4.json").unlink()  # no manifest to compare: ffmpeg's word then
    joined = cappa("concat", *parts, "-o", tmp_path / "j.mp4")
    assert joined.returncode in (1, 2) and "v.part2of2.mp4" in joined.stderr, joined.stderr
    assert len(joined.stderr.strip().splitlines()) == 1 and "Traceback" not in joined.stderr
    assert not (tmp_path / "j.mp4").exists() and leftovers(tmp_path) == []


@pytest.mark.parametrize(
    "case", ["manifest", "shard manifest", "frame", "parts folder", "concat manifest"]
)
@pytest.mark.cli
def test_a_path_in_the_way_of_what_a_render_writes_is_refused_before_it_renders(tmp_path, case):
    """A manifest path that was a folder was found after the render, exit 1, naming a temporary
    file: every file a render will write (its manifest, a sequence's frames) and the folder its
    parts wait in are looked at first."""
    render = ["render", DEFAULT_SCENE, *SMALL, "--frames", 4]
    in_the_way, command = {
        "manifest": ("v.mp4.json", [*render, "-o", tmp_path / "v.mp4"]),
        "shard manifest": ("f_#.png.2-3.json", [*render, "--shard", "2/2", "-o",
                                                tmp_path / "f_#.png"]),
        "frame": ("f_#.png/", [*render, "-o", tmp_path / "f_#.png"]),
        "parts folder": (".v.mp4.parts", [*render, "--jobs", 2, "output.segment=3",
                                          "-o", tmp_path / "v.mp4"]),
        "concat manifest": ("j.mp4.json", ["concat", tmp_path / "v.mp4", "-o", tmp_path / "j.mp4"]),
    }[case]  # fmt: skip
    if case == "frame":
        in_the_way = "f_2.png"
        (tmp_path / in_the_way).mkdir()
    elif case == "parts folder":
        (tmp_path / in_the_way).write_text("a file")
    else:
        (tmp_path / in_the_way).mkdir()
    if case == "concat manifest":
        assert cappa(*render, "-o", tmp_path / "v.mp4").returncode == 0
    before = sorted(p.name for p in tmp_path.iterdir())
    done = cappa(*command)
    assert done.returncode == 2, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and in_the_way in lines[0] and ".partial" not in lines[0], lines
    assert "frame 1/" not in done.stderr  # refused before a frame was drawn
    assert sorted(p.name for p in tmp_path.iterdir()) == before


@pytest.mark.cli
def test_jobs_under_a_file_size_limit_say_what_they_could_not_make(tmp_path):
    """`--jobs 2` under `ulimit -f` said only "File too large": the processes' shared counter
    is a file (multiprocessing's, in shared memory), which the limit forbids."""
    command = _command(["render", DEFAULT_SCENE, *SMALL, "--frames", 90, "--jobs", 2,
                        "-o", tmp_path / "v.mp4"])  # fmt: skip
    done = subprocess.run(command, capture_output=True, text=True, env=_env(_NO_BYTECODE),
                          preexec_fn=_limit_file_size(2000), timeout=120)  # fmt: skip
    errors = [line for line in done.stderr.splitlines() if line.startswith("cappa:")]
    assert done.returncode == 1 and len(errors) == 1 and "Traceback" not in done.stderr
    assert errors[0].startswith("cappa: error: --jobs 2: ") and "ulimit -f" in errors[0], errors
    assert "/dev/shm" in errors[0] and "--jobs 1" in errors[0]
    assert leftovers(tmp_path) == []


@pytest.mark.cli
def test_a_folder_named_with_a_dot_and_a_slash_is_a_png_sequences_folder(tmp_path):
    """`-o out/v1.5/` was "an unknown output type '.5'", though the '/' says a folder."""
    done = cappa("render", DEFAULT_SCENE, *SMALL, "--frames", 2, "-o", f"{tmp_path}/v1.5/")
    assert done.returncode == 0, done.stderr
    assert sorted(p.name for p in (tmp_path / "v1.5").iterdir()) == [
        "frame_####.png.json", "frame_0000.png", "frame_0001.png",
    ]  # fmt: skip
    listed = cappa("variants", DEFAULT_SCENE, "--matrix", "seed=1,2", "-o",
                   f"{tmp_path}/s{{seed}}.v1/", "--list")  # fmt: skip
    assert listed.returncode == 0 and "s2.v1/frame_####.png" in listed.stdout, listed.stderr
    assert cappa("validate", DEFAULT_SCENE, "-o", f"{tmp_path}/x.5/").returncode == 0
    without = cappa("render", DEFAULT_SCENE, *SMALL, "--frames", 2, "-o", f"{tmp_path}/w1.5")
    assert without.returncode == 2 and "a folder, ending in '/'" in without.stderr
    still = cappa("still", DEFAULT_SCENE, *SMALL, "-o", f"{tmp_path}/st.5/")  # a still is a file
    assert still.returncode == 2 and len(still.stderr.splitlines()) == 1, still.stderr
