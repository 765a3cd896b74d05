"""Seeking the physics balloon: `cappa state --time 3000` against `--time 1`, in one run.

    python benchmarks/seek.py [--json] [--runs 3]

Each run starts both commands as a user would (a fresh process: imports, scene, height map), in
turn, and takes the wall time, user CPU and peak RSS; the medians and their ratio are printed.
The target: t = 3000 within a few times the cost of t = 1, the memory flat. Also the integrator
alone, steps per second, against the plain one (tests/test_physics.py's oracle).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def state(t: float) -> tuple[float, float, float]:
    """(wall s, user+sys CPU s, peak RSS MB) of one `cappa state --time t`."""
    started = time.perf_counter()
    child = subprocess.Popen(
        [sys.executable, "-m", "cli.main", "state", "scenes/cappadocia.yaml", "--time", str(t)],
        cwd=ROOT, env={**os.environ, "PYTHONPATH": str(ROOT)}, stdout=subprocess.DEVNULL,
    )  # fmt: skip
    _, status, usage = os.wait4(child.pid, 0)  # this child's own resource usage
    wall = time.perf_counter() - started
    child.returncode = os.waitstatus_to_exitcode(status)
    if child.returncode:
        raise SystemExit(f"cappa state --time {t} failed ({child.returncode})")
    return wall, usage.ru_utime + usage.ru_stime, usage.ru_maxrss / 1024


def steps_per_second(seconds: float = 30.0) -> tuple[float, float]:
    from renderer.frame.motion import PHYSICS_DT, PhysicsMotion, fleet
    from renderer.scene.load import load_scene
    from tests.test_physics import ReferenceTrack

    scene = load_scene(ROOT / "scenes/cappadocia.yaml")
    rates = []
    for make in (lambda tr: tr, ReferenceTrack):
        fleet.cache_clear()
        track = make(fleet(scene).group(PhysicsMotion).tracks[0])
        started = time.process_time()
        track.state(seconds)
        rates.append(seconds / PHYSICS_DT / (time.process_time() - started))
    return rates[0], rates[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    near, far = [], []
    for _ in range(args.runs):
        near.append(state(1.0))
        far.append(state(3000.0))
    med = [[statistics.median(r[i] for r in runs) for i in range(3)] for runs in (near, far)]
    new, old = steps_per_second()
    report = {
        "t1": dict(zip(("wall_s", "cpu_s", "rss_mb"), med[0], strict=True)),
        "t3000": dict(zip(("wall_s", "cpu_s", "rss_mb"), med[1], strict=True)),
        "cpu_ratio": med[1][1] / med[0][1],
        "steps_per_s": new,
        "original_steps_per_s": old,
    }
    if args.json:
        print(json.dumps(report))
        return
    print(f"state --time 1:    {med[0][0]:.2f} s wall, {med[0][1]:.2f} s CPU, {med[0][2]:.0f} MB")
    print(f"state --time 3000: {med[1][0]:.2f} s wall, {med[1][1]:.2f} s CPU, {med[1][2]:.0f} MB")
    print(f"CPU ratio {report['cpu_ratio']:.1f}x; integrator {new:,.0f} steps/s (was {old:,.0f})")


if __name__ == "__main__":
    main()
