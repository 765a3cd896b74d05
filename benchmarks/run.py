"""cappa's speed and memory benchmark: medians over repetitions, ratios measured in one run.

    python benchmarks/run.py [--quick] [--json] [--size WxH] [--frames N] [--reps N]

Keys: gl_renderer, render_fps, encode (per preset: fps, MB, PSNR), encode_fps, e2e_fps,
e2e_fps_one_process, e2e_efficiency, e2e_over_render, e2e_over_encode (the GPU criterion),
first_frame_s (a second run of the scene: cappa's cache warm), first_frame_cold_s (its cache
empty), look_cost (each look.* feature: frame time with it / without it), fps_by_balloons
(8/100/1000), frame_time_vs_8, culled_vs_exact_max_steps (the largest 8-bit difference between a
frame as rendered and one summing every light at every fragment, 100/1000 balloons), peak_rss_mb
(60/600 frames), moving_camera_cost (each camera path's frame time over fixed cameras' at its
own poses, interleaved). Everything at the
default scene's settings (1280×720, its 300 frames, its encoder) unless a key says otherwise.
Render-only and end-to-end runs are interleaved so that a slow minute of a shared machine hits
both alike. --quick: 320×180 and fewer frames, a smoke test of the benchmark itself. --frames and
--reps shorten the clip and the repetitions where a slow machine would take an hour.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from renderer.frame.state import frame_state  # noqa: E402
from renderer.gl.context import context_info, create_context  # noqa: E402
from renderer.gl.renderer import Renderer  # noqa: E402
from renderer.output.sinks import Mp4Sink  # noqa: E402
from renderer.resources import DEFAULT_SCENE  # noqa: E402
from renderer.scene.load import load_scene  # noqa: E402

PRESETS = ("ultrafast", "superfast", "veryfast", "faster", "fast", "medium")


def scene_at(size: tuple[int, int], *overrides: str):
    w, h = size
    return load_scene(DEFAULT_SCENE, [f"output.width={w}", f"output.height={h}", *overrides])


def render_seconds(ctx, scene, frames: int, keep: bool = False):
    """Render + readback only (one process, frames discarded unless `keep`)."""
    renderer = Renderer(ctx, scene)
    renderer.render(frame_state(scene, 0.0, 0))  # warm-up: shader variants, texture upload
    kept = []
    start = time.perf_counter()
    for i in range(frames):
        pixels = renderer.render(frame_state(scene, scene.frame_time(i), i))
        if keep:
            kept.append(pixels.copy())
    elapsed = time.perf_counter() - start
    del renderer
    ctx.gc()
    return elapsed, kept


def culled_vs_exact_steps(ctx, size, count: int, t: float = 4.0) -> int:
    """The largest difference, in 8-bit steps, between a frame as rendered (lights culled) and
    the same frame summing every light at every fragment."""
    scene = scene_at(size, f"balloons.count={count}")
    state = frame_state(scene, t, 0)
    culled, exact = (Renderer(ctx, scene, cull=c).render(state).astype(int) for c in (True, False))
    ctx.gc()
    return int(np.abs(culled - exact).max())


def encode_seconds(frames: list[np.ndarray], fps: float, preset: str, crf: int, keep: Path = None):
    h, w = frames[0].shape[:2]
    with tempfile.TemporaryDirectory() as tmp:
        path = keep or Path(tmp) / "e.mp4"
        start = time.perf_counter()
        sink = Mp4Sink(path, w, h, fps, crf, preset)
        for i, f in enumerate(frames):
            sink.write(i, f)
        sink.close()
        return time.perf_counter() - start


def psnr(path: Path, frames: list[np.ndarray]) -> float:
    import imageio.v3 as iio

    errors = [
        np.mean((decoded.astype(np.float64) - source[..., :3]) ** 2)
        for decoded, source in zip(iio.imiter(path), frames, strict=True)
    ]
    return float(10 * np.log10(255.0**2 / max(np.mean(errors), 1e-12)))


def cappa_render(size, frames: int, output: str, *extra: str) -> list[str]:
    """The real `cappa render` command line, as a user runs it."""
    return [
        sys.executable, "-m", "cli.main", "render", str(DEFAULT_SCENE),
        "--size", f"{size[0]}x{size[1]}", "--frames", str(frames), "-o", output, "--quiet", *extra,
    ]  # fmt: skip


def e2e_seconds(size, frames: int, *extra: str) -> float:
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        subprocess.run(cappa_render(size, frames, f"{tmp}/v.mp4", *extra), check=True, cwd=ROOT)
        return time.perf_counter() - start


def first_frame_seconds(size, cache: str | None = None) -> float:
    """Process start to the first frame on disk: a PNG sequence's first file appears, whole
    (renamed into place), while the rest still render. Imports, scene, context, textures,
    shaders, the bakes and the first draw all count. `cache`: cappa's cache folder (an empty one
    for a first run: the bakes and the scene's validator made again; Mesa's shader cache is the
    machine's either way)."""
    env = {**os.environ, "CAPPA_CACHE": cache} if cache else None
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        process = subprocess.Popen(cappa_render(size, 3, f"{tmp}/f_####.png"), cwd=ROOT, env=env)
        first = Path(tmp) / "f_0000.png"
        while not first.exists() and process.poll() is None:
            time.sleep(0.005)
        elapsed = time.perf_counter() - start
        if process.wait() != 0 or not first.exists():
            raise RuntimeError(f"cappa render failed (exit {process.returncode})")
        return elapsed


