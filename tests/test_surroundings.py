"""What lies around cappa, made hostile for real: an ffmpeg that lies, names of any bytes, links
planted in the output folder, a cluster that is not one, a cache that is untrusted input. Each
ends in one line naming the path and the cause, the promised exit status, no traceback, the
earlier output byte-identical and nothing left behind."""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import click
import numpy as np
import pytest

from renderer.output import manifest
from renderer.output.ffmpeg import count_frames
from renderer.resources import DEFAULT_SCENE
from tests.conftest import SMALL, _command, _env, cappa, long_cappa, probe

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
@pytest.mark.cli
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
@pytest.mark.cli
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


# --- paths are bytes, and ffmpeg reads names as URLs ---------------------------------------------


def _render_in(folder: Path, name: str, *how, frames=8):
    return cappa("render", DEFAULT_SCENE, *SEGMENTS, "--frames", frames, *how, "-o", name,
                 "--quiet", cwd=folder)  # fmt: skip


def split_in(jobs: int) -> list:
    return ["--jobs", 1] if jobs == 1 else ["--jobs", jobs, "--chunks", jobs]


NAMES = {
    "colon": "sunset-12:30.mp4",
    "colon-gif": "sunset-12:30.gif",
    "not-utf8": "\udcffv'q.mp4",  # the byte 0xFF (as Python spells it) and a quote
    "protocol-like": "concat:a.mp4",
    "240-bytes": "é" * 118 + "abcd.mp4",
    "240-bytes-gif": "g" * 236 + ".gif",
    "240-bytes-png": "p" * 232 + "####.png",
}


@pytest.mark.parametrize("name", NAMES.values(), ids=NAMES.keys())
@pytest.mark.parametrize("jobs", [1, 2])
@pytest.mark.cli
def test_any_legal_name_renders_one_process_or_chunks(tmp_path, name, jobs):
    if jobs == 2 and name.endswith(".gif"):
        pytest.skip("a GIF is not split")
    assert len(os.fsencode(name)) == 240 or "240" not in name
    done = _render_in(tmp_path, name, *split_in(jobs))
    assert done.returncode == 0, done.stderr
    outputs = [p for p in tmp_path.iterdir() if not p.name.endswith(".json")]
    assert all(not p.name.startswith(".") for p in tmp_path.iterdir())  # nothing left behind
    if name.endswith(".png"):
        assert len(outputs) == 8
    else:
        assert [p.name for p in outputs] == [name]
        assert count_frames(outputs[0]) == 8


@pytest.mark.cli
def test_a_line_break_and_odd_bytes_in_the_working_folder_are_no_obstacle(tmp_path):
    folder = tmp_path / "we\nird\udcff:12"
    folder.mkdir()
    for jobs in (1, 2):
        done = _render_in(folder, f"v{jobs}.mp4", *split_in(jobs))
        assert done.returncode == 0, done.stderr
    for i in (1, 2):
        assert _render_in(folder, "s.mp4", "--shard", f"{i}/2").returncode == 0
    joined = cappa("concat", "s.part1of2.mp4", folder / "s.part2of2.mp4", "-o", "s.mp4",
                   cwd=folder)  # fmt: skip
    assert joined.returncode == 0, joined.stderr
    same = {(folder / n).read_bytes() for n in ("v1.mp4", "v2.mp4", "s.mp4")}
    assert len(same) == 1  # the same bytes however it was split


@pytest.mark.parametrize("what", ["mp4", "sequence"])
@pytest.mark.cli
def test_a_name_too_long_for_its_manifest_is_refused_before_rendering(tmp_path, what):
    name = "b" * 250 + ".mp4" if what == "mp4" else "b" * 247 + "#.png"
    done = _render_in(tmp_path, name)
    assert done.returncode == 2
    one_line_error(done, "bytes", "255")
    assert list(tmp_path.iterdir()) == []


# --- links planted in the output folder ----------------------------------------------------------


def _plant(where: Path, how: str, victim: Path) -> None:
    if how == "link":
        where.symlink_to(victim)
    elif how == "dangling link":
        where.symlink_to(victim.with_name("created-through-a-link"))
    else:
        os.mkfifo(where)


