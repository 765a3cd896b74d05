"""Sinks with synthetic frames: numbering, decoding back, and nothing lost on failure."""

from __future__ import annotations

import errno
import os
import shutil
import signal
import time

import imageio.v3 as iio
import numpy as np
import pytest

from renderer.errors import EncoderError, SceneError
from renderer.output import ffmpeg
from renderer.output.ffmpeg import count_frames
from renderer.output.formats import FORMATS, open_sink
from renderer.output.sinks import Mp4Sink, PngSequence
from renderer.pipeline import render_to_sink
from renderer.resources import DEFAULT_SCENE
from renderer.scene.load import load_scene_text
from tests.conftest import SMALL, cappa


def frames(n: int, w: int = 64, h: int = 48):
    for i in range(n):
        f = np.zeros((h, w, 4), dtype=np.uint8)
        f[..., 0] = i * 20
        f[: h // 2, :, 1] = 200  # top half green: checks the row order
        f[..., 3] = 255
        yield i, f


def test_png_sequence_numbers_frames_from_zero_with_padding(tmp_path):
    sink = PngSequence(tmp_path / "f" / "frame_####.png")
    for i, f in frames(3):
        sink.write(i, f)
    sink.close()
    names = sorted(p.name for p in (tmp_path / "f").iterdir())
    assert names == ["frame_0000.png", "frame_0001.png", "frame_0002.png"]
    image = iio.imread(tmp_path / "f" / "frame_0002.png")
    assert image.shape == (48, 64, 3) and image[0, 0, 1] == 200 and image[-1, 0, 1] == 0
    assert image[0, 0, 0] == 40


def test_a_folder_output_is_a_png_sequence(tmp_path):
    sink = open_sink(tmp_path, 64, 48, 30)
    assert isinstance(sink, PngSequence) and sink.frame_path(7).name == "frame_0007.png"


class _FakeRenderer:
    """Draws frame k as grey k and notes which PNGs of the sequence are on disk at each draw."""

    width, height = 32, 16

    def __init__(self, folder):
        self.folder, self.seen = folder, []

    def buffer(self):
        return np.empty((self.height, self.width, 4), np.uint8)

    def render(self, state, out):
        self.seen.append(sorted(p.name for p in self.folder.glob("f_*.png")))
        out[...] = state.frame
        return out


def test_a_sequence_first_frame_is_on_disk_before_the_second_is_drawn(tmp_path):
    """The GL calls hold the GIL, so a writer thread would only start on frame 0 once frame 1 is
    drawn: the first file (the one someone waits for) is written before the next draw."""
    scene = load_scene_text("", ["output.frames=4"])
    renderer = _FakeRenderer(tmp_path)
    stats = render_to_sink(scene, renderer, range(4), PngSequence(tmp_path / "f_##.png"))
    assert renderer.seen[1] == ["f_00.png"]
    assert iio.imread(tmp_path / "f_00.png")[0, 0, 0] == 0 and stats.frames == 4
    assert [iio.imread(tmp_path / f"f_{k:02d}.png")[0, 0, 0] for k in range(4)] == [0, 1, 2, 3]


def test_mp4_decodes_back_with_count_size_and_fps(tmp_path):
    path = tmp_path / "v.mp4"
    sink = Mp4Sink(path, 64, 48, 24, crf=18, preset="ultrafast")
    for i, f in frames(10):
        sink.write(i, f)
    sink.close()
    decoded = list(iio.imiter(path))
    assert len(decoded) == 10 and decoded[0].shape == (48, 64, 3)
    assert decoded[0][2, 2, 1] > 150 and decoded[0][-3, 2, 1] < 60  # top row first
    meta = iio.immeta(path)
    assert abs(meta["fps"] - 24) < 0.01
    assert not [p for p in tmp_path.iterdir() if "partial" in p.name]


def test_mp4_needs_even_dimensions(tmp_path):
    with pytest.raises(SceneError, match="even"):
        open_sink(tmp_path / "x.mp4", 65, 48, 30)
    assert not list(tmp_path.iterdir())


@pytest.mark.parametrize("kind", FORMATS.values(), ids=lambda f: f.name)
def test_every_format_writes_every_frame_readable_and_leaves_no_temporary(tmp_path, kind):
    path = tmp_path / (f"f_##{kind.suffix}" if kind.sequence else f"a{kind.suffix}")
    sink = open_sink(path, 64, 48, 10, 23, "ultrafast", (0,))
    for i, f in frames(4):
        sink.write(i, f)
    sink.close()
    files = sorted(tmp_path.iterdir())
    decoded = [frame for p in files for frame in iio.imiter(p)]
    assert len(decoded) == 4 and decoded[0].shape[:2] == (48, 64)
    assert [p.name for p in files] == (
        [f"f_{k:02d}{kind.suffix}" for k in range(4)] if kind.sequence else [path.name]
    )


def test_abort_keeps_an_earlier_good_file_and_leaves_no_temp(tmp_path):
    path = tmp_path / "v.mp4"
    path.write_bytes(b"an earlier good render")
    sink = Mp4Sink(path, 64, 48, 24, crf=18, preset="ultrafast")
    for i, f in frames(3):
        sink.write(i, f)
    sink.abort()
    assert path.read_bytes() == b"an earlier good render"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["v.mp4"]


def test_ffmpeg_failure_reports_ffmpeg_own_words(tmp_path):
    path = tmp_path / "v.mp4"
    sink = Mp4Sink(path, 64, 48, 24, crf=18, preset="ultrafast")
    wrong = np.zeros((10, 10, 4), dtype=np.uint8)  # too short for a frame: ffmpeg sees a stub
    sink.write(0, wrong)
    with pytest.raises(EncoderError, match="ffmpeg failed writing .*v.mp4") as failure:
        sink.close()
    assert "\n" not in str(failure.value) and "version" not in str(failure.value)
    assert not path.exists()
    assert not list(tmp_path.iterdir())


@pytest.mark.slow
@pytest.mark.parametrize("when", ["writing", "finishing"])
def test_a_stopped_ffmpeg_is_killed_and_said_not_waited_on_for_ever(tmp_path, monkeypatch, when):
    monkeypatch.setattr(ffmpeg, "STALL_S", 1.0)
    monkeypatch.setattr(ffmpeg, "POLL_S", 0.1)
    path = tmp_path / "v.mp4"
    path.write_bytes(b"an earlier good render")
    sink = Mp4Sink(path, 320, 240, 24, crf=18, preset="ultrafast")
    big = np.zeros((240, 320, 4), np.uint8)  # 300 KB: more than a pipe holds
    sink.write(0, big)
    process = sink.encoders[0].process
    os.kill(process.pid, signal.SIGSTOP)
    started = time.monotonic()
    with pytest.raises(EncoderError, match=r"writing .*v\.mp4: ffmpeg took no input and used no"):
        if when == "writing":
            for i in range(1, 4):
                sink.write(i, big)
        sink.finish()
    assert time.monotonic() - started < 10 and process.poll() is not None  # killed
    sink.abort()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["v.mp4"]
    assert path.read_bytes() == b"an earlier good render"


@pytest.mark.slow
def test_a_wrapper_scripts_ffmpeg_is_counted_as_working_and_dies_with_it(tmp_path, monkeypatch):
    """IMAGEIO_FFMPEG_EXE may be a script that runs ffmpeg without exec: the script uses no CPU
    while its ffmpeg encodes, and killing the script alone would orphan the ffmpeg."""
    real = ffmpeg.exe()
    wrapper = tmp_path / "ffmpeg-wrapper"
    wrapper.write_text(f'#!/bin/sh\n"{real}" "$@"\n')
    wrapper.chmod(0o755)
    monkeypatch.setenv("IMAGEIO_FFMPEG_EXE", str(wrapper))
    monkeypatch.setattr(ffmpeg, "STALL_S", 0.5)
    monkeypatch.setattr(ffmpeg, "POLL_S", 0.05)
    frame = np.random.default_rng(0).integers(0, 255, (360, 640, 4), np.uint8)
    sink = Mp4Sink(tmp_path / "v.mp4", 640, 360, 24, crf=18, preset="veryslow")
    for i in range(24):  # seconds of veryslow work, the pipe full, the script idle
        sink.write(i, frame)
    for temp, target in sink.finish():  # no false stall
        temp.replace(target)
    assert count_frames(tmp_path / "v.mp4") == 24

    sink = Mp4Sink(tmp_path / "w.mp4", 640, 360, 24, crf=18, preset="ultrafast")
    sink.write(0, frame)
    group = sink.encoders[0].process.pid
    children = [int(p) for p in os.popen(f"pgrep -g {group}").read().split()]
    assert len(children) == 2  # the script and its ffmpeg
    os.killpg(group, signal.SIGSTOP)
    with pytest.raises(EncoderError, match="took no input and used no CPU"):
        for i in range(1, 4):
            sink.write(i, frame)
    sink.abort()
    time.sleep(0.2)
    assert not [p for p in children if _alive(p)]  # both gone, none orphaned


def _alive(pid: int) -> bool:
    """Running or stopped; not gone, nor a zombie waiting for init to reap it."""
    try:
        with open(f"/proc/{pid}/stat", "rb") as stat:
            return stat.read().rsplit(b")", 1)[1].split()[0] not in (b"Z", b"X")
    except FileNotFoundError:
        return False


@pytest.mark.slow
def test_a_stopped_ffmpeg_is_killed_in_a_join_and_a_count_too(tmp_path, monkeypatch):
    stops = tmp_path / "ffmpeg-stops"
    stops.write_text("#!/bin/sh\nkill -STOP $$\n")  # an ffmpeg that hangs before it starts
    stops.chmod(0o755)
    monkeypatch.setenv("IMAGEIO_FFMPEG_EXE", str(stops))
    monkeypatch.setattr(ffmpeg, "STALL_S", 0.5)
    monkeypatch.setattr(ffmpeg, "POLL_S", 0.05)
    with pytest.raises(EncoderError, match=r"v\.mp4: cannot count its frames: ffmpeg took no"):
        count_frames(tmp_path / "v.mp4")
    with pytest.raises(EncoderError, match=r"cannot join into .*j\.mp4: ffmpeg took no input"):
        ffmpeg.join([tmp_path / "v.mp4"], tmp_path / "j.mp4", tmp_path / "list.txt", 30.0)


def test_an_encoder_writes_past_descriptor_1023(tmp_path):
    """poll, not select: a process holding many files (a long-lived worker) still encodes."""
    import resource

    soft, hard = resource.getrlimit(resource.RLIMIT_NOFILE)
    if min(hard, 4096) < 1200:
        pytest.skip("too few file descriptors allowed here")
    resource.setrlimit(resource.RLIMIT_NOFILE, (max(soft, 1200), hard))
    held = [open(os.devnull) for _ in range(1100)]
    try:
        sink = Mp4Sink(tmp_path / "v.mp4", 64, 48, 24, crf=18, preset="ultrafast")
        for i, f in frames(3):
            sink.write(i, f)
        assert sink.encoders[0]._stdin.fileno() > 1023
        for temp, target in sink.finish():
            temp.replace(target)
    finally:
        for f in held:
            f.close()
        resource.setrlimit(resource.RLIMIT_NOFILE, (soft, hard))
    assert count_frames(tmp_path / "v.mp4") == 3


def test_unknown_output_type_is_a_clear_error(tmp_path):
    with pytest.raises(SceneError, match="unknown output type"):
        open_sink(tmp_path / "x.avi", 64, 48, 30)
    with pytest.raises(SceneError, match="'#'"):
        PngSequence(tmp_path / "x.png")


def test_mp4_colours_survive_the_trip_and_are_tagged_bt709(tmp_path):
    import subprocess

    import imageio_ffmpeg

    colours = np.array([[255, 0, 0], [0, 255, 0], [0, 0, 255], [230, 140, 60], [40, 60, 200]])
    sink = Mp4Sink(tmp_path / "c.mp4", 64, 64, 30, 0, "veryfast")
    for i, c in enumerate(colours):
        f = np.full((64, 64, 4), 255, dtype=np.uint8)
        f[..., :3] = c
        sink.write(i, f)
    sink.close()
    decoded = [d[16:48, 16:48].reshape(-1, 3).mean(0) for d in iio.imiter(tmp_path / "c.mp4")]
    # Through BT.709 limited-range YUV and back: within 3 of 255 steps (a BT.601/709 mix-up is
    # ~20 steps off on saturated colours).
    assert np.abs(np.array(decoded) - colours).max() <= 3
    probe = subprocess.run(
        [imageio_ffmpeg.get_ffmpeg_exe(), "-hide_banner", "-i", str(tmp_path / "c.mp4")],
        capture_output=True,
        text=True,
    )
    assert "yuv420p(tv, bt709" in probe.stderr


# --- the commit step -----------------------------------------------------------------------------


def _failing(real, on_call: int, calls: list):
    """`real`, except that its `on_call`-th call fails as a full disk would."""

    def wrapper(*args, **kwargs):
        calls.append(args)
        if len(calls) == on_call:
            raise OSError(errno.ENOSPC, "No space left on device")
        return real(*args, **kwargs)

    return wrapper


def _tiny_job(out, *extra):
    from renderer.batch.jobs import Job, SceneSource
    from renderer.resources import DEFAULT_SCENE

    small = ["output.width=64", "output.height=36", "output.frames=3", "output.segment=3", *extra]
    return Job(SceneSource.from_path(DEFAULT_SCENE, small), str(out))


def _snapshot(folder):
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


@pytest.mark.slow
@pytest.mark.gl
@pytest.mark.parametrize(
    "step", ["fsync 1", "fsync 2", "fsync 3", "replace 1", "replace 2", "backup", "manifest"]
)
def test_a_failure_at_any_step_of_the_commit_keeps_the_earlier_pair_byte_identical(
    tmp_path, monkeypatch, step
):
    import os

    from renderer.batch.jobs import execute
    from renderer.errors import OutputError
    from renderer.output import commit as commit_module
    from renderer.output import manifest

    out = tmp_path / "v.mp4"
    execute(_tiny_job(out))  # the earlier good video and its manifest
    before = _snapshot(tmp_path)
    assert sorted(before) == ["v.mp4", "v.mp4.json"]
    name, _, n = step.partition(" ")
    calls: list = []
    if name == "manifest":  # the manifests' temporaries (commit.temporary_holding) fail
        opened = _failing(commit_module.open_temporary, 1, calls)  # as the disk fills up
        monkeypatch.setattr(commit_module, "open_temporary", opened)
    elif name == "backup":  # no hard link, and no room for a copy either
        monkeypatch.setattr(os, "link", _failing(os.link, 1, calls))
        monkeypatch.setattr(shutil, "copy2", _failing(shutil.copy2, 1, []))
    else:
        monkeypatch.setattr(os, name, _failing(getattr(os, name), int(n), calls))
    with pytest.raises(OutputError, match=r"cannot write .*No space left on device") as failure:
        execute(_tiny_job(out, "seed=9"))  # another scene: other bytes
    assert calls and "\n" not in str(failure.value)
    monkeypatch.undo()
    assert _snapshot(tmp_path) == before  # nothing replaced, nothing left behind
    record = manifest.read(tmp_path / "v.mp4.json")
    assert record["sha256"] == manifest.content_digest(out)


def test_a_commit_interrupted_by_a_signal_still_completes_both_renames(tmp_path, monkeypatch):
    import os
    import signal

    from renderer.output.commit import commit

    pairs = []
    for name in ("a.mp4", "a.mp4.json"):
        (tmp_path / name).write_text("old")
        (tmp_path / f".{name}.tmp").write_text("new")
        pairs.append((tmp_path / f".{name}.tmp", tmp_path / name))
    real, seen = os.replace, []

    def replace_then_signal(src, dst):
        real(src, dst)
        if not seen:
            seen.append(dst)
            os.kill(os.getpid(), signal.SIGINT)  # held until both renames are done

    monkeypatch.setattr(os, "replace", replace_then_signal)
    with pytest.raises(KeyboardInterrupt):
        commit(pairs)
    assert [p.read_text() for _, p in pairs] == ["new", "new"]


def test_stale_temporaries_of_a_killed_run_are_removed_and_others_kept(tmp_path):
    from renderer.output.commit import claim, temporary_beside

    out = tmp_path / "v.mp4"
    stale = [temporary_beside(out), temporary_beside(out, suffix=".d", folder=True),
             temporary_beside(tmp_path / "v.mp4.json")]  # fmt: skip
    other = temporary_beside(tmp_path / "w.mp4")  # another output's: not ours to remove
    (tmp_path / ".v.mp4.mine").write_text("a user's hidden file")
    with claim(out, stale=["v.mp4.json"]):
        assert not any(p.exists() for p in stale)
    assert other.exists() and (tmp_path / ".v.mp4.mine").exists()
    assert not (tmp_path / ".v.mp4.lock").exists()


def test_a_second_claim_of_one_output_is_refused_in_one_line(tmp_path):
    from renderer.errors import OutputBusy
    from renderer.output.commit import claim

    with claim(tmp_path / "v.mp4"):
        with pytest.raises(OutputBusy, match="another cappa process is writing it"):
            with claim(tmp_path / "v.mp4"):
                pass
    with claim(tmp_path / "v.mp4"):  # free again once released
        pass


# --- manifests through a schema ------------------------------------------------------------------


@pytest.mark.parametrize(
    "text",
    [
        "{}",
        "[]",
        "not json",
        '{"complete": true, "frames": "0-3"}',
        '{"complete": "yes", "frames": {"first": 0, "last": 3, "count": 4}}',
        '{"complete": true, "frames": {"first": 0, "last": 1000000000000, "count": 4}}',
        '{"complete": true, "frames": {"first": 0, "last": 3, "count": 9}}',
        '{"complete": true, "frames": {"first": 0.0, "last": 3, "count": 4}}',
        '{"complete": true, "frames": {"first": 0, "last": 3, "count": 4}, "sha256": 5}',
        "[" * 100000,
    ],
)
def test_a_malformed_manifest_is_no_manifest(tmp_path, text):
    import time

    from renderer.errors import SceneError
    from renderer.output import manifest

    path = tmp_path / "f_##.png.json"
    path.write_text(text)
    assert manifest.read(path) is None
    with pytest.raises(SceneError, match="f_##.png.json: not a valid cappa manifest"):
        manifest.read(path, strict=True)
    expected = {"cappa": "x", "scene_hash": "h", "pass": "beauty",
                "frames": {"first": 0, "last": 3, "count": 4}}  # fmt: skip
    started = time.perf_counter()
    assert (
        manifest.frames_done(
            tmp_path / "f_##.png", expected, lambda k: manifest.frame_digest(tmp_path / "x")
        )
        == {}
    )
    assert time.perf_counter() - started < 5  # never walks a range the manifest claims
    assert not manifest.is_complete_output(path, expected, tmp_path / "v.mp4")


# --- formats and where outputs go ----------------------------------------------------------------


def test_every_format_is_one_entry_that_the_rest_reads(tmp_path):
    from renderer.output.formats import FORMATS, format_of, manifest_path, resolve_output

    assert all(suffix == f.suffix for suffix, f in FORMATS.items())
    assert format_of("a/B.MP4").joinable and not format_of("x.gif").splittable
    assert format_of(resolve_output(tmp_path)).sequence
    pattern = tmp_path / "f_##.png"
    assert manifest_path(pattern, range(2, 4), 10).name == "f_##.png.2-3.json"
    assert manifest_path(tmp_path / "v.mp4", range(2, 4), 10).name == "v.mp4.json"


@pytest.mark.parametrize(
    "name,expected",
    [("cappadocia", "cappadocia"), ("../../x", "x"), ("/etc/passwd", "etc_passwd"), ("", "scene"),
     ("..", "scene"), ("a\0b", "a_b"), (".hidden", "hidden"), ("x" * 300, "x" * 100),
     ("Göreme köy", "Göreme_köy"), ("a/../../b", "a_.._.._b"), ("C:\\win\\x", "C_win_x")],
)  # fmt: skip
def test_a_scene_name_is_a_file_name_inside_the_output_folder(tmp_path, name, expected):
    from renderer.output.formats import default_output, safe_name

    assert safe_name(name) == expected
    out = default_output(name, tmp_path / "out")
    assert out.parent == tmp_path / "out" and out.name == expected + ".mp4"


def test_outputs_that_are_one_file_where_case_does_not_count_are_refused(tmp_path):
    from renderer.output.formats import check_distinct, check_not_inputs, inside, template_folder

    with pytest.raises(SceneError, match="differ only in case"):
        check_distinct([("a", tmp_path / "Foo.mp4"), ("b", tmp_path / "foo.mp4")])
    with pytest.raises(SceneError, match="would both write"):
        check_distinct([("a", tmp_path / "x" / ".." / "v.mp4"), ("b", tmp_path / "v.mp4")])
    check_distinct([("a", tmp_path / "a.mp4"), ("b", tmp_path / "b.mp4")])
    assert template_folder("out/{seed}/v.mp4") == "out" and template_folder("{{x}}/{a}") == "{{x}}"
    with pytest.raises(SceneError, match="outside out"):
        inside("out/../v.mp4", "out", "a value")
    scene = tmp_path / "s.mp4"
    with pytest.raises(SceneError, match="would overwrite the input"):
        check_not_inputs(scene, tmp_path / "s.mp4.json", [scene])
    with pytest.raises(SceneError, match="would overwrite the input"):
        check_not_inputs(tmp_path / "v.mp4", tmp_path / "v.mp4.json", [tmp_path / "v.mp4.json"])
    with pytest.raises(SceneError, match="would overwrite the input"):
        check_not_inputs(
            tmp_path / "t_###.png", tmp_path / "t_###.png.json", [tmp_path / "t_007.png"]
        )


def test_a_gif_plays_at_the_clips_rate_on_average_in_hundredths_of_a_second(tmp_path):
    """A 30 fps GIF played at 33 fps (3/100 s delays): its delays step 3, 4, 3 and so on, the
    frames shown at round(100 k / fps) hundredths, whichever ffmpeg wrote them."""
    from PIL import Image

    from renderer.output.gif_timing import delays, set_delays

    assert delays(6, 30) == [3, 4, 3, 3, 4, 3]
    for fps in (30, 24, 29.97, 7, 12.5, 60):
        steps = delays(300, fps)
        for k in range(1, 301):  # after any frame, within half a hundredth of the clip
            assert abs(sum(steps[:k]) - 100 * k / fps) <= 0.5 + 1e-9, (fps, k)
    assert delays(4, 240) == [1, 1, 1, 1]  # never 0 ('as fast as you can')
    gif = tmp_path / "old.gif"  # as an ffmpeg that writes one delay for all frames would
    frames = [Image.new("RGB", (8, 8), (25 * i, 200 - 20 * i, 9 * i)) for i in range(9)]
    frames[0].save(gif, save_all=True, append_images=frames[1:], duration=30, loop=0)
    with Image.open(gif) as image:
        assert image.n_frames == 9 and image.info["duration"] == 30
    set_delays(gif, 30)
    with Image.open(gif) as image:
        shown = []
        for k in range(image.n_frames):
            image.seek(k)
            shown.append(image.info["duration"])
    assert shown == [30, 40, 30, 30, 40, 30, 30, 40, 30]
    assert sum(shown) == 300  # 9 frames at 30 fps: 0.3 s


@pytest.mark.cli
def test_a_rendered_gif_has_the_delays_of_its_frame_rate(tmp_path):
    from PIL import Image

    out = tmp_path / "v.gif"
    done = cappa("render", DEFAULT_SCENE, *SMALL, "--frames", 6, "--fps", 24, "-o", out)
    assert done.returncode == 0, done.stderr
    with Image.open(out) as image:
        shown = []
        for k in range(image.n_frames):
            image.seek(k)
            shown.append(image.info["duration"])
    assert shown == [40, 40, 50, 40, 40, 40]
    fast = cappa("render", DEFAULT_SCENE, *SMALL, "--frames", 2, "--fps", 60, "-o", out)
    assert fast.returncode == 0 and "browsers play those under 2/100 s" in fast.stderr
