"""PNG sequences: how fast and how big each zlib level is, one thread and two.

    python benchmarks/png.py [--json] [--size 1280x720]

Frames of the default scene are encoded with Pillow at each level: frames/s on one thread, on two
threads (zlib releases the GIL, so PNG writers run in parallel), and MB per frame.
"""

from __future__ import annotations

import argparse
import io
import json
import statistics
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
from PIL import Image

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks.run import render_seconds, scene_at  # noqa: E402
from renderer.gl.context import create_context  # noqa: E402

LEVELS = (0, 1, 3, 6)


def encode(frame: np.ndarray, level: int) -> int:
    buffer = io.BytesIO()
    Image.fromarray(np.ascontiguousarray(frame[..., :3])).save(
        buffer, format="PNG", compress_level=level
    )
    return buffer.tell()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", default="1280x720")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    size = tuple(map(int, args.size.split("x")))
    _, frames = render_seconds(create_context(), scene_at(size), 12, keep=True)
    results = {}
    for level in LEVELS:
        start = time.perf_counter()
        sizes = [encode(f, level) for f in frames]
        one = len(frames) / (time.perf_counter() - start)
        with ThreadPoolExecutor(2) as pool:
            start = time.perf_counter()
            list(pool.map(lambda f, lv=level: encode(f, lv), frames))
            two = len(frames) / (time.perf_counter() - start)
        results[str(level)] = {
            "fps_1_thread": round(one, 2),
            "fps_2_threads": round(two, 2),
            "mb_per_frame": round(statistics.mean(sizes) / 1e6, 3),
        }
    if args.json:
        print(json.dumps(results))
        return
    print(f"PNG at {args.size} (Pillow, zlib)")
    print(f"  {'level':>5s} {'fps, 1 thread':>14s} {'fps, 2 threads':>15s} {'MB/frame':>9s}")
    for level, r in results.items():
        speed = f"{r['fps_1_thread']:14.2f} {r['fps_2_threads']:15.2f}"
        print(f"  {level:>5s} {speed} {r['mb_per_frame']:9.3f}")


if __name__ == "__main__":
    main()
