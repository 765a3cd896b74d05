"""A/B of frame variants inside one process, their frames interleaved: the way to compare on a
machine whose speed drifts by tens of percent within minutes (separate runs, or even separate
processes one after the other, then measure the drift). Each variant is a scene (overrides) or
a version of one GLSL file (shaders are read when a renderer is built); per drawable stage,
medians of wall and process CPU time (the render thread and llvmpipe's).

    python benchmarks/ab.py [--size WxH] [--reps N] VARIANT VARIANT ...

A VARIANT is `name=KEY=VALUE KEY=VALUE…` (scene overrides; `name=` alone: the scene as it is)
or `name@glsl/FILE.glsl:PATH` (the renderer built with PATH's text in place of glsl/FILE.glsl,
restored afterwards). Options after `--` are overrides for every variant, e.g.
`-- balloons.count=100`. The last frames of the first two variants are compared (max 8-bit
difference), and a variant built first tends to run a few percent faster: swap the order once.
"""

from __future__ import annotations

import argparse
import collections
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from renderer.frame.state import frame_state  # noqa: E402
from renderer.gl.context import create_context  # noqa: E402
from renderer.gl.renderer import Renderer  # noqa: E402
from renderer.resources import DEFAULT_SCENE  # noqa: E402
from renderer.scene.load import load_scene  # noqa: E402

Times = dict[tuple[str, str], list[tuple[float, float]]]


def timed(ctx, times: Times, key: tuple[str, str], draw: Callable) -> Callable:
    """`draw`, finished before and after, its wall and CPU seconds appended to times[key]."""

    def run(*args, **kwargs):
        ctx.finish()
        wall, cpu = time.perf_counter(), time.process_time()
        out = draw(*args, **kwargs)
        ctx.finish()
        times[key].append((time.perf_counter() - wall, time.process_time() - cpu))
        return out

    return run


def build(ctx, spec: str, size: tuple[int, int], common: list[str], times: Times):
    """The variant's name and renderer, its stages wrapped in timers."""
    overrides = [f"output.width={size[0]}", f"output.height={size[1]}", *common]
    if "@" in spec:
        name, _, swap = spec.partition("@")
        target, _, source = swap.partition(":")
        path = ROOT / target
        kept = path.read_text()
        try:
            path.write_text(Path(source).read_text())
            scene = load_scene(DEFAULT_SCENE, overrides)
            renderer = Renderer(ctx, scene)
            renderer.render(frame_state(scene, 0.0, 0))  # compiled while the swap is in place
        finally:
            path.write_text(kept)
    else:
        name, _, extra = spec.partition("=")
        scene = load_scene(DEFAULT_SCENE, [*overrides, *extra.split()])
        renderer = Renderer(ctx, scene)
        renderer.render(frame_state(scene, 0.0, 0))
    stages = [*renderer.surfaces, *([renderer.lighting] if renderer.lighting else [])]
    for i, drawable in enumerate([*stages, *renderer.backdrop]):
        key = (name, f"{i}:{type(drawable).__name__}")
        drawable.draw = timed(ctx, times, key, drawable.draw)
    renderer.render = timed(ctx, times, (name, "frame"), renderer.render)
    return name, renderer


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", default="1280x720")
    parser.add_argument("--reps", type=int, default=5)
    parser.add_argument("variants", nargs="+")
    argv, common = sys.argv[1:], []
    if "--" in argv:
        argv, common = argv[: argv.index("--")], argv[argv.index("--") + 1 :]
    args = parser.parse_args(argv)
    size = tuple(int(v) for v in args.size.split("x"))
    ctx, times = create_context(), collections.defaultdict(list)
    variants = [build(ctx, spec, size, common, times) for spec in args.variants]
    last = {}
    for rep in range(args.reps):
        for name, renderer in variants:
            scene = renderer.scene
            frame = 7 + rep * 13
            last[name] = renderer.render(frame_state(scene, scene.frame_time(frame), frame)).copy()
    if len(variants) > 1:
        a, b = (last[name].astype(int) for name, _ in variants[:2])
        print(f"last frames: max difference {np.abs(a - b).max()} steps")
    for name, _ in variants:
        cells = []
        for (variant, stage), samples in times.items():
            if variant == name:
                wall = statistics.median(w for w, _ in samples) * 1000
                cpu = statistics.median(c for _, c in samples) * 1000
                cells.append(f"{stage} {wall:.0f}/{cpu:.0f}")
        print(f"{name:12s} ms wall/cpu: " + "  ".join(cells))


if __name__ == "__main__":
    main()
