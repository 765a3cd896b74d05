"""A sweep at a glance: one still per variant in a labelled grid (a PNG)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from renderer.output.commit import claim
from renderer.output.sinks import write_png

LABEL_HEIGHT = 22
GAP = 4
BACKGROUND = (18, 18, 22)


def _font(size: int) -> ImageFont.FreeTypeFont | ImageFont.ImageFont:
    try:
        return ImageFont.load_default(size=size)  # a scalable font where FreeType is available
    except (TypeError, OSError):
        return ImageFont.load_default()


def contact_sheet(
    cells: list[tuple[str, np.ndarray | None]], path: Path, columns: int | None = None
) -> tuple[int, int]:
    """Write the grid to `path`; a cell without a picture (a failed variant) is drawn empty with its
    label. Returns (columns, rows)."""
    if not cells:
        raise ValueError("a contact sheet needs at least one cell")
    pictures = [p for _, p in cells if p is not None]
    cell_w, cell_h = (pictures[0].shape[1], pictures[0].shape[0]) if pictures else (320, 180)
    columns = columns or max(1, min(len(cells), math.ceil(math.sqrt(len(cells) * 9 / 16 * 1.3))))
    rows = math.ceil(len(cells) / columns)
    width = columns * cell_w + (columns + 1) * GAP
    height = rows * (cell_h + LABEL_HEIGHT) + (rows + 1) * GAP
    sheet = Image.new("RGB", (width, height), BACKGROUND)
    draw = ImageDraw.Draw(sheet)
    font = _font(13)
    for n, (label, picture) in enumerate(cells):
        x = GAP + (n % columns) * (cell_w + GAP)
        y = GAP + (n // columns) * (cell_h + LABEL_HEIGHT + GAP)
        if picture is not None:
            sheet.paste(Image.fromarray(np.ascontiguousarray(picture[..., :3])), (x, y))
        else:
            draw.rectangle((x, y, x + cell_w - 1, y + cell_h - 1), fill=(60, 30, 30))
            draw.text((x + 8, y + 8), "failed", fill=(255, 160, 160), font=font)
        text = label
        while text and draw.textlength(text, font=font) > cell_w - 6:
            text = text[:-2] + "…" if len(text) > 2 else ""
        draw.text((x + 3, y + cell_h + 4), text, fill=(230, 230, 230), font=font)
    with claim(Path(path)):
        write_png(Path(path), np.asarray(sheet), compress_level=6)
    return columns, rows
