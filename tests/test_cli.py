"""The command line end to end, in subprocesses, as a user runs it."""

from __future__ import annotations

import io
import json
import re
import signal
import subprocess
from pathlib import Path

import imageio.v3 as iio
import pytest

from cli.progress import Progress
from renderer.resources import DEFAULT_SCENE
from tests.conftest import SMALL, cappa, encoding, long_cappa


@pytest.mark.cli
def test_render_mp4_decodes_with_the_right_frames(tmp_path):
    out = tmp_path / "v.mp4"
    result = cappa("render", DEFAULT_SCENE, *SMALL, "--frames", 6, "--fps", 12, "-o", out, "--json")
    assert result.returncode == 0, result.stderr
    summary = json.loads(result.stdout)
    assert summary["frames"] == 6 and summary["output"] == str(out)
    frames = list(iio.imiter(out))
    assert len(frames) == 6 and frames[0].shape == (54, 96, 3)
    assert abs(iio.immeta(out)["fps"] - 12) < 0.01


@pytest.mark.cli
def test_render_png_sequence_and_frame_range_match_the_full_run(tmp_path):
    full = cappa("render", DEFAULT_SCENE, *SMALL, "--frames", 5, "-o", tmp_path / "a" / "f_###.png")
    assert full.returncode == 0, full.stderr
    assert sorted(p.name for p in (tmp_path / "a").iterdir()) == [
        "f_###.png.json",  # the manifest
        *(f"f_{i:03d}.png" for i in range(5)),
    ]
    part = cappa(
        "render",
        DEFAULT_SCENE,
        *SMALL,
        "--frames",
        5,
        "--frame-range",
        "3-4",
        "-o",
        tmp_path / "b" / "f_###.png",
    )
    assert part.returncode == 0, part.stderr
    assert sorted(p.name for p in (tmp_path / "b").iterdir()) == [
        "f_###.png.3-4.json",  # a part's manifest, named by its frames
        "f_003.png",
        "f_004.png",
    ]
    for name in ("f_003.png", "f_004.png"):
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes()


@pytest.mark.cli
def test_flags_win_over_overrides_of_the_same_key():
    result = cappa("validate", DEFAULT_SCENE, "seed=3", "--seed", "9", "balloons.count=12")
    assert result.returncode == 0 and "seed 9" in result.stdout and "12 balloons" in result.stdout


@pytest.mark.cli
def test_bad_scene_exits_2_with_the_line_and_no_output(tmp_path):
    scene = tmp_path / "bad.yaml"
    scene.write_text("seed: 1\nballoons:\n  count: many\n")
    out = tmp_path / "v.mp4"
    result = cappa("render", scene, *SMALL, "--frames", 2, "-o", out)
    assert result.returncode == 2
    assert "bad.yaml:3" in result.stderr and "balloons.count" in result.stderr
    assert "'many'" in result.stderr and "Traceback" not in result.stderr
    assert not out.exists() and sorted(p.name for p in tmp_path.iterdir()) == ["bad.yaml"]


@pytest.mark.cli
def test_missing_scene_and_bad_flags_exit_2(tmp_path):
    # Bounded and in a scratch folder: were a refusal to regress, a few tiny frames land there.
    few = [*SMALL, "--frames", 3]
    assert cappa("validate", "nowhere.yaml", cwd=tmp_path).returncode == 2
    assert (
        cappa("render", DEFAULT_SCENE, *few, "--frame-range", "2-1", cwd=tmp_path).returncode == 2
    )
    result = cappa("render", DEFAULT_SCENE, *few, "--size", "97x54", "-o", "x.mp4", cwd=tmp_path)
    assert result.returncode == 2 and "even" in result.stderr
    assert list(tmp_path.iterdir()) == []  # refused before anything was written


def long_render(out: Path, started) -> subprocess.Popen:
    """A render far longer than the test, returned once `started()` says frames are flowing."""
    args = ["render", DEFAULT_SCENE, "--size", "320x180", "--frames", 2000, "-o", out]
    return long_cappa(*args, started=started)


@pytest.mark.cli
def test_interrupt_leaves_no_partial_file_and_keeps_the_old_one(tmp_path):
    out = tmp_path / "v.mp4"
    out.write_bytes(b"earlier good video")
    process = long_render(out, lambda: encoding(tmp_path))
    process.send_signal(signal.SIGINT)
    _, stderr = process.communicate(timeout=60)
    assert process.returncode == 130, stderr
    assert "Traceback" not in stderr
    assert out.read_bytes() == b"earlier good video"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["v.mp4"]


