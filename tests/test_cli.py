"""The command line end to end, in subprocesses, as a user runs it."""

from __future__ import annotations

import json
import signal
import subprocess
import time
from pathlib import Path

import imageio.v3 as iio

from renderer.resources import DEFAULT_SCENE
from tests.conftest import SMALL, cappa, long_cappa


def test_render_mp4_decodes_with_the_right_frames(tmp_path):
    out = tmp_path / "v.mp4"
    result = cappa("render", DEFAULT_SCENE, *SMALL, "--frames", 6, "--fps", 12, "-o", out, "--json")
    assert result.returncode == 0, result.stderr
    summary = json.loads(result.stdout)
    assert summary["frames"] == 6 and summary["output"] == str(out)
    frames = list(iio.imiter(out))
    assert len(frames) == 6 and frames[0].shape == (54, 96, 3)
    assert abs(iio.immeta(out)["fps"] - 12) < 0.01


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


def test_flags_win_over_overrides_of_the_same_key():
    result = cappa("validate", DEFAULT_SCENE, "seed=3", "--seed", "9", "balloons.count=12")
    assert result.returncode == 0 and "seed 9" in result.stdout and "12 balloons" in result.stdout


def test_bad_scene_exits_2_with_the_line_and_no_output(tmp_path):
    scene = tmp_path / "bad.yaml"
    scene.write_text("seed: 1\nballoons:\n  count: many\n")
    out = tmp_path / "v.mp4"
    result = cappa("render", scene, "-o", out)
    assert result.returncode == 2
    assert "bad.yaml:3" in result.stderr and "balloons.count" in result.stderr
    assert "'many'" in result.stderr and "Traceback" not in result.stderr
    assert not out.exists() and sorted(p.name for p in tmp_path.iterdir()) == ["bad.yaml"]


def test_missing_scene_and_bad_flags_exit_2():
    assert cappa("validate", "nowhere.yaml").returncode == 2
    assert cappa("render", DEFAULT_SCENE, "--frame-range", "9-2").returncode == 2
    result = cappa("render", DEFAULT_SCENE, "--size", "97x54", "-o", "x.mp4")
    assert result.returncode == 2 and "even" in result.stderr


def long_render(out: Path, started) -> subprocess.Popen:
    """A render far longer than the test, returned once `started()` says frames are flowing."""
    args = ["render", DEFAULT_SCENE, "--size", "320x180", "--frames", 2000, "-o", out]
    return long_cappa(*args, started=started)


def test_interrupt_leaves_no_partial_file_and_keeps_the_old_one(tmp_path):
    out = tmp_path / "v.mp4"
    out.write_bytes(b"earlier good video")
    process = long_render(out, lambda: any("partial" in p.name for p in tmp_path.rglob("*")))
    time.sleep(1.5)  # frames are flowing into ffmpeg now
    process.send_signal(signal.SIGINT)
    _, stderr = process.communicate(timeout=60)
    assert process.returncode == 130, stderr
    assert "Traceback" not in stderr
    assert out.read_bytes() == b"earlier good video"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["v.mp4"]


def test_sigterm_is_an_interrupt_too(tmp_path):
    out = tmp_path / "f" / "frame_####.png"
    process = long_render(out, lambda: out.parent.exists() and any(out.parent.iterdir()))
    process.send_signal(signal.SIGTERM)
    process.communicate(timeout=60)
    assert process.returncode == 130
    names = [p.name for p in out.parent.iterdir()]
    assert names and not [n for n in names if "partial" in n]  # whole frames only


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
