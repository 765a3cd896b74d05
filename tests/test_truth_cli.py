"""`cappa render --pass` with ground-truth passes, as a user runs it: several passes in one render,
each in its folder, resumable; what cannot be ground truth is refused in one line."""

from __future__ import annotations

import json

import pytest

from renderer.resources import DEFAULT_SCENE
from tests.conftest import cappa

SMALL = ["--size", "160x90", "--frames", "3"]
ALL = "depth,instance,normals,flow,annotations"


@pytest.mark.cli
def test_every_pass_in_one_render_each_in_its_folder_and_a_resume_draws_none(tmp_path):
    out = tmp_path / "truth"
    first = cappa("render", DEFAULT_SCENE, *SMALL, "--pass", ALL, "-o", f"{out}/", "--json")
    assert first.returncode == 0, first.stderr
    for name in ("depth", "instance", "normals", "flow"):
        assert sorted(p.name for p in (out / name).iterdir()) == [
            f"frame_{k:04d}.png" for k in range(3)
        ]
    assert len(list((out / "annotations").glob("frame_*.json"))) == 3
    coco = json.loads((out / "annotations.json").read_text())
    assert [image["id"] for image in coco["images"]] == [0, 1, 2]
    record = json.loads((out / "frame_####.png.json").read_text())
    assert record["pass"] == ALL and record["complete"]
    assert record["ground_truth"]["depth_scale"] > 0
    assert not list(out.rglob("*.partial*"))
    before = {p: p.stat().st_mtime_ns for p in out.rglob("frame_*")}
    again = cappa("render", DEFAULT_SCENE, *SMALL, "--pass", ALL, "-o", f"{out}/", "--resume")
    assert again.returncode == 0, again.stderr
    assert {p: p.stat().st_mtime_ns for p in out.rglob("frame_*")} == before


@pytest.mark.cli
@pytest.mark.parametrize(
    "args, says",
    [
        (["render", "--pass", "depth", "-o", "x.mp4"], "ground-truth passes (depth) are PNG"),
        (["render", "--pass", "beauty,depth,albedo"], "beauty and albedo are both picture"),
        (["render", "--pass", "depth,depth"], "a pass is named twice"),
        (["render", "--pass", "depth,bogus"], "unknown pass 'bogus'"),
        (["render", "--pass", "annotations", "-o", "d/"], "COCO's images need a pass of pixels"),
        (["still", "--pass", "flow", "-o", "x.png"], "ground truth is rendered by `cappa render"),
    ],
)
def test_what_cannot_be_ground_truth_is_refused_in_one_line(tmp_path, args, says):
    command, *rest = args
    result = cappa(command, DEFAULT_SCENE, *SMALL[:2], *rest, cwd=tmp_path)
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and says in lines[0], lines
    assert not list(tmp_path.iterdir())


@pytest.mark.cli
def test_the_picture_beside_the_ground_truth_is_the_picture_alone_byte_for_byte(tmp_path):
    both = cappa(
        "render", DEFAULT_SCENE, *SMALL, "--pass", "beauty,instance", "-o", f"{tmp_path}/a/"
    )
    alone = cappa("render", DEFAULT_SCENE, *SMALL, "-o", f"{tmp_path}/b/")
    assert both.returncode == 0 and alone.returncode == 0, both.stderr + alone.stderr
    for k in range(3):
        name = f"frame_{k:04d}.png"
        assert (tmp_path / "a" / "beauty" / name).read_bytes() == (
            tmp_path / "b" / name
        ).read_bytes()
    coco = json.loads((tmp_path / "a" / "frame_####.png.json").read_text())
    assert coco["ground_truth"]["passes"].keys() == {"instance"}


@pytest.mark.cli
def test_a_sweep_makes_a_folder_a_variant_and_an_index_a_resume_completes(tmp_path):
    sweep = [
        DEFAULT_SCENE,
        "--size",
        "96x54",
        "--frames",
        "2",
        "--pass",
        "beauty,instance,annotations",
    ]
    out, index = f"{tmp_path}/ds/seed{{seed}}/", tmp_path / "ds" / "index.jsonl"
    first = cappa("variants", *sweep, "--matrix", "seed=1,2", "-o", out, "--index", str(index))
    assert first.returncode == 0, first.stderr
    lines = [json.loads(line) for line in index.read_text().splitlines()]
    assert [(line["values"], line["status"], line["complete"]) for line in lines] == [
        ({"seed": "1"}, "ok", True),
        ({"seed": "2"}, "ok", True),
    ]
    for line in lines:
        folder = tmp_path / "ds" / f"seed{line['values']['seed']}"
        assert line["folder"] == str(folder)
        assert (folder / "annotations.json").is_file() and len(
            list((folder / "beauty").iterdir())
        ) == 2
    more = cappa(
        "variants", *sweep, "--matrix", "seed=1,2,3", "-o", out, "--index", str(index), "--resume"
    )
    assert more.returncode == 0, more.stderr
    lines = [json.loads(line) for line in index.read_text().splitlines()]
    assert [line["status"] for line in lines] == ["skipped", "skipped", "ok"]
    assert all(line["complete"] for line in lines)


def _coco_positions(out):
    """Each image's balloons as the clip's COCO says, and as that frame's own annotations do."""
    coco = json.loads((out / "annotations.json").read_text())
    said = {i["id"]: [a["position"] for a in coco["annotations"] if a["image_id"] == i["id"]]
            for i in coco["images"]}  # fmt: skip
    files = {}
    for k in said:
        frame = json.loads((out / "annotations" / f"frame_{k:04d}.json").read_text())
        files[k] = [b["position"] for b in frame["balloons"] if b["area"]]
    return said, files


@pytest.mark.cli
@pytest.mark.slow
def test_the_clips_coco_is_only_of_frames_that_are_all_this_works(tmp_path):
    out, passes = tmp_path / "ds", ["--pass", "instance,annotations", "--quiet"]
    run = ["render", DEFAULT_SCENE, *SMALL, *passes, "-o", f"{out}/"]
    assert cappa(*run, "--seed", "1").returncode == 0
    # Another seed's first two frames over them: frame 2 is still seed 1's, so no clip's COCO.
    part = cappa(*run, "--seed", "2", "--frame-range", "0-1")
    assert part.returncode == 0, part.stderr
    assert not (out / "annotations.json").exists()
    # Its last frame too: the COCO is the frames' own.
    assert cappa(*run, "--seed", "2", "--frame-range", "2").returncode == 0
    said, files = _coco_positions(out)
    assert said == files and len(said) == 3
    # Gone (a race of shards, or deleted): a --resume with nothing to draw writes it again.
    (out / "annotations.json").unlink()
    again = cappa(*run, "--seed", "2", "--resume")
    assert again.returncode == 0, again.stderr
    assert _coco_positions(out)[0] == said
