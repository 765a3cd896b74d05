"""Antialiasing: what each option costs per frame and how close it gets to a supersampled picture.

    python benchmarks/antialias.py [--json] [--size 1280x720]

The reference is the same frame rendered at 4× the width and height without antialiasing and
box-filtered down (16 ordered samples per pixel). Error is the mean absolute difference from it in
8-bit steps, over all pixels and over the geometric edges: pixels whose 16 reference samples see
different surfaces (the normals pass varies across them: silhouettes against the sky, balloons in
front of terrain, ridges in front of valleys), where aliasing shows as stair steps.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks.run import scene_at  # noqa: E402
from renderer.frame.state import frame_state  # noqa: E402
from renderer.gl.context import context_info, create_context  # noqa: E402
from renderer.gl.renderer import Renderer  # noqa: E402

OPTIONS = {
    "none": ["output.samples=1", "output.fxaa=false"],
    "fxaa": ["output.samples=1", "output.fxaa=true"],
    "msaa4": ["output.samples=4", "output.fxaa=false"],
    "msaa4+fxaa": ["output.samples=4", "output.fxaa=true"],
}
TIMES = (2.0, 6.0, 9.0)  # scene times of the frames compared and timed


def frames(
    ctx, width: int, height: int, *overrides: str, pass_name: str = "beauty"
) -> tuple[list[np.ndarray], float]:
    renderer = Renderer(ctx, scene_at((width, height), *overrides), pass_name)
    scene = renderer.scene
    renderer.render(frame_state(scene, 0.0))  # warm-up
    pictures, seconds = [], []
    for repeat in range(1 if width * height > 4e6 else 4):  # the big reference: once
        for t in TIMES:
            start = time.perf_counter()
            pixels = renderer.render(frame_state(scene, t))
            seconds.append(time.perf_counter() - start)
            if repeat == 0:
                pictures.append(pixels[..., :3].astype(np.float64))
    del renderer
    ctx.gc()
    return pictures, statistics.median(seconds)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", default="1280x720")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    width, height = map(int, args.size.split("x"))
    ctx = create_context()
    big, _ = frames(ctx, 4 * width, 4 * height, *OPTIONS["none"])
    reference = [b.reshape(height, 4, width, 4, 3).mean(axis=(1, 3)) for b in big]
    normals, _ = frames(ctx, 4 * width, 4 * height, *OPTIONS["none"], pass_name="normals")
    edges = [n.reshape(height, 4, width, 4, 3).std(axis=(1, 3)).max(-1) > 8.0 for n in normals]
    results = {"gl_renderer": context_info(ctx)["renderer"], "size": args.size, "options": {}}
    for name, overrides in OPTIONS.items():
        pictures, ms = frames(ctx, width, height, *overrides)
        error = [np.abs(p - r).mean(-1) for p, r in zip(pictures, reference, strict=True)]
        results["options"][name] = {
            "ms_per_frame": round(ms * 1000, 1),
            "error_all": round(float(np.mean([e.mean() for e in error])), 3),
            "error_edges": round(
                float(np.mean([e[m].mean() for e, m in zip(error, edges, strict=True)])), 3
            ),
        }
    if args.json:
        print(json.dumps(results))
        return
    print(
        f"antialiasing on {results['gl_renderer']} at {args.size} (error: mean |Δ| in 8-bit steps)"
    )
    print(f"  {'option':12s} {'ms/frame':>9s} {'error all':>10s} {'error edges':>12s}")
    for name, r in results["options"].items():
        print(
            f"  {name:12s} {r['ms_per_frame']:9.1f} {r['error_all']:10.3f} {r['error_edges']:12.3f}"
        )


if __name__ == "__main__":
    main()