@pytest.mark.cli
def test_sigterm_is_an_interrupt_too(tmp_path):
    out = tmp_path / "f" / "frame_####.png"
    process = long_render(out, lambda: out.parent.exists() and any(out.parent.glob("f*.png")))
    process.send_signal(signal.SIGTERM)
    process.communicate(timeout=60)
    assert process.returncode == 130
    names = [p.name for p in out.parent.iterdir()]
    assert names and not [n for n in names if "partial" in n]  # whole frames only


@pytest.mark.cli
def test_still_state_info_and_schema(tmp_path):
    png = tmp_path / "s.png"
    result = cappa("still", DEFAULT_SCENE, *SMALL, "--frame", 3, "-o", png)
    assert result.returncode == 0, result.stderr
    assert iio.imread(png).shape == (54, 96, 3)
    state = json.loads(cappa("state", DEFAULT_SCENE, "--frame", 3).stdout)
    assert state["frame"] == 3 and abs(state["time"] - 0.1) < 1e-9
    motions = {b["motion"] for b in state["balloons"]}
    assert motions == {"circle", "waypoints", "physics"}
    for balloon in state["balloons"]:
        assert {"index", "position", "envelope_texture", "light"} <= balloon.keys()
        if balloon["motion"] == "circle":
            assert {"center", "radius", "omega"} <= balloon["circle"].keys()
    assert {"position", "target", "fov"} <= state["camera"].keys()
    assert {"direction", "color", "position"} <= state["sun"].keys()
    info = json.loads(cappa("info", "--json").stdout)
    assert "renderer" in info["gl"] and "libx264" in info["ffmpeg"]["video_encoders"]
    schema = json.loads(cappa("schema").stdout)
    assert "balloons" in schema["properties"]


@pytest.mark.cli
def test_help_is_h_too_and_shows_the_defaults():
    assert cappa("-h").returncode == 0
    result = cappa("render", "-h")
    assert result.returncode == 0, result.stderr
    text = " ".join(result.stdout.split())  # click wraps help text
    assert "[default: output.crf, 20]" in text and "[default: output.preset, veryfast]" in text
    assert "--jobs N|auto" in text and "[default: auto]" in text
    assert "[default: beauty]" in text
    from renderer.output.formats import FORMATS

    assert all(f"####{f.suffix}" in text or f"out{f.suffix}" in text for f in FORMATS.values())
    passes = "beauty, the picture; sun-only, the sun's light alone"
    assert passes in text  # the pass list's own words


@pytest.mark.cli
def test_jobs_takes_a_count_or_auto(tmp_path):
    auto = cappa("render", DEFAULT_SCENE, *SMALL, "--frames", 1, "--jobs", "auto", "-o", tmp_path)
    assert auto.returncode == 0, auto.stderr
    written = sorted(tmp_path.iterdir())
    for bad in ("0", "many", "-1"):
        result = cappa("render", DEFAULT_SCENE, *SMALL, "--frames", 1, "--jobs", bad, cwd=tmp_path)
        assert result.returncode == 2 and "'auto'" in result.stderr, bad
    assert sorted(tmp_path.iterdir()) == written  # the refused ones wrote nothing


def test_frame_range_takes_one_frame_an_open_end_or_both_ends():
    from cli.options import parse_frame_range
    from renderer.errors import SceneError

    assert parse_frame_range("7", 10) == (7, 7)
    assert parse_frame_range("3-", 10) == (3, 9)
    assert parse_frame_range(" 2 - 4 ", 10) == (2, 4)
    assert parse_frame_range(None, 10) is None
    for bad in ("4-2", "10", "10-", "-3", "1-2-3", "x", ""):
        with pytest.raises(SceneError, match="--frame-range"):
            parse_frame_range(bad, 10)


@pytest.mark.cli
def test_state_and_still_default_to_frame_0_at_the_scenes_start(tmp_path):
    state = json.loads(cappa("state", DEFAULT_SCENE, "output.start=2.5").stdout)
    assert state["frame"] == 0 and state["time"] == 2.5
    both = cappa("state", DEFAULT_SCENE, "--time", 1, "--frame", 1)
    assert both.returncode == 2 and "not both" in both.stderr
    result = cappa("still", DEFAULT_SCENE, *SMALL, "-o", tmp_path / "s.png")
    assert result.returncode == 0 and "t=0s" in result.stdout


