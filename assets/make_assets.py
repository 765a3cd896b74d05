"""Generate cappa's bundled height map and textures, deterministically.

    python assets/make_assets.py        # rewrites the PNGs in assets/

Everything is numpy noise and geometry from fixed seeds: the same script gives the same bytes.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from PIL import Image

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))
from renderer.frame.noise import fbm  # noqa: E402


def rng(stream: int) -> np.random.Generator:
    return np.random.default_rng([2024, stream])


def save_rgb(name: str, rgb: np.ndarray) -> None:
    Image.fromarray((np.clip(rgb, 0, 1) * 255 + 0.5).astype(np.uint8), "RGB").save(
        HERE / name, optimize=True
    )


def mix(a, b, t):
    t = np.asarray(t)[..., None]
    return np.asarray(a) * (1 - t) + np.asarray(b) * t


def smoothstep(e0, e1, x):
    t = np.clip((x - e0) / (e1 - e0), 0, 1)
    return t * t * (3 - 2 * t)


# --- height map: a valley among tuff ridges, with fairy chimneys --------------------------------


def heightmap(size: int = 256) -> np.ndarray:
    y, x = (np.mgrid[0:size, 0:size] + 0.5) / size
    r = np.hypot(x - 0.5, y - 0.5)
    bowl = smoothstep(0.22, 0.62, r)  # the valley floor in the middle, ridges towards the rim
    hills = fbm(size, 3.0, 5, rng(1))
    ridged = 1.0 - np.abs(fbm(size, 2.5, 4, rng(2)))  # sharp crests, soft gullies
    plateau = 0.10 + 0.22 * bowl + 0.05 * hills + 0.16 * bowl * ridged**3
    terraces = np.floor(plateau * 14) / 14  # the stepped cliffs of eroded tuff
    h = plateau * 0.6 + terraces * 0.4 + 0.015 * fbm(size, 24, 2, rng(3))
    # Fairy chimneys: narrow cones with a darker cap, on the lower slopes.
    g = rng(4)
    for _ in range(170):
        cx, cy = g.uniform(0.05, 0.95, 2)
        d = np.hypot(cx - 0.5, cy - 0.5)
        if not 0.16 < d < 0.5:
            continue
        radius = g.uniform(1.3, 2.6) / size
        peak = g.uniform(0.035, 0.08)
        cone = np.clip(1 - np.hypot(x - cx, y - cy) / radius, 0, 1)
        foot = h[int(cy * size), int(cx * size)]
        h = np.where(cone > 0, np.maximum(h, foot + peak * cone**0.8), h)
    return np.clip(h, 0, 1)


# --- terrain textures ----------------------------------------------------------------------------


def _hash(*keys: np.ndarray) -> np.ndarray:
    """A float in [0, 1) per element from integer keys (a fixed integer hash, no generator)."""
    h = np.uint64(0x9E3779B97F4A7C15)
    for k in keys:
        h = (h ^ np.asarray(k).astype(np.uint64)) * np.uint64(0xBF58476D1CE4E5B9)
        h ^= h >> np.uint64(31)
    return (h >> np.uint64(11)).astype(np.float64) / float(1 << 53)


def fields(size: int = 1024) -> np.ndarray:
    """Valley floor: small irregular plots in strips, as the valleys' smallholdings lie: ploughed
    and stubble fields, green crops, apricot orchards (rows of dark trees), vineyards (rows of
    vines), pale dusty tracks between blocks of plots. Tiles seamlessly (wrapped distances and
    periodic noise), muted so that it reads as land, not as a pattern."""
    g = rng(10)
    y, x = (np.mgrid[0:size, 0:size] + 0.5) / size
    wobble = 0.012
    x = x + wobble * fbm(size, 6, 3, g, periodic=True)
    y = y + wobble * fbm(size, 6, 3, g, periodic=True)
    # Blocks of plots between tracks: a wrapped Voronoi of a few sites, each its own direction.
    sites = g.uniform(0, 1, (9, 2))
    best = np.full((size, size), np.inf)
    second = np.full((size, size), np.inf)
    owner = np.zeros((size, size), int)
    rel = np.zeros((size, size, 2))
    for i, (sx, sy) in enumerate(sites):
        dx = (x - sx + 0.5) % 1.0 - 0.5
        dy = (y - sy + 0.5) % 1.0 - 0.5
        d = np.hypot(dx, dy)
        closer = d < best
        second = np.where(closer, best, np.minimum(second, d))
        owner = np.where(closer, i, owner)
        rel = np.where(closer[..., None], np.stack([dx, dy], -1), rel)
        best = np.minimum(best, d)
    angle = (g.uniform(-0.5, 0.5, len(sites)) + g.integers(0, 2, len(sites)) * np.pi / 2)[owner]
    u = rel[..., 0] * np.cos(angle) + rel[..., 1] * np.sin(angle)
    v = -rel[..., 0] * np.sin(angle) + rel[..., 1] * np.cos(angle)
    width = 0.018 + 0.02 * _hash(owner, 1)  # a block's strips
    strip = np.floor(u / width).astype(np.int64)
    length = 0.03 + 0.07 * _hash(owner, strip, 2)  # each strip its own plots' length
    along = v + _hash(owner, strip, 3)
    plot = np.floor(along / length).astype(np.int64)
    kind = _hash(owner, strip, plot, 4)
    shade = _hash(owner, strip, plot, 5)[..., None]
    earth = mix((0.66, 0.55, 0.40), (0.74, 0.62, 0.46), shade[..., 0])  # ploughed, dry
    stubble = mix((0.76, 0.68, 0.48), (0.82, 0.74, 0.54), shade[..., 0])
    crop = mix((0.50, 0.52, 0.30), (0.58, 0.58, 0.34), shade[..., 0])  # green, dusty
    su, sv = (u / width) % 1.0, (along / length) % 1.0  # within the plot
    furrows = 0.5 + 0.5 * np.sin(2 * np.pi * u * 260)
    rows_ = np.abs(((u * 140) % 1.0) - 0.5)  # orchard and vine rows
    trees = np.hypot(rows_, np.abs(((v * 140) % 1.0) - 0.5)) < 0.26
    vines = rows_ < 0.16
    colour = np.where((kind < 0.3)[..., None], earth * (0.93 + 0.07 * furrows[..., None]), stubble)
    colour = np.where(((kind >= 0.55) & (kind < 0.7))[..., None], crop, colour)
    orchard = (kind >= 0.7) & (kind < 0.85)
    orchard_colour = mix((0.64, 0.58, 0.42), (0.30, 0.36, 0.20), trees)
    colour = np.where(orchard[..., None], orchard_colour, colour)
    vineyard = kind >= 0.85
    vineyard_colour = mix((0.70, 0.62, 0.46), (0.40, 0.44, 0.24), vines)
    colour = np.where(vineyard[..., None], vineyard_colour, colour)
    # Plot edges: a faint balk; tracks: pale dust along the blocks' edges.
    edge = np.minimum(np.minimum(su, 1 - su) * width, np.minimum(sv, 1 - sv) * length)
    colour = colour * (0.9 + 0.1 * smoothstep(0.0, 0.0025, edge)[..., None])
    track = 1.0 - smoothstep(0.002, 0.005, second - best)
    colour = mix(colour, (0.80, 0.72, 0.60), track)
    grain = fbm(size, 64, 3, g, periodic=True)
    return colour * (1 + 0.06 * grain[..., None])


def tuff(size: int = 512) -> np.ndarray:
    """Heights: warm volcanic tuff, cream to rose to ochre, with cracks (tiles seamlessly)."""
    g = rng(11)
    warp = fbm(size, 4, 4, g, periodic=True)
    bands = 0.5 + 0.5 * np.sin(2 * np.pi * (3 * warp + 2 * fbm(size, 2, 3, g, periodic=True)))
    cream, rose, ochre = (0.93, 0.80, 0.64), (0.86, 0.60, 0.48), (0.80, 0.56, 0.33)
    colour = mix(mix(cream, rose, bands), ochre, smoothstep(0.2, 0.8, fbm(size, 3, 3, g, True)))
    cracks = smoothstep(0.0, 0.06, np.abs(fbm(size, 8, 4, g, periodic=True)))
    grain = fbm(size, 48, 3, g, periodic=True)
    return colour * (0.6 + 0.4 * cracks[..., None]) * (1 + 0.08 * grain[..., None])


# --- balloon textures: u runs around the envelope, v from crown (top row) to mouth ---------------


def envelope(design: int, size: int = 512) -> np.ndarray:
    v, u = (np.mgrid[0:size, 0:size] + 0.5) / size
    gores = 16
    gore = np.floor(u * gores).astype(int)
    within = u * gores - gore
    red, yellow, blue = (0.85, 0.12, 0.10), (0.98, 0.78, 0.12), (0.10, 0.25, 0.62)
    white, teal, purple = (0.95, 0.93, 0.88), (0.05, 0.55, 0.55), (0.45, 0.15, 0.55)
    orange, green, navy = (0.98, 0.48, 0.08), (0.20, 0.58, 0.22), (0.08, 0.10, 0.30)
    if design == 0:  # red and yellow gores, a blue belt
        colour = np.where((gore % 2 == 0)[..., None], red, yellow)
        colour = np.where((np.abs(v - 0.55) < 0.04)[..., None], blue, colour)
    elif design == 1:  # rainbow gores
        rainbow = np.array([red, orange, yellow, green, teal, blue, purple, (0.9, 0.3, 0.5)])
        colour = rainbow[gore % len(rainbow)]
    elif design == 2:  # chevrons
        zig = v * 9 + 0.6 * np.abs(within - 0.5)
        colour = np.array([orange, white, teal])[np.floor(zig).astype(int) % 3]
    elif design == 3:  # horizontal bands
        colour = np.array([navy, white, red, white])[np.floor(v * 12).astype(int) % 4]
    elif design == 4:  # harlequin diamonds
        a = np.floor(u * gores + v * 10).astype(int)
        b = np.floor(u * gores - v * 10).astype(int)
        colour = np.where(((a + b) % 2 == 0)[..., None], purple, yellow)
    else:  # sky-blue crown, white body, sun-yellow skirt
        colour = mix(blue, white, smoothstep(0.25, 0.35, v))
        colour = mix(colour, yellow, smoothstep(0.62, 0.68, v))
        star = np.hypot((within - 0.5) * 2.2, ((v * 8) % 1) - 0.5) < 0.18
        colour = np.where((star & (v < 0.28))[..., None], white, colour)
    colour = np.asarray(colour, dtype=float)
    seam = 1 - 0.35 * (np.abs(within - 0.5) > 0.47)  # stitched seams between gores
    load_tape = 1 - 0.25 * (np.abs(((v * 14) % 1) - 0.5) > 0.47)
    skirt = np.where(v > 0.9, 0.55, 1.0)  # the darker scoop around the mouth
    return colour * (seam * load_tape * skirt)[..., None]


def basket(size: int = 256) -> np.ndarray:
    """Woven wicker, shared by every basket and its connectors."""
    y, x = (np.mgrid[0:size, 0:size] + 0.5) / size
    n = 16
    over = (np.floor(x * n) + np.floor(y * n)) % 2 == 0
    along = np.where(over, np.sin(np.pi * ((y * n) % 1)), np.sin(np.pi * ((x * n) % 1)))
    grain = fbm(size, 32, 3, rng(20), periodic=True)
    tone = 0.55 + 0.45 * along + 0.08 * grain
    return mix((0.25, 0.15, 0.07), (0.72, 0.52, 0.30), np.clip(tone, 0, 1))


def main() -> None:
    h = heightmap()
    Image.fromarray((h * 65535 + 0.5).astype(np.uint16)).save(HERE / "heightmap.png")
    save_rgb("terrain_low.png", fields())
    save_rgb("terrain_high.png", tuff())
    for design in range(6):
        save_rgb(f"envelope_{design}.png", envelope(design))
    save_rgb("basket.png", basket())


if __name__ == "__main__":
    main()