def first_frame_cold_seconds(size) -> float:
    with tempfile.TemporaryDirectory() as cache:
        return first_frame_seconds(size, cache)


def peak_rss_mb(size, frames: int) -> float:
    """The largest resident set of any process of a `cappa render` (main or worker)."""
    probe = (
        "import resource, subprocess, sys; subprocess.run(sys.argv[1:], check=True); "
        "print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)"
    )
    with tempfile.TemporaryDirectory() as tmp:
        command = [sys.executable, "-c", probe, *cappa_render(size, frames, f"{tmp}/v.mp4")]
        out = subprocess.run(command, check=True, capture_output=True, text=True, cwd=ROOT)
    return int(out.stdout.strip().splitlines()[-1]) / 1024


LOOK = ("terrain_shadows", "balloon_shadows", "occlusion", "horizon", "detail", "chimneys")


def look_costs(ctx, size, frames: int, reps: int, say) -> dict:
    """What each `look.*` feature costs: the frame time with everything on over the frame time
    with that one off (1.10: it adds 10%), and with all of them on over all off. Interleaved."""
    variants = {
        "all": (),
        "none": tuple(f"look.{f}=false" for f in LOOK),
        **{f: (f"look.{f}=false",) for f in LOOK},
    }
    seconds = {k: [] for k in variants}
    for _ in range(reps):
        for key, overrides in variants.items():
            seconds[key].append(render_seconds(ctx, scene_at(size, *overrides), frames)[0])
    median = {k: statistics.median(v) for k, v in seconds.items()}
    costs = {f: median["all"] / median[f] for f in LOOK}
    costs["all_over_none"] = median["all"] / median["none"]
    say(f"  look costs: {costs}")
    return costs


CAMERA_PATHS = {
    "orbit": "camera.orbit={}",
    "follow": "camera.follow={balloon: 3}",
    "keyframes": "camera.keyframes=[{time: 0, position: [-70, 30, -90], target: [0, 25, 0]},"
    " {time: 10, position: [45, 60, -40], target: [0, 20, 10]}]",
}