@pytest.mark.parametrize("how", ["link", "dangling link", "fifo"])
@pytest.mark.parametrize("command", ["render", "sequence", "still", "concat"])
@pytest.mark.cli
def test_a_lock_planted_as_a_link_or_fifo_is_never_followed(tmp_path, command, how):
    out, elsewhere = tmp_path / "out", tmp_path / "elsewhere"
    out.mkdir()
    elsewhere.mkdir()
    victim = elsewhere / "victim"
    victim.write_bytes(b"precious")
    target = {"render": "v.mp4", "sequence": "f_#.png", "still": "s.png", "concat": "j.mp4"}
    args = {
        "render": ["render", DEFAULT_SCENE, *SEGMENTS, "--frames", 4],
        "sequence": ["render", DEFAULT_SCENE, *SEGMENTS, "--frames", 2],
        "still": ["still", DEFAULT_SCENE, *SMALL],
        "concat": ["concat", out / "v.mp4"],
    }[command]
    assert (
        cappa("render", DEFAULT_SCENE, *SEGMENTS, "--frames", 4, "-o", out / "v.mp4").returncode
        == 0
    )
    if command != "render":
        assert cappa(*args, "-o", out / target[command]).returncode == 0
    locked = out / target[command]
    lock = out / f".{locked.name}{'.json' if command == 'sequence' else ''}.lock"
    _plant(lock, how, victim)
    before, victims = digests(out), digests(elsewhere)
    done = cappa(*args, "-o", out / target[command], timeout=60)
    assert done.returncode == 1
    one_line_error(done, str(lock))
    assert digests(out) == before and digests(elsewhere) == victims


@pytest.mark.cli
def test_a_parts_folder_planted_as_a_link_is_never_written_through(tmp_path):
    out, elsewhere = tmp_path / "out", tmp_path / "elsewhere"
    out.mkdir()
    elsewhere.mkdir()
    (out / ".v.mp4.parts").symlink_to(elsewhere)
    done = cappa("render", DEFAULT_SCENE, *SEGMENTS, "--frames", 8, "--jobs", 2, "--chunks", 2,
                 "-o", out / "v.mp4")  # fmt: skip
    assert done.returncode == 1
    one_line_error(done, ".v.mp4.parts", "link")
    assert list(elsewhere.iterdir()) == []
    assert sorted(p.name for p in out.iterdir()) == [".v.mp4.parts"]


# --- resume by content, not by who wrote last ----------------------------------------------------


def _sequence(pattern: Path, *more, frames=6):
    done = cappa("render", DEFAULT_SCENE, *SMALL, "--frames", frames, "-o", pattern, "--json",
                 "--jobs", 1, *more)  # fmt: skip
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout)["frames"]


@pytest.mark.cli
def test_resume_keeps_only_frames_whose_content_is_the_works(tmp_path):
    """A paused process of another scene and size that began first and wrote last, and a still
    written into the pattern: by the clock both looked like the work's own frames."""
    pattern = tmp_path / "a" / "f_#.png"
    assert _sequence(pattern, "--seed", 1) == 6
    truth = {p.name: p.read_bytes() for p in pattern.parent.glob("f_*.png")}
    other = tmp_path / "b" / "f_#.png"  # another scene, another size
    assert _sequence(other, "--seed", 2, "--size", "64x36") == 6
    record = json.loads((other.parent / "f_#.png.json").read_text())
    record.update(started_ns=1, runs_ns=[1], output=str(pattern))  # it began before everything
    (pattern.parent / "g.json").write_text(json.dumps(record))
    shutil.copy(other.parent / "f_2.png", pattern.parent / "f_2.png")  # and wrote after
    still = cappa("still", DEFAULT_SCENE, *SMALL, "--seed", 3, "-o", pattern.parent / "f_4.png")
    assert still.returncode == 0, still.stderr
    assert _sequence(pattern, "--seed", 1, "--resume") == 2
    assert {p.name: p.read_bytes() for p in pattern.parent.glob("f_*.png")} == truth
    assert _sequence(pattern, "--seed", 1, "--resume") == 0


