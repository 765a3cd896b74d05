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


def fields(size: int = 512) -> np.ndarray:
    """Valley floor: a patchwork of fields, orchards and vineyards (tiles seamlessly)."""
    g = rng(10)
    y, x = (np.mgrid[0:size, 0:size] + 0.5) / size
    sites = g.uniform(0, 1, (34, 2))
    palette = np.array(
        [
            (0.42, 0.47, 0.20),
            (0.55, 0.52, 0.25),
            (0.66, 0.55, 0.30),
            (0.35, 0.42, 0.18),
            (0.60, 0.46, 0.28),
            (0.48, 0.50, 0.26),
            (0.72, 0.62, 0.38),
        ]
    )
    best = np.full((size, size), np.inf)
    second = np.full((size, size), np.inf)
    owner = np.zeros((size, size), int)
    for i, (sx, sy) in enumerate(sites):
        dx = np.abs(x - sx)
        dy = np.abs(y - sy)
        d = np.hypot(np.minimum(dx, 1 - dx), np.minimum(dy, 1 - dy))  # wrapped: tiles
        closer = d < best
        second = np.where(closer, best, np.minimum(second, d))
        owner = np.where(closer, i, owner)
        best = np.minimum(best, d)
    colour = palette[g.integers(0, len(palette), len(sites))][owner]
    angle = g.uniform(0, np.pi, len(sites))[owner]
    freq = g.choice([24, 32, 48], len(sites))[owner]
    furrows = 0.5 + 0.5 * np.sin(2 * np.pi * freq * (x * np.cos(angle) + y * np.sin(angle)))
    detail = fbm(size, 16, 4, g, periodic=True)
    colour = colour * (0.88 + 0.12 * furrows[..., None]) * (1 + 0.10 * detail[..., None])
    hedge = smoothstep(0.0, 0.012, second - best)  # dark hedgerows between parcels
    return colour * (0.55 + 0.45 * hedge[..., None])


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
