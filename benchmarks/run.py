"""cappa's speed and memory benchmark: medians over repetitions, ratios measured in one run.

    python benchmarks/run.py [--quick] [--json]

Keys: render_fps, encode_fps (per preset), e2e_fps, e2e_efficiency, e2e_over_render,
first_frame_s, fps_by_balloons (8/100/1000), peak_rss_mb (60/600 frames). --quick uses a small
frame and few frames so it finishes in a couple of minutes on a 2-core CPU machine.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from renderer.gl.context import context_info, create_context  # noqa: E402
from renderer.gl.renderer import Renderer  # noqa: E402
from renderer.load import load_scene  # noqa: E402
from renderer.motion import frame_state  # noqa: E402
from renderer.resources import DEFAULT_SCENE  # noqa: E402
from renderer.sinks import Mp4Sink  # noqa: E402

PRESETS = ("ultrafast", "veryfast", "medium")


def scene_at(size: tuple[int, int], *overrides: str):
    w, h = size
    return load_scene(DEFAULT_SCENE, [f"output.width={w}", f"output.height={h}", *overrides])


def median_of(reps: int, measure) -> float:
    return statistics.median(measure() for _ in range(reps))


def render_seconds(ctx, scene, frames: int) -> tuple[float, list[np.ndarray]]:
    renderer = Renderer(ctx, scene)
    renderer.render(frame_state(scene, 0.0, 0))  # warm-up: shader and texture upload
    kept = []
    start = time.perf_counter()
    for i in range(frames):
        pixels = renderer.render(frame_state(scene, scene.frame_time(i), i))
        if len(kept) < frames:
            kept.append(pixels.copy())
    return time.perf_counter() - start, kept


def encode_seconds(frames: list[np.ndarray], fps: float, preset: str) -> float:
    h, w = frames[0].shape[:2]
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        sink = Mp4Sink(Path(tmp) / "e.mp4", w, h, fps, 20, preset)
        for i, f in enumerate(frames):
            sink.write(i, f)
        sink.close()
        return time.perf_counter() - start


def cappa_render(size: tuple[int, int], frames: int, output: str, *extra: str) -> list[str]:
    """The real `cappa render` command line, as a user runs it."""
    return [
        sys.executable,
        "-m",
        "cli.main",
        "render",
        str(DEFAULT_SCENE),
        "--size",
        f"{size[0]}x{size[1]}",
        "--frames",
        str(frames),
        "-o",
        output,
        "--quiet",
        *extra,
    ]


def e2e_seconds(size: tuple[int, int], frames: int) -> float:
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        subprocess.run(
            cappa_render(size, frames, f"{tmp}/v.mp4"),
            check=True,
            cwd=ROOT,
        )
        return time.perf_counter() - start


def first_frame_seconds(size: tuple[int, int]) -> float:
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        process = subprocess.Popen(
            cappa_render(size, 3, f"{tmp}/f_####.png"),
            cwd=ROOT,
        )
        first = Path(tmp) / "f_0000.png"
        while not first.exists() and process.poll() is None:
            time.sleep(0.01)
        elapsed = time.perf_counter() - start
        process.wait()
        return elapsed


def peak_rss_mb(size: tuple[int, int], frames: int) -> float:
    probe = (
        "import resource, subprocess, sys; subprocess.run(sys.argv[1:], check=True); "
        "print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)"
    )
    with tempfile.TemporaryDirectory() as tmp:
        out = subprocess.run(
            [
                sys.executable,
                "-c",
                probe,
                *cappa_render(size, frames, f"{tmp}/v.mp4", "--preset", "ultrafast"),
            ],
            check=True,
            capture_output=True,
            text=True,
            cwd=ROOT,
        )
    return int(out.stdout.strip().splitlines()[-1]) / 1024


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    size = (320, 180) if args.quick else (1280, 720)
    frames = 12 if args.quick else 60
    reps = 3
    ctx = create_context()
    scene = scene_at(size)
    results: dict = {
        "gl_renderer": context_info(ctx)["renderer"],
        "size": f"{size[0]}x{size[1]}",
        "frames": frames,
    }
    render_s = median_of(reps, lambda: render_seconds(ctx, scene, frames)[0])
    _, rendered = render_seconds(ctx, scene, frames)
    results["render_fps"] = frames / render_s
    encode_s = {p: median_of(reps, lambda p=p: encode_seconds(rendered, 30, p)) for p in PRESETS}
    results["encode_fps"] = {p: frames / s for p, s in encode_s.items()}
    e2e_s = median_of(reps, lambda: e2e_seconds(size, frames))
    results["e2e_fps"] = frames / e2e_s
    encode_default = encode_s.get(scene.output.preset, encode_s["veryfast"])
    results["e2e_efficiency"] = (render_s + encode_default) / e2e_s
    results["e2e_over_render"] = render_s / e2e_s
    results["first_frame_s"] = median_of(reps, lambda: first_frame_seconds(size))
    by_count = {}
    for count in (8, 100, 1000):
        n = max(2, frames // (4 if count > 100 else 1))
        crowd = scene_at(size, f"balloons.count={count}")
        by_count[str(count)] = n / median_of(
            1 if count > 100 else reps, lambda c=crowd, n=n: render_seconds(ctx, c, n)[0]
        )
    results["fps_by_balloons"] = by_count
    long = 600 if not args.quick else 240
    results["peak_rss_mb"] = {"60": peak_rss_mb(size, 60), str(long): peak_rss_mb(size, long)}
    if args.json:
        print(json.dumps(results))
        return
    print(f"cappa benchmark on {results['gl_renderer']} at {results['size']}, {frames} frames")
    for key, value in results.items():
        if isinstance(value, dict):
            value = ", ".join(f"{k}: {v:.2f}" for k, v in value.items())
        elif isinstance(value, float):
            value = f"{value:.3f}"
        print(f"  {key:18s} {value}")


if __name__ == "__main__":
    main()