@pytest.mark.cli
def test_a_sequence_stopped_part_way_names_its_finished_frames_for_resume(tmp_path):
    pattern = tmp_path / "f_###.png"
    record_file = tmp_path / "f_###.png.json"

    def recorded() -> dict:
        try:
            return json.loads(record_file.read_text()).get("frame_sha256") or {}
        except (OSError, ValueError):
            return {}

    args = ["render", DEFAULT_SCENE, *SMALL, "--frames", 60, "--jobs", 1, "-o", pattern]
    # 60 tiny frames take under a second now, less than the journal's 2 s: the render finished
    # before a journal named 3 frames, and the SIGINT found nothing to stop. The stopped run's
    # frames take 50 ms each and its journal is written every 0.2 s, so the stop lands part-way.
    slowed = probe(
        "import time\n"
        "import renderer.output.manifest as m\n"
        "m.JOURNAL_S = 0.2\n"
        "note = m.FrameJournal.note\n"
        "def slow(self, frame, digest):\n"
        "    note(self, frame, digest)\n"
        "    time.sleep(0.05)\n"
        "m.FrameJournal.note = slow\n"
    )
    process = long_cappa(*args, started=lambda: len(recorded()) >= 3, probe=slowed)
    process.send_signal(signal.SIGINT)
    assert process.wait(60) == 130
    done = recorded()
    assert len(done) >= 3
    assert all(
        manifest.frame_digest(tmp_path / f"f_{int(k):03d}.png") == d for k, d in done.items()
    )
    resumed = cappa(*args, "--resume", "--json")
    assert resumed.returncode == 0, resumed.stderr
    assert 0 < json.loads(resumed.stdout)["frames"] <= 60 - len(done)


# --- every number has a bound, options too -------------------------------------------------------


@pytest.mark.parametrize("command", ["info", "still"])
@pytest.mark.parametrize("device", ["-2147483648", "-1", "2147483648", "1024"])
@pytest.mark.cli
def test_a_device_index_out_of_bounds_is_bad_usage_not_a_crash(tmp_path, command, device):
    args = (
        ["info"]
        if command == "info"
        else ["still", DEFAULT_SCENE, *SMALL, "-o", tmp_path / "s.png"]
    )
    done = cappa(*args, f"--device={device}")
    assert done.returncode == 2
    one_line_error(done, "--device", device)
    assert list(tmp_path.iterdir()) == []


def _numeric_options():
    """Every option of every command that takes a number: (command, option, type)."""
    from cli.main import main

    for name, command in main.commands.items():
        for param in command.params:
            kind = param.type
            if isinstance(param, click.Option) and not param.is_flag:
                if isinstance(kind, click.types._NumberParamTypeBase) or kind.name == "N|auto":
                    yield name, param.opts[0], kind


@pytest.fixture
def in_process(tmp_path):
    """The command line run here (click's runner), its signal handlers put back after."""
    from click.testing import CliRunner

    from cli.main import main

    handlers = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    yield lambda *args: CliRunner().invoke(main, [str(a) for a in args])
    for sig, handler in handlers.items():
        signal.signal(sig, handler)


@pytest.mark.parametrize("command, option, kind", list(_numeric_options()))
def test_every_numeric_option_of_every_command_has_a_bound(
    tmp_path, in_process, command, option, kind
):
    needs = {
        "render": [DEFAULT_SCENE, "-o", tmp_path / "r.mp4"],
        "still": [DEFAULT_SCENE, "-o", tmp_path / "s.png"],
        "variants": [DEFAULT_SCENE, "--matrix", "seed=1", "-o", tmp_path / "v{seed}.mp4",
                     "--contact-sheet", tmp_path / "sheet.png"],
        "info": [],
    }.get(command, [DEFAULT_SCENE])  # fmt: skip
    floats = isinstance(kind, click.types.FloatParamType)
    for value in ["-2147483648", "99999999999999999999", *(["nan", "-inf"] if floats else [])]:
        done = in_process(command, *needs, f"{option}={value}")
        assert done.exit_code == 2, (value, done.output)
        assert option in done.output or "override" in done.output, done.output
        assert "Traceback" not in done.output
    assert list(tmp_path.iterdir()) == []


# --- the cluster's failures are one line ---------------------------------------------------------

QUICK_DASK = {"DASK_DISTRIBUTED__COMM__TIMEOUTS__CONNECT": "2s"}  # Dask's own bound, shortened