@pytest.mark.cli
def test_info_fails_in_one_line_for_a_device_that_is_not_there():
    result = cappa("info", "--device", 99)
    assert result.returncode == 1 and result.stdout == ""
    assert len(result.stderr.strip().splitlines()) == 1 and "device" in result.stderr
    as_json = cappa("info", "--json", "--device", 99)
    assert as_json.returncode == 1 and "error" in json.loads(as_json.stdout)["gl"]


@pytest.mark.cli
def test_info_lists_encoders_by_name_without_the_legend():
    from cli.main import video_encoders

    listing = (
        "Encoders:\n V..... = Video\n A..... = Audio\n ------\n"
        " V....D libx264              libx264 H.264\n A....D aac                  AAC\n"
        " V....D gif                  GIF (Graphics Interchange Format)\n"
    )
    assert video_encoders(listing) == ["libx264", "gif"]
    encoders = json.loads(cappa("info", "--json").stdout)["ffmpeg"]["video_encoders"]
    assert "libx264" in encoders and all(re.fullmatch(r"[\w-]+", e) for e in encoders)


@pytest.mark.cli
def test_bundled_scenes_are_found_by_name_from_any_folder(tmp_path):
    listed = cappa("scenes", cwd=tmp_path)
    assert listed.returncode == 0 and listed.stdout.split()[0] == "cappadocia"
    result = cappa("validate", "cappadocia", "balloons.count=3", cwd=tmp_path)
    assert result.returncode == 0 and "3 balloons" in result.stdout, result.stderr
    (tmp_path / "cappadocia").mkdir()  # a path that exists wins over a bundled name
    assert cappa("validate", "cappadocia", cwd=tmp_path).returncode == 2
    missing = cappa("validate", "nowhere", cwd=tmp_path)
    assert missing.returncode == 2 and "bundled: cappadocia" in missing.stderr


