"""A sweep at a glance: one still per variant in a labelled grid (a PNG)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from renderer.output.commit import claim
from renderer.output.sinks import write_png

CELL_MAX = 320  # pixels a side of a cell, at most: a larger still is scaled down to fit
CELL_MIN_WIDTH = 160  # room for a label of a few words beside the smallest still
LINE_HEIGHT = 16  # a label's line (13-pixel font)
LABEL_LINES = 3  # a longer label is wrapped this far, then cut with '…'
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
    label. Stills of different sizes share one cell size (the largest, within CELL_MAX), each
    scaled down to fit where it is larger and centred; labels wrap. Returns (columns, rows)."""
    if not cells:
        raise ValueError("a contact sheet needs at least one cell")
    pictures = [_fit(p) for _, p in cells if p is not None]
    cell_w = max([CELL_MIN_WIDTH, *(p.width for p in pictures)])
    cell_h = max(p.height for p in pictures) if pictures else 180
    font = _font(13)
    measure = ImageDraw.Draw(Image.new("RGB", (1, 1)))
    labels = [_wrap(label, measure, font, cell_w - 6) for label, _ in cells]
    label_h = max(len(lines) for lines in labels) * LINE_HEIGHT + 6
    columns = columns or max(1, min(len(cells), math.ceil(math.sqrt(len(cells) * 9 / 16 * 1.3))))
    rows = math.ceil(len(cells) / columns)
    width = columns * cell_w + (columns + 1) * GAP
    height = rows * (cell_h + label_h) + (rows + 1) * GAP
    sheet = Image.new("RGB", (width, height), BACKGROUND)
    draw = ImageDraw.Draw(sheet)
    fitted = iter(pictures)
    for n, ((_, picture), lines) in enumerate(zip(cells, labels, strict=True)):
        x = GAP + (n % columns) * (cell_w + GAP)
        y = GAP + (n // columns) * (cell_h + label_h + GAP)
        if picture is not None:
            image = next(fitted)
            sheet.paste(image, (x + (cell_w - image.width) // 2, y + (cell_h - image.height) // 2))
        else:
            draw.rectangle((x, y, x + cell_w - 1, y + cell_h - 1), fill=(60, 30, 30))
            draw.text((x + 8, y + 8), "failed", fill=(255, 160, 160), font=font)
        for k, line in enumerate(lines):
            draw.text(
                (x + 3, y + cell_h + 4 + k * LINE_HEIGHT), line, fill=(230, 230, 230), font=font
            )
    with claim(Path(path)):
        write_png(Path(path), np.asarray(sheet), compress_level=6)
    return columns, rows


def _fit(picture: np.ndarray) -> Image.Image:
    """A still as an image within CELL_MAX a side (scaled down, never up)."""
    image = Image.fromarray(np.ascontiguousarray(picture[..., :3]))
    scale = min(1.0, CELL_MAX / image.width, CELL_MAX / image.height)
    if scale < 1.0:
        size = (max(1, round(image.width * scale)), max(1, round(image.height * scale)))
        image = image.resize(size, Image.Resampling.LANCZOS)
    return image


def _wrap(
    label: str, draw: ImageDraw.ImageDraw, font: ImageFont.FreeTypeFont | ImageFont.ImageFont,
    width: int,
) -> list[str]:  # fmt: skip
    """A label in at most LABEL_LINES lines of `width` pixels, broken after a space or a comma
    where it can be, the last cut with '…' if the label is longer still."""
    lines: list[str] = []
    rest = label
    while rest and len(lines) < LABEL_LINES:
        fits = len(rest)
        while fits > 1 and draw.textlength(rest[:fits], font=font) > width:
            fits -= 1
        if fits < len(rest):
            breaks = [i + 1 for i, c in enumerate(rest[:fits]) if c in " ,"]
            fits = breaks[-1] if breaks and breaks[-1] > fits // 2 else fits
        lines.append(rest[:fits].rstrip())
        rest = rest[fits:].lstrip()
    if rest:
        last = lines[-1]
        while last and draw.textlength(last + "…", font=font) > width:
            last = last[:-1]
        lines[-1] = last + "…"
    return lines or [""]
