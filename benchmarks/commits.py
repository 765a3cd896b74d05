"""A frame's price against another commit's: the same scene rendered by this checkout and by REV
(exported from git into a temporary folder), one process each, alternated ROUNDS times (each
goes first in half of them) so that the machine's drift falls on both alike. Each process
renders a warm-up frame, then FRAMES frames of the clip (render + readback, as
benchmarks/run.py's render_fps); the figure is the median of every frame's seconds over all
rounds, and the ratio is this checkout's over REV's. With --whole, each round runs `cappa render` to
an MP4 in each version instead, process start to exit (the user's end-to-end time), and says
whether the two MP4s are the same bytes.

    python benchmarks/commits.py REV [--size WxH] [--frames N] [--rounds N] [KEY=VALUE ...]

The overrides apply to both (keys REV does not know are refused by its loader).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

# Run in a fresh interpreter with the version's root first on sys.path; prints one JSON list.
_FRAMES = """
import json, sys, time
sys.path.insert(0, sys.argv[1])
from renderer.frame.state import frame_state
from renderer.gl.context import create_context
from renderer.gl.renderer import Renderer
from renderer.resources import DEFAULT_SCENE
from renderer.scene.load import load_scene
frames, overrides = int(sys.argv[2]), sys.argv[3:]
scene = load_scene(DEFAULT_SCENE, overrides)
renderer = Renderer(create_context(), scene)
renderer.render(frame_state(scene, 0.0, 0))
seconds = []
for i in range(frames):
    start = time.perf_counter()
    renderer.render(frame_state(scene, scene.frame_time(i), i))
    seconds.append(time.perf_counter() - start)
print(json.dumps(seconds))
"""


def export(rev: str, into: Path) -> Path:
    """REV's tracked files, as `git archive` gives them, under `into`."""
    archive = subprocess.run(
        ["git", "-C", str(ROOT), "archive", "--format=tar", rev],
        check=True,
        capture_output=True,
    ).stdout
    into.mkdir()
    with tempfile.TemporaryFile() as tar_file:
        tar_file.write(archive)
        tar_file.seek(0)
        with tarfile.open(fileobj=tar_file) as tar:
            tar.extractall(into, filter="data")
    return into


def frame_seconds(root: Path, frames: int, overrides: list[str]) -> list[float]:
    done = subprocess.run(
        [sys.executable, "-c", _FRAMES, str(root), str(frames), *overrides],
        capture_output=True,
        text=True,
    )
    if done.returncode != 0:
        sys.exit(f"{root}: {done.stderr.strip()}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def whole_process(root: Path, frames: int, overrides: list[str], out: Path) -> float:
    """Seconds of `cappa render` to an MP4, process start to exit, as a user runs it."""
    start = time.perf_counter()
    done = subprocess.run(
        [sys.executable, "-m", "cli.main", "render", "scenes/cappadocia.yaml", "--frames",
         str(frames), *overrides, "-o", str(out), "--quiet"],
        cwd=root, env={**os.environ, "PYTHONPATH": str(root)}, capture_output=True, text=True,
    )  # fmt: skip
    if done.returncode != 0:
        sys.exit(f"{root}: {done.stderr.strip()}")
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("rev", help="the commit to compare with (any git revision)")
    parser.add_argument("--size", default="1280x720")
    parser.add_argument("--frames", type=int, default=20)
    parser.add_argument("--rounds", type=int, default=4, help="even: each goes first as often")
    parser.add_argument(
        "--whole",
        action="store_true",
        help="time whole `cappa render` processes to MP4 (FRAMES frames each), and compare bytes",
    )
    parser.add_argument("overrides", nargs="*", metavar="KEY=VALUE")
    args = parser.parse_args()
    width, height = args.size.split("x")
    overrides = [f"output.width={width}", f"output.height={height}", *args.overrides]
    with tempfile.TemporaryDirectory() as tmp:
        versions = {"this": ROOT, args.rev: export(args.rev, Path(tmp) / "rev")}
        seconds: dict[str, list[float]] = {name: [] for name in versions}
        videos = {name: Path(tmp) / f"{i}.mp4" for i, name in enumerate(versions)}
        for round_ in range(args.rounds):
            # Alternate which goes first: the first of a pair tends to run a little faster.
            order = list(versions) if round_ % 2 == 0 else list(versions)[::-1]
            for name in order:
                if args.whole:
                    took = whole_process(versions[name], args.frames, overrides, videos[name])
                    seconds[name].append(took)
                else:
                    seconds[name] += frame_seconds(versions[name], args.frames, overrides)
        same = args.whole and len({v.read_bytes() for v in videos.values()}) == 1
    medians = {name: statistics.median(s) for name, s in seconds.items()}
    unit = f"s a process of {args.frames} frames" if args.whole else "ms a frame"
    for name, median in medians.items():
        shown = median if args.whole else median * 1000
        print(f"{name:>12}: {shown:7.2f} {unit} (median of {len(seconds[name])})")
    print(f"{'ratio':>12}: {medians['this'] / medians[args.rev]:.3f}x")
    if args.whole:
        print(f"{'same bytes':>12}: {'yes' if same else 'NO: the MP4s differ'}")


if __name__ == "__main__":
    main()
