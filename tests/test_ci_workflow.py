"""The GitHub Actions workflow of docs/batch.md, run end to end as its jobs would, at a tiny size.

Its `plan`, `render` and `join` steps are read from the page's YAML and run in a scratch folder
(a `scenes/` link, as in a checkout): the variants listed as JSON, each rendered from its entry in
4 shards, one shard's artifact missed (the join refuses, writing nothing), that job re-run, and
the parts joined: the same bytes as one process rendering the variant.

The matrix's jobs run at once, as CI runs them: the 4 shards of a clip and the one process to
compare them with (both clips' plans too).
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import shlex
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).parents[1]
# tiny, a draft (the shared overrides each listed entry must carry), so that it runs in seconds
TINY = [
    "--size",
    "64x36",
    "output.samples=1",
    "output.fxaa=false",
    "balloons.count=2",
    *(f"look.{k}=false" for k in ("terrain_shadows", "balloon_shadows", "occlusion", "detail")),
]
WORKFLOW = yaml.safe_load(
    re.search(r"```yaml\n(.*?)```", (ROOT / "docs" / "batch.md").read_text(), re.S).group(1)
)["jobs"]


def _run_of(job: str, step: int = -1) -> str:
    runs = [s["run"] for s in WORKFLOW[job]["steps"] if "run" in s and s["run"] != "make setup"]
    return runs[step]


def _bash(line: str, cwd: Path) -> subprocess.CompletedProcess:
    code = line.replace(".venv/bin/cappa", "cappa").replace("cappa ", '"$PYTHON" -m cli.main ')
    env = {**os.environ, "PYTHON": sys.executable, "PYTHONPATH": str(ROOT)}
    return subprocess.run(["bash", "-c", code], cwd=cwd, env=env, capture_output=True, text=True,
                          timeout=300)  # fmt: skip


def _sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.mark.cli
def test_the_readme_ci_workflow_shards_joins_refuses_a_missed_part_and_resumes(tmp_path):
    (tmp_path / "scenes").symlink_to(ROOT / "scenes")
    listing = re.search(r"\$\((.*)\)", _run_of("plan"), re.S).group(1)  # the variants' list
    assert "--list --json" in listing
    render_step = _run_of("render")
    assert WORKFLOW["render"]["strategy"]["matrix"]["shard"] == [1, 2, 3, 4]
    join_step = _run_of("join")

    def plan(*more: str) -> list[dict]:
        result = _bash(f"{listing} {shlex.join([*TINY, *more])}", tmp_path)
        assert result.returncode == 0, result.stderr
        return json.loads(result.stdout)

    def render(variant: dict, shard: int) -> subprocess.CompletedProcess:
        line = render_step.replace("${{ matrix.variant.command }}", variant["command"])
        result = _bash(line.replace("${{ matrix.shard }}", str(shard)), tmp_path)
        assert result.returncode == 0, result.stderr
        return result

    def join(variant: dict) -> subprocess.CompletedProcess:
        return _bash(join_step.replace("${{ matrix.variant.output }}", variant["output"]), tmp_path)

    def alone(variant: dict, one: Path) -> subprocess.CompletedProcess:
        """The variant in one process, from its entry."""
        argv = [*variant["argv"][1:-2], "--jobs", "1", "-o", str(one)]
        assert variant["argv"][-2:] == ["-o", variant["output"]]
        return _bash(shlex.join(["cappa", *argv]), tmp_path)

    with ThreadPoolExecutor(max_workers=5) as jobs:  # a matrix's jobs run at once
        listed = jobs.submit(plan), jobs.submit(plan, "--frames", "90")
        long_clip = listed[0].result()[1]  # the workflow's 300 frames, its second seed
        short_clip = listed[1].result()[0]  # and a 90-frame clip
        for variant, frames, parts in ((short_clip, 90, [22, 22, 22, 24]),
                                       (long_clip, 300, [74, 74, 74, 78])):  # fmt: skip
            assert f"output.frames={frames}" in variant["overrides"]
            out = tmp_path / variant["output"]
            one = tmp_path / "one" / out.name
            single = jobs.submit(alone, variant, one)
            list(jobs.map(render, [variant] * 4, (1, 2, 3, 4)))  # each asserts its exit 0
            shards = [out.with_name(f"{out.stem}.part{i}of4.mp4") for i in (1, 2, 3, 4)]
            records = [json.loads(Path(f"{p}.json").read_text()) for p in shards]
            assert [r["frames"]["count"] for r in records] == parts  # as even as segments allow
            assert not any(r["complete"] for r in records)  # a shard is never the clip

            missed = shards[2].rename(tmp_path / "missed.mp4")  # one artifact did not download
            refused = join(variant)
            first, last = records[2]["frames"]["first"], records[2]["frames"]["last"]
            assert refused.returncode == 2, refused.stderr
            assert f"frames {first}-{last} of the clip are missing" in refused.stderr, (
                refused.stderr
            )
            assert not out.exists() and not Path(f"{out}.json").exists()  # nothing written
            missed.rename(shards[2])
            again = render(variant, 3)  # the job re-run, --resume: its part is whole already
            assert "up to date" in again.stdout, again.stdout
            joined = join(variant)
            assert joined.returncode == 0, joined.stderr
            record = json.loads(Path(f"{out}.json").read_text())
            assert record["complete"] and record["frames"] == {"first": 0, "last": frames - 1,
                                                               "count": frames}  # fmt: skip

            by_one = single.result()
            assert by_one.returncode == 0, by_one.stderr
            assert _sha(out) == _sha(one), variant["label"]
