"""Golden images: small reference stills of the default scene's passes, a flat map, a high sun and
a crowd, against which every change to the picture is compared.

A still matches its golden image when at most 0.5% of its pixels differ by more than 16 levels in
any channel and the mean difference is under 1 level: an edge pixel that another llvmpipe (or
LLVM) rounds differently passes, a shadow, a colour or a haze that moved does not. On a mismatch
the test writes out/golden-diff/NAME.png (golden | now | difference x8). A change that means to
alter the picture regenerates them, after looking at them: `make goldens`
(`pytest tests/test_golden.py --update-goldens`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from renderer.frame.state import frame_state
from renderer.gl.renderer import PASSES, Renderer
from tests.conftest import tiny

GOLDEN = Path(__file__).parent / "golden"
DIFFS = Path(__file__).parents[1] / "out" / "golden-diff"
SIZE = ("output.width=192", "output.height=108")
TIME = 4.5
PIXEL_LEVELS = 16  # a pixel differs when a channel is off by more than this
PIXEL_SHARE = 0.005  # ... and so may this share of the pixels
MEAN_LEVELS = 1.0  # the mean difference over every channel of every pixel


def flat_map(folder: Path) -> Path:
    path = folder / "flat.png"
    Image.fromarray(np.full((32, 32), 40, np.uint8)).save(path)
    return path


CASES = {
    **{f"default-{p}": ((), p) for p in PASSES},
    "default-fxaa": (("output.fxaa=true",), "beauty"),
    "flat-crowd": (
        (
            "terrain.noise.amplitude=0",
            "balloons.count=60",
            "sun.elevation=25",
            "camera.position=[0,110,-110]",  # looking down on the shadows, away from the sun
            "camera.target=[0,0,-25]",
            "camera.fov=50",
        ),
        None,
    ),
    "high-sun": (("sun.elevation=40",), "beauty"),
    "crowd": (("balloons.count=120",), "beauty"),
}


def still(ctx, name: str, folder: Path) -> np.ndarray:
    overrides, pass_name = CASES[name]
    if name == "flat-crowd":  # its sun-only pass: the balloons' shadows on open ground
        overrides, pass_name = (f"terrain.heightmap={flat_map(folder)}", *overrides), "sun-only"
    scene = tiny(*SIZE, *overrides)
    pixels = Renderer(ctx, scene, pass_name).render(frame_state(scene, TIME, 0))
    return pixels[..., :3].copy()


def mismatch(golden: np.ndarray, now: np.ndarray) -> str | None:
    if golden.shape != now.shape:
        return f"size {now.shape[1]}x{now.shape[0]}, golden {golden.shape[1]}x{golden.shape[0]}"
    diff = np.abs(golden.astype(int) - now.astype(int))
    share = float((diff.max(-1) > PIXEL_LEVELS).mean())
    mean = float(diff.mean())
    if share > PIXEL_SHARE or mean > MEAN_LEVELS:
        return (
            f"{share:.2%} of pixels off by more than {PIXEL_LEVELS} levels (at most"
            f" {PIXEL_SHARE:.1%}), mean difference {mean:.2f} levels (at most {MEAN_LEVELS})"
        )
    return None


def write_diff(name: str, golden: np.ndarray, now: np.ndarray) -> Path:
    DIFFS.mkdir(parents=True, exist_ok=True)
    if golden.shape != now.shape:
        golden = np.zeros_like(now)
    diff = np.clip(np.abs(golden.astype(int) - now.astype(int)) * 8, 0, 255).astype(np.uint8)
    path = DIFFS / f"{name}.png"
    Image.fromarray(np.concatenate([golden, now, diff], axis=1)).save(path)
    return path


@pytest.mark.parametrize("name", sorted(CASES))
def test_still_matches_its_golden_image(ctx, name, tmp_path, request):
    now = still(ctx, name, tmp_path)
    path = GOLDEN / f"{name}.png"
    if request.config.getoption("--update-goldens"):
        GOLDEN.mkdir(exist_ok=True)
        Image.fromarray(now).save(path, optimize=True)
        return
    assert path.exists(), f"{path} missing: make goldens"
    golden = np.asarray(Image.open(path).convert("RGB"))
    problem = mismatch(golden, now)
    if problem:
        pytest.fail(f"{name}: {problem}; see {write_diff(name, golden, now)}")


def test_the_comparison_passes_rounding_and_fails_a_change():
    rng = np.random.default_rng(1)
    golden = rng.integers(0, 256, (108, 192, 3)).astype(np.uint8)
    rounding = np.clip(golden.astype(int) + rng.integers(-1, 2, golden.shape), 0, 255)
    assert mismatch(golden, rounding.astype(np.uint8)) is None
    edges = golden.copy()
    edges[::20, ::20] = 255 - edges[::20, ::20]  # 0.25% of the pixels, far off
    assert mismatch(golden, edges) is None
    shadow = golden.copy()
    shadow[40:60, 50:90] //= 2  # a shadow that moved: 4% of the pixels
    assert "of pixels off" in mismatch(golden, shadow)
    tint = np.clip(golden.astype(int) + 3, 0, 255).astype(np.uint8)  # the whole frame warmer
    assert "mean difference" in mismatch(golden, tint)