@pytest.mark.cli
def test_config_prints_a_scene_file_that_loads_to_the_same_scene(tmp_path):
    from renderer.batch.jobs import SceneSource
    from renderer.output.manifest import scene_hash

    result = cappa("config", "cappadocia", "balloons.count=3", "--seed", 11, cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    resolved = tmp_path / "resolved.yaml"
    resolved.write_text(result.stdout)
    expected = SceneSource.from_path(DEFAULT_SCENE, ["balloons.count=3", "seed=11"]).load()
    again = SceneSource.from_path(resolved).load()
    assert again.balloons.count == 3 and again.seed == 11
    assert scene_hash(again) == scene_hash(expected)


@pytest.mark.cli
def test_settings_that_would_be_ignored_are_warned_about(tmp_path):
    result = cappa(
        "render", DEFAULT_SCENE, *SMALL, "--frames", 2, "--crf", 30, "--preset", "slow",
        "--scheduler", "tcp://nowhere:8786", "-o", tmp_path / "f" / "f_#.png", "--quiet",
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    warnings = [line for line in result.stderr.splitlines() if "warning" in line]
    assert len(warnings) == 3 and "--crf 30" in warnings[0] and "--preset slow" in warnings[1]
    assert "--executor dask" in warnings[2]


class Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_ci_false_is_a_person_at_a_terminal(monkeypatch):
    for value, bar in (("true", False), ("1", False), ("false", True), ("0", True), ("", True)):
        monkeypatch.setenv("CI", value)
        assert Progress(10, stream=Terminal()).bar is bar, value
    monkeypatch.delenv("CI")
    assert Progress(10, stream=Terminal()).bar and not Progress(10, stream=io.StringIO()).bar


def test_progress_says_nothing_false_before_the_first_frame_and_ends_once(monkeypatch):
    monkeypatch.delenv("CI", raising=False)
    log = io.StringIO()
    progress = Progress(4, stream=log, every_s=0)
    progress(0)  # workers still starting: no speed, no ETA
    progress(1)
    progress(3)
    for _ in range(3):  # an executor polls on while its workers finish
        progress(4)
    lines = log.getvalue().splitlines()
    assert lines[0] == "frame 0/4  starting…"
    assert lines[1] == "frame 1/4"  # one measurement: nothing to say about speed yet
    assert re.fullmatch(r"frame 3/4  [\d.]+ fps  ETA \d+s", lines[2])
    assert re.fullmatch(r"frame 4/4  [\d.]+ fps", lines[3]) and len(lines) == 4


def test_a_note_keeps_the_bar_on_its_own_line(monkeypatch):
    monkeypatch.delenv("CI", raising=False)
    screen = Terminal()
    progress = Progress(2, stream=screen)
    progress(1)
    half = progress.shown
    progress.note("[1/2] ok: seed=1")
    progress(2)
    # the bar is wiped, the note gets a line, the bar is drawn again below it, then finishes
    assert screen.getvalue().startswith(f"\r{half}\r\x1b[K[1/2] ok: seed=1\n{half}\r[###")
    assert screen.getvalue().endswith("2/2 " + progress.shown.split("2/2 ")[1] + "\n")


@pytest.mark.cli
def test_msaa_beyond_the_gl_is_warned_about_and_the_manifest_records_what_was_used(ctx, tmp_path):
    result = cappa("render", DEFAULT_SCENE, "--size", "96x54", "--frames", 1, "output.samples=8",
                   "-o", tmp_path, "--quiet")  # fmt: skip
    assert result.returncode == 0, result.stderr
    record = json.loads((tmp_path / "frame_####.png.json").read_text())
    used = min(8, ctx.max_samples)
    assert record["scene"]["output"]["samples"] == 8 and record["used"]["samples"] == used
    assert ("output.samples=8: the GL allows at most" in result.stderr) == (used < 8)


@pytest.mark.cli
def test_variants_show_frame_progress_over_all_variants(tmp_path):
    result = cappa("variants", DEFAULT_SCENE, *SMALL, "--frames", 2, "--matrix", "seed=1,2",
                   "-o", tmp_path / "s{seed}" / "f_#.png")  # fmt: skip
    assert result.returncode == 0, result.stderr
    assert re.search(r"^frame 4/4  [\d.]+ fps$", result.stderr, re.M), result.stderr


@pytest.mark.cli
def test_imageio_ffmpeg_exe_picks_the_ffmpeg_that_encodes(tmp_path):
    import imageio_ffmpeg

    calls = tmp_path / "calls"
    ffmpeg = tmp_path / "my-ffmpeg"
    ffmpeg.write_text(
        f'#!/bin/sh\necho "$@" >> {calls}\nexec {imageio_ffmpeg.get_ffmpeg_exe()} "$@"\n'
    )
    ffmpeg.chmod(0o755)
    env = {"IMAGEIO_FFMPEG_EXE": str(ffmpeg)}
    info = json.loads(cappa("info", "--json", env=env).stdout)
    assert info["ffmpeg"]["path"] == str(ffmpeg)
    out = tmp_path / "v.mp4"
    result = cappa("render", DEFAULT_SCENE, *SMALL, "--frames", 2, "-o", out, "--jobs", 1, env=env)
    assert result.returncode == 0, result.stderr
    assert out.stat().st_size > 0 and "libx264" in calls.read_text()


@pytest.mark.cli
@pytest.mark.parametrize(
    "args, says",
    [
        (["render", DEFAULT_SCENE, "-o", ""], "'-o' / '--output': an empty path"),
        (["still", DEFAULT_SCENE, "-o", " "], "'-o' / '--output': an empty path"),
        (["variants", DEFAULT_SCENE, "--matrix", "seed=1,2", "-o", ""], "an empty path"),
        (["render", DEFAULT_SCENE, "-o", "out/a.mp4/"], "a '/' at the end names a folder"),  # a.mp4
        (["still", DEFAULT_SCENE, "-o", "s.PNG/"], "a '/' at the end names a folder"),
        (["render", DEFAULT_SCENE, "--jobs", "0"], "Invalid value for '--jobs'"),
        (["render", DEFAULT_SCENE, "--pass", "bogus"], "Invalid value for '--pass'"),
        (["render"], "Missing argument 'SCENE'"),
        (["bogus"], "No such command 'bogus'"),
    ],
)
def test_a_usage_error_is_one_line_and_exit_2(args, says):
    """Not click's four lines; and an empty -o is refused rather than taken as the default."""
    result = cappa(*args)
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("cappa: error: ") and says in lines[0], lines
    assert "--help" in lines[0]


def test_ffmpeg_exit_status_says_the_errno_it_carries():
    from renderer.output.ffmpeg import reason

    assert reason("", 228) == "ffmpeg exit status 228: No space left on device"  # -ENOSPC
    assert reason("", 254) == "ffmpeg exit status 254: No such file or directory"
    assert reason("", 1) == "ffmpeg exit status 1"
    said = "av_interleaved_write_frame(): No space left on device"
    assert reason(said, 228) == said  # its own words first