@pytest.fixture(params=["silent", "answering"])
def web_server(request):
    """A server on 127.0.0.1 that is not Dask's: a web server that waits for a request line
    (Dask's client waited for ever), or one that answers at once ("HTTP/1.1 400": Dask read
    it as a frame of 3 EiB)."""
    import socketserver
    import threading

    answer = request.param == "answering"

    class Handler(socketserver.BaseRequestHandler):
        def handle(self):
            if answer:
                self.request.sendall(b"HTTP/1.1 400 Bad Request\r\nContent-Length: 0\r\n\r\n")
            self.request.settimeout(10)
            with contextlib.suppress(OSError):
                self.request.recv(1 << 16)

    server = socketserver.ThreadingTCPServer(("127.0.0.1", 0), Handler)
    server.daemon_threads = True
    threading.Thread(target=server.serve_forever, daemon=True).start()
    yield f"tcp://127.0.0.1:{server.server_address[1]}"
    server.shutdown()
    server.server_close()


def _dask_commands(tmp_path, address):
    common = [DEFAULT_SCENE, *SMALL, "--frames", 4, "--executor", "dask", "--scheduler", address]
    return [
        ["render", *common, "-o", tmp_path / "v.mp4"],
        ["render", *common, "-o", tmp_path / "f" / "f_#.png"],
        ["variants", *common, "--matrix", "seed=1,2", "-o", tmp_path / "s{seed}.mp4"],
    ]


@pytest.mark.cli
def test_a_web_server_as_the_scheduler_is_one_line(tmp_path, web_server):
    pytest.importorskip("distributed")
    for args in _dask_commands(tmp_path, web_server):
        done = cappa(*args, env=QUICK_DASK, timeout=60)
        assert done.returncode == 2, done.stderr
        one_line_error(done, web_server, "Dask scheduler")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.cli
def test_a_scheduler_with_no_workers_says_nothing_can_run(tmp_path):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(
        n_workers=0, processes=False, protocol="tcp://", host="127.0.0.1", dashboard_address=None
    ) as cluster:
        for args in _dask_commands(tmp_path, cluster.scheduler_address):
            done = cappa(*args, env=QUICK_DASK, timeout=60)
            assert done.returncode == 1, done.stderr
            one_line_error(done, cluster.scheduler_address, "no workers", "nothing can run")
    assert list(tmp_path.iterdir()) == []


# --- what cappa writes, it reads back ------------------------------------------------------------

LOOKALIKES = ["1e3", "2e-3", "0o17", "0x1F", "017", "1:30", "1_0", "2024-06-01", "true", "Yes",
              "off", "null", "~", ".inf", "-.5", "+1", ".nan", "NaN", "- a", "a: b", "#x", " x",
              "x ", "[1]", "{a}", "'q'", '"q"', "@x", "`x", "%x", "!x", "&x", "*x", "|", ">",
              "é", "v1.0", ""]  # fmt: skip


@pytest.mark.slow
def test_config_quotes_every_string_its_own_loader_would_read_as_something_else(tmp_path):
    from renderer.batch.jobs import SceneSource
    from renderer.output.manifest import scene_hash
    from renderer.scene.config import scene_yaml

    for text in LOOKALIKES:
        source = SceneSource.from_path(DEFAULT_SCENE, [f"name={json.dumps(text)}"])
        scene = source.load()
        assert scene.name == text
        written = tmp_path / "resolved.yaml"
        written.write_text(scene_yaml(scene, source.base_dir))
        again = SceneSource.from_path(written).load()
        assert again.name == text and scene_hash(again) == scene_hash(scene), text


@pytest.mark.cli
def test_config_names_assets_so_that_it_loads_on_another_machine(tmp_path):
    from renderer.batch.jobs import SceneSource
    from renderer.output.manifest import scene_hash

    here = tmp_path / "here"
    (here / "maps").mkdir(parents=True)
    shutil.copy(DEFAULT_SCENE.parent.parent / "assets" / "heightmap.png", here / "maps" / "h.png")
    (here / "scene.yaml").write_text("name: '1e3'\nterrain: {heightmap: maps/h.png}\n")
    done = cappa("config", here / "scene.yaml", "--seed", 4)
    assert done.returncode == 0, done.stderr
    assert str(tmp_path) not in done.stdout and "heightmap: maps/h.png" in done.stdout
    (here / "resolved.yaml").write_text(done.stdout)
    elsewhere = tmp_path / "another-machine"
    shutil.copytree(here, elsewhere)
    shutil.rmtree(here)  # nothing of this machine's paths is needed
    expected = SceneSource.from_path(elsewhere / "scene.yaml", ["seed=4"]).load()
    again = SceneSource.from_path(elsewhere / "resolved.yaml").load()
    assert scene_hash(again) == scene_hash(expected) and again.name == "1e3"
    bundled = cappa("config", "cappadocia")  # a bundled scene's assets: their bundled names
    assert "/assets/" not in bundled.stdout and "heightmap: heightmap.png" in bundled.stdout


