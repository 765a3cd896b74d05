"""What fixed MP4 segments cost in file size against one continuous encode (same crf, preset).

    python benchmarks/segments.py [--size WxH] [--frames N] [--json]

Each frame of the default scene is rendered once and fed to every encoder at the same time: one
continuous x264 stream and the segmented sinks (output.segment 30, 60, 120 and the clip's
automatic one), so the comparison
sees the same pixels. Prints bytes per variant and the segments' size over the continuous file.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from renderer.batch.jobs import unit_bounds  # noqa: E402
from renderer.frame.state import frame_state  # noqa: E402
from renderer.gl.context import create_context  # noqa: E402
from renderer.gl.renderer import Renderer  # noqa: E402
from renderer.output.sinks import Mp4Sink  # noqa: E402
from renderer.resources import DEFAULT_SCENE  # noqa: E402
from renderer.scene.load import load_scene  # noqa: E402

SEGMENTS = (30, 60, 120)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--size", default="1280x720")
    parser.add_argument("--frames", type=int, default=300)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    w, h = map(int, args.size.split("x"))
    size = [f"output.width={w}", f"output.height={h}", f"output.frames={args.frames}"]
    scene = load_scene(DEFAULT_SCENE, size)
    o, frames = scene.output, range(args.frames)
    with tempfile.TemporaryDirectory() as tmp:
        starts = {"continuous": [0]} | {
            f"segment {s}": unit_bounds(frames, s)[:-1]
            for s in sorted({*SEGMENTS, o.segment_frames})
        }
        sinks = {
            name: Mp4Sink(Path(tmp) / f"{i}.mp4", w, h, o.fps, o.crf, o.preset, at)
            for i, (name, at) in enumerate(starts.items())
        }
        renderer = Renderer(create_context(), scene)
        for k in frames:
            pixels = renderer.render(frame_state(scene, scene.frame_time(k), k))
            for sink in sinks.values():
                sink.write(k, pixels)
        for sink in sinks.values():
            sink.close()
        sizes = {name: sink.path.stat().st_size for name, sink in sinks.items()}
    base = sizes["continuous"]
    result = {
        "size": args.size, "frames": args.frames, "crf": o.crf, "preset": o.preset,
        "bytes": sizes,
        "over_continuous_pct": {n: round(100 * (b / base - 1), 1) for n, b in sizes.items()},
    }  # fmt: skip
    if args.json:
        print(json.dumps(result))
        return
    for name, size in sizes.items():
        print(f"{name:>12}: {size / 1e6:7.3f} MB  {result['over_continuous_pct'][name]:+5.1f}%")


if __name__ == "__main__":
    main()
