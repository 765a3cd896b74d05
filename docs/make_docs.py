"""Regenerate the README's pictures: a still of the default scene, the debug passes, the burner
lights alone, the assignment's normals figure (flat | recomputed, under one point light), and an
animated preview of each camera path's example scene (docs/camera_<kind>.gif).

python docs/make_docs.py      (or: make docs)
"""

from __future__ import annotations

import sys
from pathlib import Path

from PIL import Image, ImageDraw

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

from renderer.frame.passes import PASSES  # noqa: E402
from renderer.frame.state import frame_state  # noqa: E402
from renderer.gl.context import create_context  # noqa: E402
from renderer.gl.renderer import Renderer  # noqa: E402
from renderer.resources import DEFAULT_SCENE, SCENES_DIR  # noqa: E402
from renderer.scene.load import load_scene  # noqa: E402

TIME = 4.0
CAMERA_SCENES = ("orbit", "dolly", "follow", "keyframes")
PREVIEW = ("output.width=256", "output.height=144")
PREVIEW_FRAMES = 24  # spread over the whole clip, shown at 8 a second


NO_CHIMNEYS = "look.chimneys=false"
# One balloon low over the valley, its light the only one: the normals figure.
ONE_LIGHT = [
    "balloons.count=1",
    "balloons.physics.count=0",
    "balloons.waypoints.every=0",
    "balloons.center=[0, 50]",
    "balloons.height=[24, 24]",
    "balloons.radius=[0.001, 0.001]",
    "balloons.bob_amplitude=[0, 0]",
    "balloons.light.intensity=[5, 5]",
    "balloons.light.colors=[[1.0, 0.62, 0.3]]",
    "camera={position: [0, 29, 24], target: [0, 14, 52], fov: 55}",
]


def still(ctx, size: str, pass_name: str = "beauty", overrides=()) -> Image.Image:
    width, height = size.split("x")
    sized = [f"output.width={width}", f"output.height={height}", *overrides]
    scene = load_scene(DEFAULT_SCENE, sized)
    pixels = Renderer(ctx, scene, pass_name).render(frame_state(scene, TIME))
    return Image.fromarray(pixels[..., :3].copy())


def labelled(cells: list[Image.Image], names: list[str], columns: int) -> Image.Image:
    """Cells in a grid, each with its name above it."""
    w, h = cells[0].size
    rows = -(-len(cells) // columns)
    sheet = Image.new("RGB", (columns * w, rows * (h + 18)), (24, 24, 28))
    draw = ImageDraw.Draw(sheet)
    for i, (name, cell) in enumerate(zip(names, cells, strict=True)):
        x, y = (i % columns) * w, (i // columns) * (h + 18)
        sheet.paste(cell, (x, y + 18))
        draw.text((x + 6, y + 3), name, fill=(235, 235, 235))
    return sheet


def main() -> None:
    ctx = create_context()
    still(ctx, "960x540").save(HERE / "still.png", optimize=True)
    cells = [still(ctx, "320x180", name) for name in PASSES]
    labelled(cells, list(PASSES), 3).save(HERE / "passes.png", optimize=True)
    still(ctx, "960x540", "points-only").save(HERE / "points.png", optimize=True)
    normals = [
        # The terrain's own normals: the chimneys (their own meshes) would only stand in front.
        still(ctx, "480x270", "points-only", [*ONE_LIGHT, f"terrain.normals={kind}", NO_CHIMNEYS])
        for kind in ("flat", "recomputed")
    ]
    names = ["terrain.normals: flat (0, 1, 0)", "terrain.normals: recomputed"]
    labelled(normals, names, 2).save(HERE / "normals.png", optimize=True)
    for name in CAMERA_SCENES:
        first, *rest = preview(ctx, name)
        first.save(HERE / f"camera_{name}.gif", save_all=True, append_images=rest,
                   duration=125, loop=0, optimize=True)  # fmt: skip


def preview(ctx, name: str) -> list[Image.Image]:
    """The camera scene's clip, PREVIEW_FRAMES frames of it from its first to its last."""
    scene = load_scene(SCENES_DIR / f"{name}.yaml", PREVIEW)
    renderer = Renderer(ctx, scene)
    last = scene.output.frames - 1
    frames = []
    for k in [round(i * last / (PREVIEW_FRAMES - 1)) for i in range(PREVIEW_FRAMES)]:
        pixels = renderer.render(frame_state(scene, scene.frame_time(k), k))
        frames.append(Image.fromarray(pixels[..., :3].copy()).quantize(128))
    return frames


if __name__ == "__main__":
    main()
