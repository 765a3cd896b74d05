"""Regenerate the README's pictures: a still of the default scene and a row of the debug passes.

python docs/make_docs.py      (or: make docs)
"""

from __future__ import annotations

import sys
from pathlib import Path

from PIL import Image, ImageDraw

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

from renderer.gl.context import create_context  # noqa: E402
from renderer.gl.renderer import PASSES, Renderer  # noqa: E402
from renderer.load import load_scene  # noqa: E402
from renderer.motion import frame_state  # noqa: E402
from renderer.resources import DEFAULT_SCENE  # noqa: E402

TIME = 4.0


def still(ctx, size: str, pass_name: str = "beauty") -> Image.Image:
    width, height = size.split("x")
    scene = load_scene(DEFAULT_SCENE, [f"output.width={width}", f"output.height={height}"])
    pixels = Renderer(ctx, scene, pass_name).render(frame_state(scene, TIME))
    return Image.fromarray(pixels[..., :3].copy())


def main() -> None:
    ctx = create_context()
    still(ctx, "960x540").save(HERE / "still.png", optimize=True)
    cells = [still(ctx, "320x180", name) for name in PASSES]
    sheet = Image.new("RGB", (3 * 320, 2 * 198), (24, 24, 28))
    draw = ImageDraw.Draw(sheet)
    for i, (name, cell) in enumerate(zip(PASSES, cells, strict=True)):
        x, y = (i % 3) * 320, (i // 3) * 198
        sheet.paste(cell, (x, y + 18))
        draw.text((x + 6, y + 3), name, fill=(235, 235, 235))
    sheet.save(HERE / "passes.png", optimize=True)


if __name__ == "__main__":
    main()