def moving_camera_costs(ctx, size, frames: int, reps: int, say) -> dict:
    """Each camera path's frame time over that of fixed cameras at the path's own poses (every
    third frame's, each held for three frames): what moving costs, the views being the same
    (1.0: nothing). Interleaved."""
    seconds: dict[str, list[float]] = {}
    for _ in range(reps):
        for key, path in CAMERA_PATHS.items():
            moving = scene_at(size, path)
            seconds.setdefault(key, []).append(render_seconds(ctx, moving, frames)[0])
            held = 0.0
            for k in range(0, frames, 3):
                cam = frame_state(moving, moving.frame_time(k), k).camera
                fixed = (
                    f"camera={{position: {cam.position.tolist()}, target: {cam.target.tolist()},"
                    f" fov: {cam.fov}}}"
                )
                held += render_seconds(ctx, scene_at(size, fixed), 3)[0]
            seconds.setdefault(f"{key} fixed", []).append(held)
    median = {k: statistics.median(v) for k, v in seconds.items()}
    costs = {k: median[k] / median[f"{k} fixed"] for k in CAMERA_PATHS}
    say(f"  moving camera costs: {costs}")
    return costs


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--size", help="WxH (default 1280x720; --quick: 320x180)")
    parser.add_argument("--frames", type=int, help="the clip's length (default the scene's)")
    parser.add_argument("--reps", type=int, help="repetitions of each timing (default 5 and 3)")
    args = parser.parse_args()
    size = tuple(map(int, args.size.split("x"))) if args.size else None
    size = size or ((320, 180) if args.quick else (1280, 720))
    reps = args.reps or 3
    ctx = create_context()
    scene = scene_at(size)
    frames = args.frames or (60 if args.quick else scene.output.frames)
    say = (lambda *a: None) if args.json else (lambda *a: print(*a, file=sys.stderr, flush=True))
    results: dict = {
        "gl_renderer": context_info(ctx)["renderer"],
        "cpu_cores": os.cpu_count(),
        "size": f"{size[0]}x{size[1]}",
        "frames": frames,
        "preset": scene.output.preset,
        "crf": scene.output.crf,
    }
    say(f"benchmark on {results['gl_renderer']}, {results['size']}, {frames} frames")

    render_s, e2e_s, e2e_one_s = [], [], []
    # Interleaved, so drifts of a shared machine hit all three alike; five repetitions, as a
    # single one of these swings by ±10% on a shared VM.
    for rep in range(args.reps or (5 if not args.quick else reps)):
        render_s.append(render_seconds(ctx, scene, frames)[0])
        e2e_s.append(e2e_seconds(size, frames))
        e2e_one_s.append(e2e_seconds(size, frames, "--jobs", "1"))
        last = f"render {render_s[-1]:.1f}s, e2e {e2e_s[-1]:.1f}s, one process {e2e_one_s[-1]:.1f}s"
        say(f"  rep {rep + 1}: {last}")
    render, e2e, e2e_one = map(statistics.median, (render_s, e2e_s, e2e_one_s))
    results["render_fps"] = frames / render

    _, rendered = render_seconds(ctx, scene, min(frames, 120), keep=True)
    results["encode"] = {}
    for preset in PRESETS:
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "e.mp4"
            seconds = statistics.median(
                encode_seconds(rendered, scene.output.fps, preset, scene.output.crf, path)
                for _ in range(reps)
            )
            results["encode"][preset] = {
                "fps": len(rendered) / seconds,
                "mb_per_min": path.stat().st_size / 1e6 * (60 * scene.output.fps) / len(rendered),
                "psnr_db": psnr(path, rendered),
            }
        say(f"  encode {preset}: {results['encode'][preset]}")
    results["encode_fps"] = {p: r["fps"] for p, r in results["encode"].items()}
    del rendered
    encode = frames / results["encode_fps"][scene.output.preset]
    results["e2e_fps"] = frames / e2e
    results["e2e_fps_one_process"] = frames / e2e_one
    results["e2e_efficiency"] = (render + encode) / e2e
    results["e2e_over_render"] = render / e2e
    # Where rendering is cheap (a GPU), the encoder sets the pace: 1 / 1.15 = 0.87 or more
    # means the end-to-end time is within 15% of the encoder-only time.
    results["e2e_over_encode"] = encode / e2e

    first_frame_seconds(size)  # the cache warm for this scene and code, as from a second run on
    results["first_frame_s"] = statistics.median(first_frame_seconds(size) for _ in range(5))
    results["first_frame_cold_s"] = statistics.median(
        first_frame_cold_seconds(size) for _ in range(reps)
    )
    results["look_cost"] = look_costs(ctx, size, 10 if args.quick else 20, reps, say)
    results["moving_camera_cost"] = moving_camera_costs(
        ctx, size, 10 if args.quick else 30, reps, say
    )
    by_count = {}
    for count, n in ((8, 20), (100, 10), (1000, 5)):
        crowd = scene_at(size, f"balloons.count={count}")
        by_count[str(count)] = n / statistics.median(
            render_seconds(ctx, crowd, n)[0] for _ in range(reps)
        )
        say(f"  {count} balloons: {by_count[str(count)]:.3f} fps")
    results["fps_by_balloons"] = by_count
    results["frame_time_vs_8"] = {k: by_count["8"] / v for k, v in by_count.items()}
    results["culled_vs_exact_max_steps"] = {
        str(n): culled_vs_exact_steps(ctx, size, n) for n in (100, 1000)
    }
    say(f"  culled vs exact, steps: {results['culled_vs_exact_max_steps']}")
    short, long = (30, 300) if args.quick else (60, 600)
    results["peak_rss_mb"] = {
        str(short): peak_rss_mb(size, short),
        str(long): peak_rss_mb(size, long),
    }
    if args.json:
        print(json.dumps(results))
        return
    print(f"cappa benchmark on {results['gl_renderer']} ({results['cpu_cores']} cores)")
    for key, value in results.items():
        if key == "encode":
            continue
        if isinstance(value, dict):
            value = ", ".join(f"{k}: {v:.3g}" for k, v in value.items())
        elif isinstance(value, float):
            value = f"{value:.3f}"
        print(f"  {key:20s} {value}")
    print(f"  encoder (crf {scene.output.crf}):")
    for preset, r in results["encode"].items():
        rate = f"{r['mb_per_min']:7.2f} MB/min"
        print(f"    {preset:10s} {r['fps']:7.1f} fps {rate} {r['psnr_db']:6.2f} dB")


if __name__ == "__main__":
    main()
