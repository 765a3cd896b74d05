"""Batch work: shards, lossless joins, manifests and resume, variants, contact sheets, Dask."""

from __future__ import annotations

import hashlib
import json
import os
import re
import shlex
import shutil
import signal
from pathlib import Path

import imageio.v3 as iio
import numpy as np
import pytest
from PIL import Image

from renderer.batch import jobs
from renderer.batch.jobs import Job, Result, SceneSource, select_frames
from renderer.batch.plan import auto_jobs, plan_render, run_chunks
from renderer.batch.variants import parse_axis, plan
from renderer.errors import CappaError, EncoderError, SceneError
from renderer.output import manifest
from renderer.output.concat import count_frames
from renderer.output.contact_sheet import CELL_MIN_WIDTH
from renderer.resources import DEFAULT_SCENE
from tests.conftest import (
    SMALL,
    cappa,
    encoding,
    frames_held_while,
    frames_paced,
    long_cappa,
    tiny,
)

SEGMENTS = [*SMALL, "output.segment=3"]  # MP4 segments of 3 frames: tiny clips split in several


def decoded(path) -> np.ndarray:
    return np.stack(list(iio.imiter(path)))


def sha256(path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


# --- pure planning -------------------------------------------------------------------------------


@pytest.mark.parametrize("total,n", [(10, 3), (7, 7), (300, 4), (5, 1)])
def test_shards_are_contiguous_cover_every_frame_once_and_are_balanced(total, n):
    chunks = [select_frames(total, None, (i, n)) for i in range(1, n + 1)]
    assert [k for c in chunks for k in c] == list(range(total))
    assert max(map(len, chunks)) - min(map(len, chunks)) <= 1


@pytest.mark.parametrize(
    "total,n", [(90, 3), (90, 4), (20, 2), (300, 4), (24, 8), (25, 8), (31, 8), (479, 8), (600, 8)]
)
def test_mp4_shards_work_for_any_ci_matrix_up_to_8_and_are_as_even_as_segments_allow(total, n):
    """The segment follows the clip's length, never the split: 3 shards of 90 frames, 2 of 20
    and 4 of 90 were refused ("only 2 segments of 60 frames"), 300 in 4 was 60/60/60/120."""
    from renderer.scene.model import Output

    align = Output(frames=total).segment_frames
    shards = [select_frames(total, None, (i, n), align) for i in range(1, n + 1)]
    assert [k for s in shards for k in s] == list(range(total))
    assert max(map(len, shards)) - min(map(len, shards)) <= align + 2  # (+ a short last one)
    assert all(s.start % align == 0 for s in shards)  # on the clip's own segment bounds
    if total == 300:
        assert [len(s) for s in shards] == [74, 74, 74, 78]


@pytest.mark.cli
def test_a_split_the_segments_cannot_make_names_the_segment_that_would(tmp_path):
    common = [DEFAULT_SCENE, *SMALL, "-o", tmp_path / "v.mp4"]
    result = cappa("render", *common, "--frames", 300, "--shard", "10/10")
    assert result.returncode == 2 and len(result.stderr.splitlines()) == 1, result.stderr
    assert "300 frames make only 9 MP4 segments of 37 frames" in result.stderr
    assert "output.segment=30 would allow 10 shards" in result.stderr
    fits = cappa("render", *common, "--frames", 300, "output.segment=30", "--shard", "10/10")
    assert fits.returncode == 0, fits.stderr
    short = cappa("render", *common, "--frames", 10, "--shard", "4/4")
    assert "no segment of 3 frames or more allows 4 shards" in short.stderr, short.stderr
    assert not (tmp_path / "v.part4of4.mp4").exists()


def test_a_shard_splits_the_frame_range_when_one_is_given():
    assert list(select_frames(10, (2, 8), (2, 2))) == [5, 6, 7, 8]


def test_bad_shards_are_refused():
    for shard in [(0, 2), (3, 2), (1, 20)]:
        with pytest.raises(SceneError, match="--shard"):
            select_frames(10, None, shard)


def test_matrix_axes_split_on_top_level_commas_only():
    assert parse_axis("seed=1,2, 3").values == ("1", "2", "3")
    assert parse_axis("sun.color=[1,0.5,0],[1,1,1]").values == ("[1,0.5,0]", "[1,1,1]")
    for bad in ["seed", "seed=", "seed=1,,2", "seed=1,1"]:
        with pytest.raises(SceneError, match="--matrix"):
            parse_axis(bad)


def test_plan_names_outputs_from_the_template_and_validates_every_variant():
    source = SceneSource.from_path(DEFAULT_SCENE)
    axes = [parse_axis("seed=1,2"), parse_axis("balloons.count=3,20")]
    planned = plan(source, axes, "out/s{seed:03d}-n{balloons.count}-{output.width}-{index}.mp4")
    assert [v.output for v in planned] == [
        "out/s001-n3-1280-1.mp4",
        "out/s001-n20-1280-2.mp4",
        "out/s002-n3-1280-3.mp4",
        "out/s002-n20-1280-4.mp4",
    ]
    assert planned[3].source.load().balloons.count == 20 and planned[3].source.load().seed == 2
    with pytest.raises(SceneError, match=r"out/a.mp4; put \{seed\}, \{balloons.count\} in"):
        plan(source, axes, "out/a.mp4")
    with pytest.raises(SceneError, match="'{colour}' is neither"):
        plan(source, axes, "out/{colour}.mp4")
    with pytest.raises(SceneError, match=r"variant 2 \(seed=-5\).*seed"):
        plan(source, [parse_axis("seed=1,-5")], "out/{seed}.mp4")


def test_scene_hash_follows_what_is_drawn():
    a, b = tiny(), tiny()
    assert manifest.scene_hash(a) == manifest.scene_hash(b)
    assert manifest.scene_hash(tiny("seed=2")) != manifest.scene_hash(a)
    assert manifest.scene_hash(tiny("name=other")) == manifest.scene_hash(a)  # names draw nothing


# --- shards and joins ----------------------------------------------------------------------------


@pytest.mark.cli
def test_frame_range_shard_and_full_run_give_byte_identical_pngs(tmp_path):
    common = [DEFAULT_SCENE, *SMALL, "--frames", 8]
    runs = {
        "full": [],
        "range": ["--frame-range", "4-7"],
        "shard": ["--shard", "2/2"],
        "env": ["--shard-index-env", "JOB_COMPLETION_INDEX", "--shard-count", 2],
    }
    for name, extra in runs.items():
        result = cappa(
            "render", *common, *extra, "-o", tmp_path / name / "f_##.png",
            env={"JOB_COMPLETION_INDEX": "1"},
        )  # fmt: skip
        assert result.returncode == 0, result.stderr
    for name in ("range", "shard", "env"):
        pngs = sorted(p.name for p in (tmp_path / name).glob("*.png"))
        assert pngs == ["f_04.png", "f_05.png", "f_06.png", "f_07.png"]
        for png in pngs:
            assert (tmp_path / name / png).read_bytes() == (tmp_path / "full" / png).read_bytes()


@pytest.mark.cli
def test_two_mp4_shards_joined_by_concat_equal_the_full_run(tmp_path):
    common = [DEFAULT_SCENE, *SEGMENTS, "--frames", 7]
    assert cappa("render", *common, "-o", tmp_path / "full.mp4").returncode == 0
    for i in (1, 2):
        result = cappa("render", *common, "--shard", f"{i}/2", "-o", tmp_path / "v.mp4")
        assert result.returncode == 0, result.stderr
    parts = [tmp_path / "v.part1of2.mp4", tmp_path / "v.part2of2.mp4"]
    assert [len(decoded(p)) for p in parts] == [3, 4]
    assert [count_frames(p) for p in parts] == [3, 4]  # counted without decoding
    (tmp_path / "junk.mp4").write_bytes(b"not a video")
    with pytest.raises(EncoderError, match="junk.mp4"):
        count_frames(tmp_path / "junk.mp4")
    joined = cappa("concat", *parts, "-o", tmp_path / "joined.mp4")
    assert joined.returncode == 0, joined.stderr
    assert decoded(tmp_path / "joined.mp4").shape == (7, 54, 96, 3)
    assert sha256(tmp_path / "joined.mp4") == sha256(tmp_path / "full.mp4")  # the same bytes
    record = json.loads((tmp_path / "joined.mp4.json").read_text())
    assert record["frames"] == {"first": 0, "last": 6, "count": 7} and record["complete"]
    assert "warning" not in joined.stderr
    again = cappa("concat", *parts, "-o", tmp_path / "joined.mp4")  # the same frames: no word
    assert again.returncode == 0 and "warning" not in again.stderr, again.stderr
    whole = (sha256(tmp_path / "joined.mp4"), (tmp_path / "joined.mp4.json").read_bytes())
    some = cappa("concat", parts[0], "-o", tmp_path / "joined.mp4")  # a shard left out: refused
    assert some.returncode == 2 and len(some.stderr.splitlines()) == 1, some.stderr
    assert "frames 3-6 of the clip's frames 0-6 are missing" in some.stderr
    assert whole == (sha256(tmp_path / "joined.mp4"), (tmp_path / "joined.mp4.json").read_bytes())
    some = cappa("concat", parts[0], "--excerpt", "-o", tmp_path / "joined.mp4")  # as asked
    assert some.returncode == 0, some.stderr
    assert "joined.mp4: replacing its frames 0-6 with the join's frames 0-2" in some.stderr
    assert "frames 0-2: an excerpt" in some.stdout
    record = json.loads((tmp_path / "joined.mp4.json").read_text())
    assert record["excerpt"] and record["done"] and not record["complete"]
    (tmp_path / "joined.mp4").unlink()
    assert cappa("concat", parts[0], "--excerpt", "-o", tmp_path / "joined.mp4").returncode == 0
    later = cappa("concat", parts[1], "--excerpt", "-o", tmp_path / "joined.mp4")
    assert "replacing its frames 0-2 with the join's frames 3-6" not in later.stderr  # no whole
    for part in parts:  # a shard's manifest is done, never complete: it is not the clip
        shard = json.loads(manifest.manifest_path(part).read_text())
        assert shard["done"] and shard["excerpt"] and not shard["complete"], shard

    wrong_order = cappa("concat", parts[1], parts[0], "-o", tmp_path / "x.mp4")
    assert wrong_order.returncode == 2 and "frame order" in wrong_order.stderr
    other = tmp_path / "other.mp4"
    assert (
        cappa("render", DEFAULT_SCENE, "--size", "64x36", "--frames", 2, "-o", other).returncode
        == 0
    )
    mismatch = cappa("concat", parts[0], other, "-o", tmp_path / "y.mp4")
    assert mismatch.returncode == 2 and "size" in mismatch.stderr
    assert not (tmp_path / "x.mp4").exists() and not (tmp_path / "y.mp4").exists()


@pytest.mark.cli
def test_a_join_is_the_whole_clip_or_refused_naming_the_missing_frames(tmp_path):
    """One missed artifact download must not become a short video with exit 0."""
    common = [DEFAULT_SCENE, *SEGMENTS, "--frames", 9]
    for i in (1, 2, 3):
        result = cappa("render", *common, "--shard", f"{i}/3", "-o", tmp_path / "v.mp4")
        assert result.returncode == 0, result.stderr
    p1, p2, p3 = (tmp_path / f"v.part{i}of3.mp4" for i in (1, 2, 3))
    out = tmp_path / "joined.mp4"
    assert cappa("concat", p1, p2, p3, "-o", out).returncode == 0
    before = (sha256(out), manifest.manifest_path(out).read_bytes())

    def refused(*parts, says):
        result = cappa("concat", *parts, "-o", out)
        assert result.returncode == 2, result.stderr
        assert says in result.stderr and len(result.stderr.splitlines()) == 1, result.stderr
        assert "Traceback" not in result.stderr
        assert (sha256(out), manifest.manifest_path(out).read_bytes()) == before  # untouched

    refused(p2, p3, says="frames 0-2 of the clip's frames 0-8 are missing")
    refused(p1, p2, says="frames 6-8 of the clip's frames 0-8 are missing")
    refused(p1, p3, says="frames 3-5 of the clip are missing: no part between")
    refused(p2, says="frames 0-2 and frames 6-8 of the clip's frames 0-8 are missing")
    other = tmp_path / "o.mp4"  # the same settings, another clip: 12 frames
    assert cappa("render", DEFAULT_SCENE, *SEGMENTS, "--frames", 12, "--shard", "2/4", "-o",
                 other).returncode == 0  # fmt: skip
    refused(p1, tmp_path / "o.part2of4.mp4", says="scene (output.frames 12 vs 9)")
    seed = cappa("render", DEFAULT_SCENE, *SEGMENTS, "--frames", 9, "--seed", 3, "--shard", "2/3",
                 "-o", tmp_path / "s.mp4")  # fmt: skip
    assert seed.returncode == 0, seed.stderr
    refused(p1, tmp_path / "s.part2of3.mp4", p3, says="scene (seed 3 vs 7)")
    bare = tmp_path / "bare.mp4"
    shutil.copy(p3, bare)  # a part without its manifest: which frames it holds is unknown
    refused(p1, p2, bare, says="bare.mp4: no manifest")
    excerpt = cappa("concat", p1, p2, bare, "--excerpt", "-o", tmp_path / "e.mp4")
    assert excerpt.returncode == 0, excerpt.stderr
    record = json.loads((tmp_path / "e.mp4.json").read_text())
    assert record["excerpt"] and not record["complete"]


@pytest.mark.cli
def test_chunked_render_in_two_processes_equals_the_single_process_run(tmp_path):
    common = [DEFAULT_SCENE, *SEGMENTS, "--frames", 6]
    assert cappa("render", *common, "-o", tmp_path / "one.mp4").returncode == 0
    result = cappa("render", *common, "--jobs", 2, "-o", tmp_path / "two.mp4", "--json")
    assert result.returncode == 0, result.stderr
    assert json.loads(result.stdout)["chunks"] == 2
    timings = json.loads((tmp_path / "two.mp4.json").read_text())["timings"]
    assert timings["wall_s"] <= json.loads(result.stdout)["wall_s"]  # the run's, not the parts' sum
    assert len(timings["parts"]) == 2 and timings["parts_wall_s"] > 0
    assert sha256(tmp_path / "two.mp4") == sha256(tmp_path / "one.mp4")
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "one.mp4", "one.mp4.json", "two.mp4", "two.mp4.json",  # the parts are gone
    ]  # fmt: skip


