"""The annotations pass (frame/annotations.py, output/coco.py): the clip's COCO file loads in the
reference reader (pycocotools, a test dependency) and its boxes and masks are the ones the
instance pass's own files give; each frame's camera projects the balloons where they are drawn."""

from __future__ import annotations

import json

import numpy as np
import pytest
from PIL import Image
from pycocotools.coco import COCO

from renderer.batch.jobs import Job, SceneSource, execute
from renderer.frame.ground_truth import FIRST_BALLOON
from renderer.resources import DEFAULT_SCENE

pytestmark = [pytest.mark.gl, pytest.mark.slow]  # the module's render takes seconds

SMALL = ["output.width=160", "output.height=90", "output.frames=2"]


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    out = tmp_path_factory.mktemp("truth")
    job = Job(
        SceneSource.from_path(DEFAULT_SCENE, SMALL),
        str(out / "f_####.png"),
        pass_name="instance,annotations",
    )
    execute(job)
    return out


def test_coco_loads_and_its_boxes_and_masks_are_the_instance_passs(dataset):
    coco = COCO(str(dataset / "annotations.json"))
    assert sorted(coco.getImgIds()) == [0, 1]
    assert [c["name"] for c in coco.loadCats(coco.getCatIds())] == ["balloon"]
    for image in coco.loadImgs(coco.getImgIds()):
        ids = np.asarray(Image.open(dataset / image["passes"]["instance"])).astype(int)
        annotations = coco.loadAnns(coco.getAnnIds(imgIds=image["id"]))
        shown = sorted(set(np.unique(ids)) & set(range(FIRST_BALLOON, FIRST_BALLOON + 100)))
        assert sorted(a["instance_id"] for a in annotations) == shown  # every balloon in view
        for a in annotations:
            mask = ids == a["instance_id"]
            ys, xs = np.nonzero(mask)
            assert a["bbox"] == [
                xs.min(),
                ys.min(),
                xs.max() - xs.min() + 1,
                ys.max() - ys.min() + 1,
            ]
            assert np.array_equal(coco.annToMask(a).astype(bool), mask)
            assert a["area"] == mask.sum()
            assert 0 < a["visible_fraction"] <= 1


def test_each_frames_camera_projects_a_balloon_into_its_box(dataset):
    coco = COCO(str(dataset / "annotations.json"))
    for image in coco.loadImgs(coco.getImgIds()):
        camera = image["camera"]
        K, extrinsic = np.array(camera["K"]), np.array(camera["world_to_camera"])
        for a in coco.loadAnns(coco.getAnnIds(imgIds=image["id"])):
            if a["visible_fraction"] < 0.99:
                continue  # its centre may be behind what hides it
            p = K @ (extrinsic @ [*a["position"], 1.0])[:3]
            x, y = p[:2] / p[2]
            bx, by, bw, bh = a["bbox"]
            assert bx <= x <= bx + bw and by <= y <= by + bh


def test_a_balloon_behind_another_is_seen_in_part(dataset):
    frame = json.loads((dataset / "annotations" / "f_0000.json").read_text())
    fractions = [b["visible_fraction"] for b in frame["balloons"] if b["area"]]
    assert max(fractions) == 1.0  # one with nothing in front: its whole outline drawn
    assert min(fractions) < 0.5  # in the default valley at 0 s, balloon 0 is behind two others


def test_what_a_killed_run_left_in_the_passes_folders_is_removed(tmp_path):
    (tmp_path / "instance").mkdir()
    left = [
        tmp_path / "instance" / ".f_0001.png.k1ll3d00.partial",
        tmp_path / ".annotations.json.k1ll3d00.partial",
    ]
    for path in left:
        path.write_bytes(b"half a file")
    keep = tmp_path / "instance" / ".other.png.k1ll3d00.partial"  # not this render's
    keep.write_bytes(b"")
    execute(
        Job(
            SceneSource.from_path(DEFAULT_SCENE, SMALL),
            str(tmp_path / "f_####.png"),
            pass_name="instance,annotations",
        )
    )
    assert not any(path.exists() for path in left) and keep.exists()
    assert sorted(p.name for p in (tmp_path / "instance").iterdir()) == [
        keep.name,
        "f_0000.png",
        "f_0001.png",
    ]


@pytest.mark.parametrize("size", [(320, 180), (160, 90)])
def test_a_balloons_outline_claims_no_pixel_that_shows_what_is_behind_it(tmp_path, size):
    """The pixels its outline covers and the instance pass does not give it are hidden by
    something nearer: never the sky nor land behind it (a balloon with nothing in front is 1)."""
    from renderer.frame.annotations import silhouette
    from renderer.frame.state import frame_state

    width, height = size
    overrides = [f"output.width={width}", f"output.height={height}", "output.frames=1"]
    source = SceneSource.from_path(DEFAULT_SCENE, overrides)
    execute(Job(source, str(tmp_path / "f_####.png"), pass_name="depth,instance,annotations"))
    record = json.loads((tmp_path / "f_####.png.json").read_text())
    depth = np.asarray(Image.open(tmp_path / "depth" / "f_0000.png")).astype(float)
    depth /= record["ground_truth"]["depth_scale"]
    ids = np.asarray(Image.open(tmp_path / "instance" / "f_0000.png")).astype(int)
    frame = json.loads((tmp_path / "annotations" / "f_0000.json").read_text())
    scene = source.load()
    state = frame_state(scene, 0.0, 0)
    view = np.array(frame["camera"]["world_to_camera"])
    claimed = 0
    for b in frame["balloons"]:
        if not b["area"]:
            continue
        outline = silhouette(state, b["index"], scene.balloons.stretch, *size)
        assert outline is not None
        hidden = outline & (ids != b["instance_id"])
        centre = (view @ [*b["position"], 1.0])[2]
        behind = hidden & ((depth == 0) | (depth > centre))
        assert not behind.any(), (b["index"], int(behind.sum()), int(outline.sum()))
        claimed += int(outline.sum())
    assert claimed > 500  # balloons to speak of