# --- the cache is read as untrusted input --------------------------------------------------------


def _plant_cache_entry(path: Path, kind: str) -> None:
    import numpy as np

    path.unlink()
    if kind == "link to /dev/zero":
        path.symlink_to("/dev/zero")
    elif kind == "fifo":
        os.mkfifo(path)
    elif kind == "huge":  # sparse: 8 GB that a read without a bound would take
        with open(path, "wb") as f:
            f.truncate(8 << 30)
    elif kind == "garbage":
        path.write_bytes(b"\x93NUMPY garbage" * 100)
    elif path.suffix == ".npy":  # foreign: a bake of another shape
        np.save(path, np.zeros((3, 5), np.float64))
    else:  # foreign: a validator of another schema
        import pickle

        import pydantic

        path.write_bytes(pickle.dumps(pydantic.TypeAdapter(dict[str, int]).validator))


@pytest.mark.parametrize("kind", ["link to /dev/zero", "fifo", "huge", "garbage", "foreign"])
@pytest.mark.cli
def test_every_cache_entry_is_read_as_untrusted_input(tmp_path, kind):
    env = {"CAPPA_CACHE": str(tmp_path / "cache")}
    still = ["still", DEFAULT_SCENE, *SMALL]
    assert cappa(*still, "-o", tmp_path / "a.png", env=env).returncode == 0
    entries = sorted((tmp_path / "cache").rglob("*.*"))
    assert {p.suffix for p in entries} == {".npy", ".pickle"}  # the bakes and the validator
    for entry in entries:
        _plant_cache_entry(entry, kind)
    done = cappa(*still, "-o", tmp_path / "b.png", env=env, timeout=120)  # a FIFO blocked it
    assert done.returncode == 0, done.stderr
    assert "Traceback" not in done.stderr
    assert (tmp_path / "b.png").read_bytes() == (tmp_path / "a.png").read_bytes()
    for entry in entries:  # rebuilt: a regular file again, of its own size
        assert entry.is_file() and not entry.is_symlink() and entry.stat().st_size < 64 << 20


# --- smaller ones --------------------------------------------------------------------------------

NO_FFMPEG = {"IMAGEIO_FFMPEG_EXE": "/nonexistent/ffmpeg"}


@pytest.mark.cli
def test_info_json_is_json_without_ffmpeg_and_says_why():
    done = cappa("info", "--json", env=NO_FFMPEG)
    assert done.returncode == 1
    report = json.loads(done.stdout)
    assert "/nonexistent/ffmpeg" in report["ffmpeg"]["error"] and "renderer" in report["gl"]
    one_line_error(cappa("info", env=NO_FFMPEG), "no ffmpeg", "/nonexistent/ffmpeg")


@pytest.mark.cli
def test_without_ffmpeg_a_good_part_is_not_called_unreadable_and_nothing_renders(tmp_path):
    part = tmp_path / "p.mp4"
    assert cappa("render", DEFAULT_SCENE, *SEGMENTS, "--frames", 4, "-o", part).returncode == 0
    before = digests(tmp_path)
    render = ["render", DEFAULT_SCENE, *SMALL, "--frames", 4, "-o"]
    for args in (["concat", part, "-o", tmp_path / "j.mp4"], [*render, tmp_path / "v.mp4"],
                 [*render, tmp_path / "v.gif"]):  # fmt: skip
        done = cappa(*args, env=NO_FFMPEG)
        assert done.returncode == 1
        line = one_line_error(done, "no ffmpeg", "/nonexistent/ffmpeg")
        assert "readable" not in line and "frame 1" not in done.stderr
    assert digests(tmp_path) == before