# --- manifests and resume ------------------------------------------------------------------------


@pytest.mark.cli
def test_manifest_says_what_was_rendered_and_resume_trusts_only_a_matching_whole_output(tmp_path):
    out = tmp_path / "v.mp4"
    args = ["render", DEFAULT_SCENE, *SMALL, "--frames", 4, "-o", out, "--json"]
    assert cappa(*args).returncode == 0
    record = json.loads((tmp_path / "v.mp4.json").read_text())
    assert record["complete"] and record["seed"] == 7 and record["pass"] == "beauty"
    assert record["frames"] == {"first": 0, "last": 3, "count": 4}
    assert record["scene"]["output"]["width"] == 96 and len(record["scene_hash"]) == 64
    assert record["gl"]["renderer"] and record["cappa"] and record["timings"]["wall_s"] > 0
    assert record["size_bytes"] == out.stat().st_size
    assert record["segment_frames"] == 3 and record["sha256"] == sha256(out)  # 4 frames: auto 3

    def status(*extra):
        result = cappa(*args, "--resume", *extra)
        assert result.returncode == 0, result.stderr
        return json.loads(result.stdout)["status"]

    assert status() == "skipped"
    assert status("--seed", 8) == "ok"  # another scene: rendered again
    assert status("--seed", 8) == "skipped"
    out.write_bytes(out.read_bytes()[:-10])  # damaged: size no longer matches
    assert status("--seed", 8) == "ok"
    data = bytearray(out.read_bytes())
    data[len(data) // 2] ^= 0xFF  # damaged, same size: only the sha256 sees it
    out.write_bytes(bytes(data))
    assert status("--seed", 8) == "ok"
    assert json.loads((tmp_path / "v.mp4.json").read_text())["sha256"] == sha256(out)


@pytest.mark.cli
@pytest.mark.parametrize("resumed_jobs", [1, 2])
def test_an_interrupted_mp4_resumes_keeping_every_finished_segment(tmp_path, resumed_jobs):
    """Stopped part-way, a render's finished segments stay (hidden, beside the output): the
    resume draws only the rest, in any number of processes, and the file is one run's bytes."""
    out = tmp_path / "v.mp4"
    parts = tmp_path / ".v.mp4.parts"
    # 12 segments: the stop lands in the fourth, what is left is the resume's (and a reference's)
    args = [DEFAULT_SCENE, *SMALL, "output.segment=10", "--frames", 120, "-o", out]
    drawing = tmp_path.glob  # the sink's segments: the fourth begun, three have all their frames
    # 20 ms a frame: the stop lands in the fourth segment or soon after on any machine (120
    # tiny frames take a fraction of a second, under the 0.1 s that `started` is polled at).
    process = long_cappa(
        "render", *args, "--jobs", 1, started=lambda: len(list(drawing(".v.mp4.*.d/seg*"))) >= 4,
        probe=frames_paced(0.02),
    )  # fmt: skip
    process.send_signal(signal.SIGINT)
    _, stderr = process.communicate(timeout=60)
    assert process.returncode == 130, stderr
    assert not out.exists() and not manifest.manifest_path(out).exists()
    kept = len(list(parts.glob("segment-*.mp4.json")))
    assert kept >= 3 and len(list(parts.glob("segment-*.mp4"))) == kept
    result = cappa("render", *args, "--jobs", resumed_jobs, "--resume", "--json")
    assert result.returncode == 0, result.stderr
    summary = json.loads(result.stdout)
    assert summary["kept"] >= 10 * kept and summary["kept"] % 10 == 0
    assert summary["frames"] + summary["kept"] == 120 and summary["frames"] > 0
    record = json.loads(manifest.manifest_path(out).read_text())
    assert record["drawn"] == summary["frames"] and record["frames"]["count"] == 120
    assert record["complete"] and not parts.exists()
    one = tmp_path / "one.mp4"
    assert cappa("render", *args[:-1], one, "--jobs", 1).returncode == 0
    assert sha256(out) == sha256(one)


@pytest.mark.cli
def test_progress_counts_the_frames_this_run_draws(tmp_path):
    """Shard 1/4 of 300 frames said "frame 1/75" and rendered 60; a resume counted the whole."""
    out = tmp_path / "v.mp4"
    common = [DEFAULT_SCENE, *SMALL, "--frames", 30, "--jobs", 1]  # segments of 3: 6/9/6/9
    shard = cappa("render", *common, "--shard", "1/4", "-o", out, env={"CI": "1"})
    assert shard.returncode == 0, shard.stderr
    counts = re.findall(r"frame (\d+)/(\d+)", shard.stderr)
    assert counts[-1] == ("6", "6"), shard.stderr
    assert "rendered 6 frames" in shard.stdout
    whole = tmp_path / "f" / "f_##.png"
    assert cappa("render", *common, "-o", whole).returncode == 0
    for k in (3, 4, 5):
        (whole.parent / f"f_{k:02d}.png").unlink()
    resumed = cappa("render", *common, "-o", whole, "--resume", env={"CI": "1"})
    assert re.findall(r"frame (\d+)/(\d+)", resumed.stderr)[-1] == ("3", "3"), resumed.stderr
    assert "rendered 3 frames (27 kept from an earlier run)" in resumed.stdout, resumed.stdout


def test_the_summary_line_says_what_was_drawn_and_what_was_kept():
    from cli.batch import said

    line = {"status": "ok", "frames": 1, "kept": 0, "wall_s": 2.0, "fps": 0.5, "output": "v.mp4"}
    assert said(line) == "rendered 1 frame in 2.0s (0.50 fps) → v.mp4"
    line.update(frames=240, kept=360, fps=120.0)
    assert (
        said(line)
        == "rendered 240 frames (360 kept from an earlier run) in 2.0s (120.00 fps) → v.mp4"
    )
    line.update(frames=0, kept=600)  # every segment was there: only the join
    assert said(line) == "rendered 0 frames (600 kept from an earlier run) in 2.0s → v.mp4"
    line.update(status="skipped", frames=0, kept=0)
    assert said(line) == "up to date in 2.0s → v.mp4"


@pytest.mark.cli
def test_resume_of_a_png_sequence_renders_only_the_missing_frames(tmp_path):
    pattern = tmp_path / "f" / "f_##.png"
    args = ["render", DEFAULT_SCENE, *SMALL, "--frames", 6, "-o", pattern, "--json"]
    assert cappa(*args).returncode == 0
    before = {p.name: p.stat().st_mtime_ns for p in pattern.parent.glob("*.png")}
    (pattern.parent / "f_02.png").unlink()
    (pattern.parent / "f_05.png").unlink()
    result = cappa(*args, "--resume")
    assert result.returncode == 0 and json.loads(result.stdout)["frames"] == 2
    after = {p.name: p.stat().st_mtime_ns for p in pattern.parent.glob("*.png")}
    assert after.keys() == before.keys()
    assert sorted(n for n in after if after[n] != before[n]) == ["f_02.png", "f_05.png"]


@pytest.mark.cli
def test_a_second_render_to_the_same_output_is_refused_and_the_first_finishes_intact(tmp_path):
    out, hold = tmp_path / "v.mp4", tmp_path / "hold"
    hold.touch()  # the first render draws no frame until the others have been refused
    first = long_cappa(
        "render", DEFAULT_SCENE, *SMALL, "--frames", 90, "--jobs", 1, "-o", out,
        started=lambda: (tmp_path / ".v.mp4.lock").exists(), probe=frames_held_while(hold),
    )  # fmt: skip
    for extra in ([], ["--jobs", 2], ["--resume"]):
        second = cappa("render", DEFAULT_SCENE, *SMALL, "--frames", 4, *extra, "-o", out)
        assert second.returncode == 1, second.stderr
        assert "another cappa process is writing it" in second.stderr
        assert len(second.stderr.strip().splitlines()) == 1
    concat = cappa("concat", out, "-o", out)
    assert concat.returncode == 2  # the output cannot be one of the parts
    hold.unlink()
    _, stderr = first.communicate(timeout=300)
    assert first.returncode == 0, stderr
    assert len(decoded(out)) == 90
    assert json.loads((tmp_path / "v.mp4.json").read_text())["sha256"] == sha256(out)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["v.mp4", "v.mp4.json"]


@pytest.mark.cli
def test_default_outputs_stay_in_out_and_never_replace_an_input(tmp_path):
    work = tmp_path / "work"
    work.mkdir()
    scene = work / "s.yaml"
    for name, made in [("../../escaped", "escaped"), ("/tmp/abs", "tmp_abs"), ("", "scene")]:
        scene.write_text(f'name: "{name}"\n')
        result = cappa("render", scene, *SMALL, "--frames", 1, cwd=work)
        assert result.returncode == 0, (name, result.stderr)
        assert (work / "out" / f"{made}.mp4").is_file() and (work / "out" / f"{made}.mp4.json")
    written = [p for p in tmp_path.rglob("*") if p.is_file() and p != scene]
    assert all(p.parent == work / "out" for p in written), written
    for scene_file, out in [("clip.mp4", "clip.mp4"), ("v.mp4.json", "v.mp4")]:
        (work / scene_file).write_text("seed: 3\n")  # a YAML scene with an unlucky name
        result = cappa("render", work / scene_file, *SMALL, "--frames", 1, "-o", work / out)
        assert result.returncode == 2 and "would overwrite the input" in result.stderr
        assert (work / scene_file).read_text() == "seed: 3\n"
    asset = DEFAULT_SCENE.parent.parent / "assets" / "terrain_high.png"
    before = asset.read_bytes()
    still = cappa("still", DEFAULT_SCENE, *SMALL, "--frame", 0, "-o", asset)
    assert still.returncode == 2 and "would overwrite the input" in still.stderr
    assert asset.read_bytes() == before


@pytest.mark.cli
def test_variant_outputs_cannot_escape_their_folder_or_collide_by_case(tmp_path):
    common = ["variants", DEFAULT_SCENE, *SMALL, "--frames", 1, "--list"]
    escape = cappa(*common, "--matrix", "name=..,a", "-o", tmp_path / "out" / "{name}" / "v.mp4")
    assert escape.returncode == 2 and "outside" in escape.stderr, escape.stderr
    case = cappa(*common, "--matrix", "name=Foo,foo", "-o", tmp_path / "{name}.mp4")
    assert case.returncode == 2 and "differ only in case" in case.stderr, case.stderr
    sheet = cappa(*common, "--matrix", "seed=1,2", "-o", tmp_path / "s{seed}" / "f_#.png",
                  "--contact-sheet", tmp_path / "S1" / "f_#.png")  # fmt: skip
    assert sheet.returncode == 2 and "--contact-sheet" in sheet.stderr
    late = cappa(*common[:-1], "--matrix", "seed=1,2", "-o", tmp_path / "t{seed}.mp4",
                 "--contact-sheet", tmp_path / "T.png", "--sheet-frame", 99)  # fmt: skip
    assert late.returncode == 2 and "--sheet-frame 99: the clip's frames are 0 to 0" in late.stderr
    assert not list(tmp_path.iterdir())


@pytest.mark.cli
def test_no_variant_output_nor_the_sheet_replaces_what_a_variant_reads_or_writes(tmp_path):
    """The contact sheet was checked only against the variants' output names: it could replace a
    scene asset, or a frame of a variant's PNG sequence (its manifest still saying complete);
    and two variants reaching one file through a linked folder both rendered into it."""
    for asset in ("heightmap.png", "terrain_low.png"):
        shutil.copy(Path(DEFAULT_SCENE).parent.parent / "assets" / asset, tmp_path / asset)
    (tmp_path / "h2").mkdir()
    shutil.copy(tmp_path / "heightmap.png", tmp_path / "h2" / "f_0.png")
    scene = tmp_path / "s.yaml"
    scene.write_text("terrain: {heightmap: heightmap.png, textures: [terrain_low.png, "
                     "terrain_low.png]}\n")  # fmt: skip
    before = {p: p.read_bytes() for p in tmp_path.rglob("*.png")}
    common = ["variants", scene, *SMALL, "--frames", 2]
    cases = {
        "an asset": (["--matrix", "seed=1,2", "-o", tmp_path / "v{seed}.mp4",
                      "--contact-sheet", tmp_path / "heightmap.png"], "would overwrite the input"),
        "a frame": (["--matrix", "seed=1,2", "-o", tmp_path / "v{seed}" / "f_#.png",
                     "--contact-sheet", tmp_path / "v1" / "f_1.png"], "would overwrite variant 1"),
        "a manifest": (["--matrix", "seed=1,2", "-o", tmp_path / "w{seed}.mp4",
                        "--contact-sheet", tmp_path / "w2.mp4.png"], None),
        "another variant's asset": (["--matrix", "terrain.heightmap=h2/f_0.png,heightmap.png",
                                     "-o", tmp_path / "h{index}" / "f_#.png"],
                                    "would overwrite the input"),
        "no frame number": (["--matrix", "seed=1,2", "-o", tmp_path / "n{seed}.png"],
                            "needs '#' for the frame number"),
    }  # fmt: skip
    for name, (args, message) in cases.items():
        result = cappa(*common, *args)
        if message is None:  # not one of the variants' files: fine
            assert result.returncode == 0, (name, result.stderr)
            continue
        said = result.stderr + result.stdout  # (a variant's own failure is in the table)
        assert result.returncode == 2 and message in said, (name, said)
        assert "Traceback" not in result.stderr
    for path, data in before.items():
        assert path.read_bytes() == data, path
    (tmp_path / "real").mkdir()
    (tmp_path / "link").symlink_to(tmp_path / "real")
    linked = cappa(*common, "--matrix", "name=real,link", "-o", tmp_path / "{name}" / "x.mp4")
    assert linked.returncode == 2 and "would both write" in linked.stderr, linked.stderr
    assert "a link" in linked.stderr and not list((tmp_path / "real").iterdir())


# --- variants ------------------------------------------------------------------------------------


@pytest.mark.cli
@pytest.mark.parametrize(
    "axis, template, says",
    [
        ("seed=1,2", "s{seed}.png", "a PNG sequence needs '#'"),  # a still's name, not a pattern
        ("output.width=320,321", "w{output.width}.mp4", "needs even dimensions"),
    ],
)
def test_a_sweep_whose_variant_a_render_would_refuse_is_refused_before_any_renders(
    tmp_path, axis, template, says
):
    done = cappa("variants", DEFAULT_SCENE, *SMALL, "--frames", 2, "--matrix", axis,
                 "-o", tmp_path / template)  # fmt: skip
    assert done.returncode == 2, done.stderr
    assert says in done.stderr and "variant " in done.stderr and "Traceback" not in done.stderr
    assert list(tmp_path.iterdir()) == []


@pytest.mark.cli
def test_a_2x2_matrix_gives_4_outputs_4_manifests_and_a_contact_sheet(tmp_path):
    sheet = tmp_path / "sheet.png"
    result = cappa(
        "variants", DEFAULT_SCENE, "--size", "128x72", "output.samples=1", "--frames", 3,
        "--matrix", "seed=1,2", "--matrix", "balloons.count=3,12",
        "-o", tmp_path / "sweep" / "seed{seed}-n{balloons.count}.mp4",
        "--contact-sheet", sheet, "--jobs", 2, "--json",
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    names = sorted(p.name for p in (tmp_path / "sweep").iterdir())
    videos = ["seed1-n12.mp4", "seed1-n3.mp4", "seed2-n12.mp4", "seed2-n3.mp4"]
    assert names == sorted(videos + [v + ".json" for v in videos])
    table = json.loads(result.stdout)["variants"]
    assert [r["status"] for r in table] == ["ok"] * 4
    assert [r["label"] for r in table][1] == "seed=1 balloons.count=12"
    seeds = {json.loads((tmp_path / "sweep" / (v + ".json")).read_text())["seed"] for v in videos}
    assert seeds == {1, 2}

    picture = iio.imread(sheet)
    cell_w, cell_h, gap = CELL_MIN_WIDTH, 72, 4  # a cell leaves room for its label
    label = (picture.shape[0] - 3 * gap) // 2 - cell_h  # the labels' lines: whole, wrapped
    assert picture.shape == (2 * (cell_h + label) + 3 * gap, 2 * cell_w + 3 * gap, 3)
    assert label >= 22
    inset = (cell_w - 128) // 2  # each still centred in its cell
    cells = [
        picture[gap + r * (cell_h + label + gap) :][:cell_h, gap + c * (cell_w + gap) + inset :][
            :, :128
        ]
        for r in range(2)
        for c in range(2)
    ]
    # Each cell is the variant's middle frame (frame 1 of 3), as the renderer draws it.
    middle = iio.imread(tmp_path / "sweep" / "seed1-n12.mp4", index=1)
    assert np.abs(cells[1].astype(int) - middle).mean() < 6
    assert np.abs(cells[1].astype(int) - cells[0]).mean() > 1  # 12 balloons, not 3
    assert len({c.tobytes() for c in cells}) == 4


@pytest.mark.cli
def test_list_json_renders_nothing_and_feeds_a_ci_matrix(tmp_path):
    result = cappa(
        "variants", DEFAULT_SCENE, "--matrix", "seed=1,2,3", "-o", tmp_path / "s{seed}.mp4",
        "--list", "--json",
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    listing = json.loads(result.stdout)
    assert [v["overrides"] for v in listing] == [["seed=1"], ["seed=2"], ["seed=3"]]
    assert listing[2]["output"] == str(tmp_path / "s3.mp4") and not list(tmp_path.iterdir())


@pytest.mark.cli
def test_a_listed_variant_is_the_whole_job_and_renders_the_same_bytes(tmp_path):
    """The shared overrides and shorthands were left out of each entry, so a CI job rendering the
    listed variant rendered the default clip: each entry carries them, and a command line."""
    shared = [DEFAULT_SCENE, "--frames", 3, *SMALL, "look.chimneys=false", "--pass", "albedo"]
    template = f"{tmp_path}/v{{seed}}/"  # a folder: a PNG sequence
    listing = cappa("variants", *shared, "--matrix", "seed=1,2", "-o", template, "--list", "--json")
    assert listing.returncode == 0, listing.stderr
    entries = json.loads(listing.stdout)
    entry = entries[1]
    assert entry["matrix"] == ["seed=2"] and entry["values"] == {"seed": "2"}
    assert entry["overrides"] == [
        "output.samples=1", "look.chimneys=false", "output.width=96", "output.height=54",
        "output.frames=3", "seed=2",
    ]  # fmt: skip
    assert entry["resolved_output"] == str(tmp_path / "v2" / "frame_####.png")
    assert entry["argv"][:2] == ["cappa", "render"] and entry["argv"][-2:] == ["--pass", "albedo"]
    assert shlex.split(entry["command"]) == entry["argv"]
    listed = cappa(*entry["argv"][1:])  # what a CI job runs
    assert listed.returncode == 0, listed.stderr
    frames = {p.name: p.read_bytes() for p in (tmp_path / "v2").glob("*.png")}
    assert len(frames) == 3
    shutil.rmtree(tmp_path / "v2")
    swept = cappa("variants", *shared, "--matrix", "seed=1,2", "-o", template)
    assert swept.returncode == 0, swept.stderr
    assert {p.name: p.read_bytes() for p in (tmp_path / "v2").glob("*.png")} == frames


@pytest.mark.cli
def test_a_failing_variant_is_reported_and_keep_going_finishes_the_rest(tmp_path):
    # variant 1 fails as its render starts (a file where its folder would be), not at planning
    (tmp_path / "s1").write_text("in the way")
    common = [
        "variants", DEFAULT_SCENE, *SMALL, "--frames", 2, "--matrix", "seed=1,2",
        "-o", tmp_path / "s{seed}" / "v.mp4",
    ]  # fmt: skip
    stop = cappa(*common)
    assert stop.returncode == 2 and "is a file, not a folder" in stop.stderr
    assert "cancelled" in stop.stdout and not (tmp_path / "s2").exists()
    going = cappa(*common, "--keep-going")
    assert going.returncode == 2 and "failed" in going.stdout
    assert (tmp_path / "s2" / "v.mp4").is_file() and (tmp_path / "s1").read_text() == "in the way"
    assert "Traceback" not in going.stderr


@pytest.mark.cli
@pytest.mark.parametrize("how", ["ctrl-c", "sigterm"])
def test_interrupting_parallel_variants_leaves_no_partial_file(tmp_path, how):
    sweep = tmp_path / "sweep"
    process = long_cappa(
        "variants", DEFAULT_SCENE, "--size", "320x180", "--frames", 2000,
        "--matrix", "seed=1,2,3", "-o", sweep / "s{seed}.mp4", "--jobs", 2,
        started=lambda: sweep.is_dir() and encoding(sweep, parts=2),
        new_session=True,
    )  # fmt: skip
    if how == "ctrl-c":  # the terminal signals the whole process group, workers included
        os.killpg(process.pid, signal.SIGINT)
    else:
        process.send_signal(signal.SIGTERM)
    _, stderr = process.communicate(timeout=60)
    assert process.returncode == 130, stderr
    assert "Traceback" not in stderr
    left = [p for p in sweep.iterdir() if not p.name.endswith(".mp4.parts")]
    assert left == []  # only finished segments, hidden, kept for --resume
    kept = [q.name for p in sweep.iterdir() for q in p.iterdir()]
    assert all(name.startswith("segment-") and ".partial" not in name for name in kept)


# --- Dask ----------------------------------------------------------------------------------------


@pytest.mark.cli
def test_dask_cluster_renders_the_same_frames_as_the_local_path(tmp_path):
    distributed = pytest.importorskip("distributed")
    common = [DEFAULT_SCENE, *SEGMENTS, "--frames", 6]
    assert cappa("render", *common, "-o", tmp_path / "local.mp4").returncode == 0
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        env = {"DASK_SCHEDULER_ADDRESS": cluster.scheduler_address}
        render = cappa("render", *common, "--executor", "dask", "-o", tmp_path / "d.mp4", env=env)
        sweep = cappa(
            "variants", *common, "--matrix", "seed=7,8",
            "-o", tmp_path / "v{seed}.mp4", "--executor", "dask", "--json", env=env,
        )  # fmt: skip
    assert render.returncode == 0, render.stderr
    assert "chunk 1/2: ok" in render.stderr and "chunk 2/2: ok" in render.stderr
    assert sha256(tmp_path / "d.mp4") == sha256(tmp_path / "local.mp4")
    assert sweep.returncode == 0, sweep.stderr
    assert [r["status"] for r in json.loads(sweep.stdout)["variants"]] == ["ok", "ok"]
    assert np.array_equal(decoded(tmp_path / "v7.mp4"), decoded(tmp_path / "local.mp4"))  # seed 7
    assert not np.array_equal(decoded(tmp_path / "v8.mp4"), decoded(tmp_path / "local.mp4"))


@pytest.mark.cli
def test_a_long_render_on_a_cpu_splits_itself_across_the_cores(ctx, tmp_path, monkeypatch):
    out = tmp_path / "v.mp4"
    args = [DEFAULT_SCENE, *SMALL, "output.segment=32", "--frames", 64, "-o", out, "--json"]
    result = cappa("render", *args)
    assert result.returncode == 0, result.stderr
    summary = json.loads(result.stdout)
    scene = tiny("output.segment=32", "output.frames=64")
    monkeypatch.setattr(jobs, "context_for", lambda device: ctx)  # this GL, not a second context
    expected, _ = auto_jobs(scene, Job(SceneSource("", "test"), str(out)), "local")
    assert summary.get("chunks", 1) == expected  # what auto_jobs picks on this machine
    assert summary["frames"] == 64 and len(decoded(out)) == 64
    assert sorted(p.name for p in tmp_path.iterdir()) == ["v.mp4", "v.mp4.json"]
    short = cappa("render", DEFAULT_SCENE, *SMALL, "--frames", 12, "-o", out, "--json")
    assert "chunks" not in json.loads(short.stdout)  # not worth a second process


@pytest.mark.parametrize("renderer_name", ["llvmpipe (LLVM 19.1.7, 256 bits)", "NVIDIA H100/PCIe"])
@pytest.mark.parametrize("cores", [1, 2, 8])
def test_auto_jobs_splits_only_long_splittable_renders_on_a_cpu(monkeypatch, renderer_name, cores):
    """`--jobs auto` by behaviour, with the GL's name and the core count stubbed both ways."""
    from renderer.gl import context

    monkeypatch.setattr(context, "context_info", lambda ctx: {"renderer": renderer_name})
    monkeypatch.setattr(jobs, "context_for", lambda device: None)
    monkeypatch.setattr(os, "cpu_count", lambda: cores)
    on_cpu = "llvmpipe" in renderer_name and cores >= 2

    def auto(frames: int, output="v.mp4", executor="local", segment=32):
        scene = tiny(f"output.frames={frames}", f"output.segment={segment}")
        job = Job(SceneSource("", "test"), output)
        return auto_jobs(scene, job, executor, None, None, FASTER)

    processes, threads = auto(300)
    if on_cpu:
        assert 2 <= processes <= min(cores, 4) and threads == max(1, cores // processes)
    else:
        assert (processes, threads) == (1, None)  # a GPU renders in this process
    assert auto(300, output="v.gif") == (1, None)  # no lossless join for a GIF
    assert auto(300, executor="dask") == (1, None)  # Dask plans its own workers
    assert auto(20) == (1, None)  # a short clip: a second process costs more than it gives
    assert auto(300, output="f_###.png")[0] == processes  # frames split as well as segments
    # Chunks are whole segments: one segment of 300 frames cannot be shared.
    assert auto(300, segment=300) == (1, None)


@pytest.mark.cli
def test_a_png_sequence_rendered_in_chunks_keeps_one_manifest_for_the_whole(tmp_path):
    pattern = tmp_path / "f" / "f_###.png"
    result = cappa("render", DEFAULT_SCENE, *SMALL, "--frames", 64, "--chunks", 2, "-o", pattern)
    assert result.returncode == 0, result.stderr
    names = sorted(p.name for p in pattern.parent.iterdir())
    assert names == ["f_###.png.json", *(f"f_{i:03d}.png" for i in range(64))]
    record = json.loads((pattern.parent / "f_###.png.json").read_text())
    assert record["frames"] == {"first": 0, "last": 63, "count": 64} and record["complete"]
    assert len(record["timings"]["parts"]) == 2


# --- the plan of a chunked render, in this process (renderer/batch/plan.py) ----------------------


def chunk_plan(output: Path, *overrides: str, frame_range=None, resume=False):
    small = ["output.width=96", "output.height=54", "output.samples=1"]
    source = SceneSource.from_path(DEFAULT_SCENE, [*small, *overrides])
    job = Job(source, str(output), frame_range, resume=resume)
    return plan_render(source.load(), job)


def test_a_plan_splits_an_mp4_into_whole_segments_in_a_hidden_parts_folder(tmp_path):
    plan = chunk_plan(tmp_path / "v.mp4", "output.frames=20", "output.segment=6")
    assert plan.frames == range(20) and plan.align == 6
    assert plan.parts_dir == tmp_path / ".v.mp4.parts"
    assert plan.record_file == tmp_path / "v.mp4.json"
    units = plan.units(3)
    # Segments start at 0, 6, 12, 18; the last (18-19) is shorter than 3 frames, so joins 12-.
    assert [u.frame_range for u in units] == [(0, 5), (6, 11), (12, 19)]
    assert [Path(u.output).name for u in units] == [
        "part-0000000-0000005.mp4",
        "part-0000006-0000011.mp4",
        "part-0000012-0000019.mp4",
    ]  # frame order is the join order
    assert {Path(u.output).parent for u in units} == {plan.parts_dir}
    assert [u.label for u in units] == ["chunk 1/3", "chunk 2/3", "chunk 3/3"]
    assert len(plan.units(50)) == 3  # never more chunks than segments
    assert not plan.parts_dir.exists()  # planning touches no file


def test_a_plan_of_a_sequence_writes_into_the_pattern_and_names_its_range(tmp_path):
    pattern = tmp_path / "f_####.png"
    plan = chunk_plan(pattern, "output.frames=30", frame_range=(10, 29))
    assert plan.frames == range(10, 30) and plan.align == 1
    assert plan.record_file == tmp_path / "f_####.png.10-29.json"
    units = plan.units(4)
    assert [u.frame_range for u in units] == [(10, 14), (15, 19), (20, 24), (25, 29)]
    assert {u.output for u in units} == {str(pattern)}


def test_a_plan_refuses_a_gif_and_an_output_that_is_an_input(tmp_path):
    with pytest.raises(SceneError, match="a GIF cannot be split into chunks"):
        chunk_plan(tmp_path / "a.gif")
    texture = tmp_path / "t_7.png"
    Image.new("RGB", (8, 8), (90, 80, 70)).save(texture)
    with pytest.raises(SceneError, match=r"t_#\.png: would overwrite the input .*t_7\.png"):
        chunk_plan(tmp_path / "t_#.png", f"terrain.textures=[{texture},{texture}]")


@pytest.mark.slow
def test_chunks_of_a_sequence_leave_one_merged_manifest_and_every_frame(ctx, tmp_path):
    pattern = tmp_path / "f_##.png"
    plan = chunk_plan(pattern, "output.frames=6")
    units, results = run_chunks(plan, workers=1, chunks=3)  # one after another, here
    assert [r.status for r in results] == ["ok"] * 3 and len(units) == 3
    names = {p.name for p in tmp_path.iterdir()}
    # the chunks' own manifests (f_##.png.0-1.json, …) are gone, merged into the whole's
    assert names == {*(f"f_{k:02d}.png" for k in range(6)), "f_##.png.json"}
    record = manifest.read(tmp_path / "f_##.png.json")
    assert record["complete"] and record["frames"]["count"] == 6


@pytest.mark.cli
def test_resume_never_takes_an_earlier_sequences_frames_for_its_own(tmp_path):
    """A render stopped part-way over an earlier sequence leaves the earlier frames after the ones
    it finished, under the new work's manifest: --resume draws those again."""
    pattern = tmp_path / "f" / "f_##.png"
    args = ["render", DEFAULT_SCENE, *SMALL, "--frames", 6, "-o", pattern, "--json"]
    assert cappa(*args, "--seed", 1).returncode == 0
    earlier = tmp_path / "earlier"
    shutil.copytree(pattern.parent, earlier)  # copy2: the earlier frames keep their times
    assert cappa(*args, "--seed", 2).returncode == 0
    new = {p.name: p.read_bytes() for p in pattern.parent.glob("*.png")}
    for name in ("f_03.png", "f_04.png", "f_05.png"):  # as a stop after frame 2 leaves them
        shutil.copy2(earlier / name, pattern.parent / name)
    record = json.loads((pattern.parent / "f_##.png.json").read_text())
    record["complete"] = False
    (pattern.parent / "f_##.png.json").write_text(json.dumps(record))
    result = cappa(*args, "--seed", 2, "--resume")
    assert result.returncode == 0 and json.loads(result.stdout)["frames"] == 3, result.stderr
    assert {p.name: p.read_bytes() for p in pattern.parent.glob("*.png")} == new
    again = cappa(*args, "--seed", 2, "--resume")  # the resumed frames and the first three: done
    assert json.loads(again.stdout)["frames"] == 0


@pytest.mark.slow
def test_chunks_of_an_mp4_join_into_the_one_process_bytes_and_drop_the_parts(ctx, tmp_path):
    plan = chunk_plan(tmp_path / "v.mp4", "output.frames=9", "output.segment=3")
    units, results = run_chunks(plan, workers=1, chunks=3)
    assert [u.frame_range for u in units] == [(0, 2), (3, 5), (6, 8)]
    assert not plan.parts_dir.exists()
    whole = chunk_plan(tmp_path / "w.mp4", "output.frames=9", "output.segment=3")
    run_chunks(whole, workers=1, chunks=1)
    assert sha256(tmp_path / "v.mp4") == sha256(tmp_path / "w.mp4")
    assert count_frames(tmp_path / "v.mp4") == 9


@pytest.mark.cli
def test_resume_draws_again_a_frame_that_other_work_or_damage_replaced(tmp_path):
    """--resume took a PNG as done when it was written after its work began, whoever wrote it:
    another pattern in the folder (f_##.png also makes f_10.png), or a --frame-range run of
    another scene over the same pattern, replaced frames that resume then kept; so was a frame
    cut short since. Each frame is now kept only where a run of its own work wrote it last."""

    def render(pattern, seed, *more):
        result = cappa("render", DEFAULT_SCENE, *SMALL, "--frames", 12, "--seed", seed,
                       "-o", tmp_path / pattern, "--json", *more)  # fmt: skip
        assert result.returncode == 0, result.stderr
        return json.loads(result.stdout)["frames"]

    def frames(pattern):
        return {p.name: p.read_bytes() for p in tmp_path.glob(pattern)}

    assert render("a/f_#.png", 1) == 12
    truth = frames("a/f_*.png")
    assert render("a/f_##.png", 9) == 12  # writes f_10.png and f_11.png over seed 1's
    assert render("a/f_#.png", 1, "--resume") == 2
    assert render("a/f_#.png", 1, "--resume") == 0
    assert {k: v for k, v in frames("a/f_*.png").items() if len(k) == len("f_0.png") or
            k in ("f_10.png", "f_11.png")} == truth  # fmt: skip
    assert render("b/f_##.png", 1) == 12
    truth = frames("b/f_*.png")
    assert render("b/f_##.png", 2, "--frame-range", "0-2") == 3
    assert render("b/f_##.png", 1, "--resume") == 3
    cut = tmp_path / "b" / "f_05.png"
    cut.write_bytes(cut.read_bytes()[:300])
    assert render("b/f_##.png", 1, "--resume") == 1
    assert render("b/f_##.png", 1, "--resume") == 0
    assert frames("b/f_*.png") == truth


@pytest.mark.cli
def test_a_chunk_ending_on_a_short_segment_joins(ctx, tmp_path):
    """20 frames in segments of 6: the last chunk holds 6 + 2 frames, whose average rate ffmpeg
    reads as a little above 30 fps. The join compared that average and refused its own parts
    ("fps 30.02 differs"); it compares the nominal rate and time base now."""
    plan = chunk_plan(tmp_path / "v.mp4", "output.frames=20", "output.segment=6")
    units, results = run_chunks(plan, workers=1, chunks=3)
    assert [u.frame_range for u in units][-1] == (12, 19) and all(r.status == "ok" for r in results)
    whole = chunk_plan(tmp_path / "w.mp4", "output.frames=20", "output.segment=6")
    run_chunks(whole, workers=1, chunks=1)
    assert sha256(tmp_path / "v.mp4") == sha256(tmp_path / "w.mp4")
    other = tmp_path / "f24.mp4"  # another frame rate is still refused
    run_chunks(chunk_plan(other, "output.frames=6", "output.fps=24"), workers=1, chunks=1)
    joined = cappa("concat", tmp_path / "w.mp4", other, "-o", tmp_path / "j.mp4")
    assert joined.returncode == 2 and "frame rate 24 tbr" in joined.stderr, joined.stderr


@pytest.mark.cli
def test_an_output_path_with_a_line_break_is_refused_before_rendering(tmp_path):
    out = tmp_path / "a\nb.mp4"
    result = cappa("render", DEFAULT_SCENE, *SMALL, "--frames", 2, "-o", out)
    assert result.returncode == 2 and "cannot contain a line break" in result.stderr
    assert list(tmp_path.iterdir()) == []


@pytest.mark.slow
def test_resume_of_a_whole_chunked_mp4_renders_nothing_and_keeps_it(ctx, tmp_path):
    out = tmp_path / "v.mp4"
    units, _ = run_chunks(chunk_plan(out, "output.frames=9", "output.segment=3"), 1, chunks=3)
    assert len(units) == 3
    before = (sha256(out), out.stat().st_mtime_ns)
    again = chunk_plan(out, "output.frames=9", "output.segment=3", resume=True)
    assert run_chunks(again, 1, chunks=3) == ([], [])  # whole already: no chunk runs
    assert (sha256(out), out.stat().st_mtime_ns) == before
    other = chunk_plan(out, "output.frames=9", "output.segment=3", "seed=8", resume=True)
    units, results = run_chunks(other, 1, chunks=3)  # another scene: rendered again
    assert len(units) == 3 and all(r.status == "ok" for r in results)
    assert sha256(out) != before[0]


def test_a_failed_chunk_is_the_renders_failure_and_nothing_is_joined(tmp_path):
    plan = chunk_plan(tmp_path / "v.mp4", "output.frames=9", "output.segment=3")
    units = plan.units(3)
    results = [Result(u.label, u.output, "ok", frames=3) for u in units]
    results[1] = Result(units[1].label, units[1].output, "failed", error="disk full", exit_code=1)
    with pytest.raises(CappaError, match="chunk 2/3: disk full") as error:
        plan.finish(units, results)
    assert error.value.exit_code == 1 and not (tmp_path / "v.mp4").exists()


FASTER = {cores: (1.2, 1.3) for cores in range(1, 17)}  # as if splits had measured faster


@pytest.mark.parametrize("cores", [2, 3, 8, 64])
def test_auto_jobs_splits_only_where_a_measurement_shows_it_faster(cores):
    """On 2 cores, two processes measured 0.85-1.0x one at 720p: auto renders in one; and no
    measurement for a core count is no reason to split either."""
    source = SceneSource.from_path(DEFAULT_SCENE, ["output.frames=300"])
    job = Job(source, "v.mp4")
    assert auto_jobs(source.load(), job, "local", cores, lambda: "llvmpipe (LLVM 19)") == (1, None)
    slower = {cores: (0.85, 1.0)}
    assert auto_jobs(source.load(), job, "local", cores, lambda: "llvmpipe", slower) == (1, None)
    mixed = {cores: (0.95, 1.3)}  # faster in some runs only: not shown faster
    assert auto_jobs(source.load(), job, "local", cores, lambda: "llvmpipe", mixed) == (1, None)
    faster = {cores: (1.2, 1.3)}
    assert auto_jobs(source.load(), job, "local", cores, lambda: "llvmpipe", faster)[0] > 1


@pytest.mark.parametrize(
    "renderer,cores,frames,output,expected",
    [
        ("llvmpipe (LLVM 15.0.6, 256 bits)", 2, 300, "v.mp4", (2, 1)),
        ("llvmpipe (LLVM 15.0.6, 256 bits)", 16, 300, "v.mp4", (4, 4)),
        ("llvmpipe (LLVM 15.0.6, 256 bits)", 1, 300, "v.mp4", (1, None)),  # one core
        ("llvmpipe (LLVM 15.0.6, 256 bits)", 2, 59, "v.mp4", (1, None)),  # too short
        ("llvmpipe (LLVM 15.0.6, 256 bits)", 2, 300, "v.gif", (1, None)),  # no lossless join
        ("llvmpipe (LLVM 15.0.6, 256 bits)", 4, 90, "v.mp4", (3, 1)),  # 30 frames each at most
        ("llvmpipe (LLVM 15.0.6, 256 bits)", 4, 120, "f_###.png", (4, 1)),  # 30 frames each
        ("NVIDIA H100 80GB HBM3/PCIe/SSE2", 16, 300, "v.mp4", (1, None)),  # a GPU
    ],
)
def test_auto_jobs_by_renderer_cores_and_clip(renderer, cores, frames, output, expected):
    """Where a measurement had shown a split faster (FASTER), what auto would choose."""
    source = SceneSource.from_path(DEFAULT_SCENE, [f"output.frames={frames}"])
    job = Job(source, output)
    asked = []

    def gl_renderer() -> str:
        asked.append(True)
        return renderer

    assert auto_jobs(source.load(), job, "local", cores, gl_renderer, FASTER) == expected
    assert auto_jobs(source.load(), job, "dask", cores, gl_renderer, FASTER) == (1, None)
    # the GL (a context to make) is asked only when nothing else has decided
    assert bool(asked) == (cores >= 2 and frames >= 60 and output != "v.gif")
