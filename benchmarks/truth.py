"""What the ground truth costs: frames a second of the picture alone, of every ground-truth pass
(one G-buffer draw, the passes worked out and encoded as their files), and of both.

    python benchmarks/truth.py [--json] [--size 1280x720] [--frames 12] [--reps 3]

In one process, the default scene, nothing written to disk: render + readback for the beauty
pass; for the ground truth, the draw, the readback, every pass (depth, instance, normals, flow,
annotations) and their encoding (16-bit PNGs, each frame's annotation JSON). Each repetition
measures the two in turn; medians.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks.run import scene_at  # noqa: E402
from renderer.frame.annotations import frame_record  # noqa: E402
from renderer.frame.ground_truth import channel_slices  # noqa: E402
from renderer.frame.passes import TRUTHS  # noqa: E402
from renderer.frame.state import frame_state  # noqa: E402
from renderer.gl.context import create_context  # noqa: E402
from renderer.gl.renderer import Renderer  # noqa: E402
from renderer.gl.truth import TruthRenderer  # noqa: E402
from renderer.output.png16 import encode_png16  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", default="1280x720")
    parser.add_argument("--frames", type=int, default=12)
    parser.add_argument("--reps", type=int, default=3)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    scene = scene_at(tuple(map(int, args.size.split("x"))))
    ctx = create_context()
    beauty, truth = Renderer(ctx, scene), TruthRenderer(ctx, scene, TRUTHS)
    slices, stretch = channel_slices(TRUTHS), scene.balloons.stretch
    states = [frame_state(scene, scene.frame_time(k), k) for k in range(args.frames)]
    beauty.render(states[0]), truth.render(states[0])  # warm-up: shaders, textures

    def picture() -> None:
        for state in states:
            beauty.render(state)

    def ground_truth() -> None:
        for state in states:
            values = truth.render(state)
            for name, where in slices.items():
                if name == "annotations":
                    json.dumps(frame_record(values[..., where][..., 0], state, stretch))
                else:
                    v = values[..., where]
                    encode_png16(v[..., 0] if v.shape[2] == 1 else v)

    seconds: dict[str, list[float]] = {"beauty": [], "truth": []}
    for _ in range(args.reps):
        for key, run in (("beauty", picture), ("truth", ground_truth)):
            start = time.perf_counter()
            run()
            seconds[key].append(time.perf_counter() - start)
    b, t = (statistics.median(seconds[k]) / args.frames for k in ("beauty", "truth"))
    results = {
        "size": args.size,
        "beauty_fps": round(1 / b, 2),
        "truth_fps": round(1 / t, 2),
        "beauty_and_truth_fps": round(1 / (b + t), 2),
        "truth_over_beauty": round(t / b, 2),
    }
    print(json.dumps(results) if args.json else "\n".join(f"{k}: {v}" for k, v in results.items()))


if __name__ == "__main__":
    main()