@pytest.mark.parametrize(
    "args",
    [["render", "--jobs", 2, "-o", "v.mp4"], ["render", "--jobs", 1, "-o", "v.mp4"],
     ["render", "--jobs", 2, "-o", "f/f_#.png"], ["still", "-o", "s.png"]],
    ids=["jobs-2", "jobs-1", "sequence", "still"],
)  # fmt: skip
@pytest.mark.cli
def test_a_removed_working_folder_is_named(tmp_path, args):
    gone = tmp_path / "gone"
    gone.mkdir()
    command = [sys.executable, "-c", "import os, subprocess, sys; os.rmdir(os.getcwd()); "
               "sys.exit(subprocess.run(sys.argv[1:]).returncode)", *_command(
                   [args[0], DEFAULT_SCENE, *SEGMENTS, "--frames", 8, *args[1:]])]  # fmt: skip
    done = subprocess.run(
        command, cwd=gone, capture_output=True, text=True, env=_env(), timeout=120
    )
    assert done.returncode == 1
    one_line_error(done, str(gone), "removed")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.cli
def test_a_contact_sheet_of_stills_of_different_sizes_fits_each_in_its_cell(tmp_path):
    from PIL import Image

    axes = ["--matrix", "output.width=96,320", "--matrix", "terrain.texture_repeat=14"]
    sheet_file, out = tmp_path / "s.png", tmp_path / "v{output.width}.mp4"
    done = cappa("variants", DEFAULT_SCENE, *SMALL, "--frames", 2, *axes, "--quiet",
                 "-o", out, "--contact-sheet", sheet_file)  # fmt: skip
    assert done.returncode == 0, done.stderr
    sheet = np.asarray(Image.open(sheet_file).convert("RGB")).astype(int)
    drawn = np.any(sheet != np.array([18, 18, 22]), axis=2)
    cell, gap, top = 320, 4, 4  # cells of the larger still
    assert sheet.shape[1] == 2 * cell + 3 * gap
    rows = drawn[top : top + 54]
    left = gap + (cell - 96) // 2
    assert rows[:, gap:left].sum() == 0 and rows[:, left : left + 96].all()  # centred, whole
    assert rows[:, 2 * gap + cell : 2 * gap + 2 * cell].all()  # the large one, all of it, apart
    assert drawn[top - 1, left : left + 96].sum() == 0  # nothing of another still above it


def test_a_long_label_wraps_within_its_cell_rather_than_being_cut_to_its_first_word():
    from PIL import Image, ImageDraw

    from renderer.output.contact_sheet import _font, _wrap

    draw, font = ImageDraw.Draw(Image.new("RGB", (1, 1))), _font(13)
    label = "output.width=96, balloons.light.intensity=1.25, seed=7"
    lines = _wrap(label, draw, font, 154)
    assert 1 < len(lines) <= 3 and all(draw.textlength(line, font=font) <= 154 for line in lines)
    assert " ".join(lines).replace(", ", ",").replace(" ", "") == label.replace(" ", "")
    longer = _wrap(label * 5, draw, font, 154)
    assert len(longer) == 3 and longer[-1].endswith("…")


@pytest.mark.parametrize("name", ["v.mp4", "v.mp4.json", "v.gif", "f_0.png", "s.png"])
@pytest.mark.cli
def test_an_output_planted_as_a_link_is_replaced_never_written_through(tmp_path, name):
    out, victim = tmp_path / "out", tmp_path / "victim"
    out.mkdir()
    victim.write_bytes(b"precious")
    (out / name).symlink_to(victim)
    target = {"v.mp4.json": "v.mp4", "f_0.png": "f_#.png"}.get(name, name)
    args = ["still", DEFAULT_SCENE, *SMALL] if name == "s.png" else [
        "render", DEFAULT_SCENE, *SEGMENTS, "--frames", 2, "--jobs", 1]  # fmt: skip
    done = cappa(*args, "-o", out / target)
    assert done.returncode == 0, done.stderr
    assert victim.read_bytes() == b"precious" and not (out / name).is_symlink()


def test_ffmpeg_s_reason_is_kept_when_it_is_all_in_its_summary_lines():
    from renderer.output.ffmpeg import reason

    said = (
        "[out#0/mp4 @ 0x55d0] Error opening output .s-12:30.mp4.x.partial.mp4: Protocol not found\n"
        "Error opening output file .s-12:30.mp4.x.partial.mp4.\n"
        "Error opening output files: Protocol not found\n"
    )
    assert "Protocol not found" in reason(said, 8) and "0x55d0" not in reason(said, 8)
