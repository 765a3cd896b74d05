"""The burner lights: random hues, reach to the ground, pools of light under the balloons."""

from __future__ import annotations

import colorsys

import numpy as np
import pytest
from PIL import Image

from renderer.frame.motion import fleet
from renderer.frame.state import frame_state
from renderer.frame.terrain_data import height_field
from renderer.gl.renderer import Renderer
from tests.conftest import tiny


def test_random_hues_cover_the_hue_circle_and_a_palette_is_kept():
    for seed in (1, 7, 12345):
        colors = fleet(tiny(f"seed={seed}", "balloons.count=40")).light_color
        hsv = np.array([colorsys.rgb_to_hsv(*c) for c in colors])
        sectors = set((hsv[:, 0] * 12).astype(int).tolist())
        assert len(sectors) >= 6, (seed, sorted(sectors))
        light = tiny().balloons.light
        assert np.all(
            (hsv[:, 1] >= light.saturation[0] - 1e-9) & (hsv[:, 1] <= light.saturation[1] + 1e-9)
        )
        assert np.all((hsv[:, 2] >= light.value[0] - 1e-9) & (hsv[:, 2] <= light.value[1] + 1e-9))
    # Seeded per balloon: one more balloon changes no other's colour.
    a = fleet(tiny("balloons.count=12")).light_color
    b = fleet(tiny("balloons.count=13")).light_color
    assert np.array_equal(a, b[:12])
    palette = [(1.0, 0.5, 0.2), (0.9, 0.7, 0.3)]
    chosen = fleet(tiny("balloons.count=30", f"balloons.light.colors={[list(c) for c in palette]}"))
    assert {tuple(c) for c in chosen.light_color} == set(palette)


def terrain_mask(ctx, scene, state) -> np.ndarray:
    """Pixels of terrain: not sky (the normals pass is black there) and outside every balloon."""
    w, h = scene.output.width, scene.output.height
    normals = Renderer(ctx, scene, "normals").render(state)[..., :3].copy()
    mask = normals.max(-1) > 0
    px = state.camera.project(state.positions, w, h)
    scale = state.camera.projection[1, 1] * h / 2
    yy, xx = np.mgrid[0:h, 0:w]
    for (x, y, depth), size in zip(px, state.size, strict=True):
        r = 2.6 * size * scale / depth  # the envelope, its stretch and the basket below
        mask &= (xx - x) ** 2 + (yy - y - 0.5 * r) ** 2 > r**2
    return mask


def pools(scene, state):
    """Where each balloon's pool of light is centred on screen (the ground below its burner)."""
    field = height_field(scene.terrain, scene.seed)
    below = state.light_position.copy()
    below[:, 1] = field.world_height(below[:, 0], below[:, 2])
    height = state.light_position[:, 1] - below[:, 1]
    return below, height


def box_mean(values: np.ndarray, mask: np.ndarray, k: int) -> np.ndarray:
    """Mean of the masked values over (2k+1)² boxes; 0 where the box is less than 80% masked."""
    h, w = values.shape
    pad_v, pad_m = np.pad(values, k), np.pad(mask.astype(float), k)
    total, count = np.zeros((h, w)), np.zeros((h, w))
    for dy in range(2 * k + 1):
        for dx in range(2 * k + 1):
            total += pad_v[dy : dy + h, dx : dx + w]
            count += pad_m[dy : dy + h, dx : dx + w]
    return np.where(count > 0.8 * (2 * k + 1) ** 2, total / np.maximum(count, 1), 0.0)


def assert_ground_lit_under_balloons(ctx, scene, t=4.0, lit_fraction=0.5):
    state = frame_state(scene, t)
    w, h = scene.output.width, scene.output.height
    mask = terrain_mask(ctx, scene, state)
    assert mask.mean() > 0.2  # the frame shows ground
    points = Renderer(ctx, scene, "points-only").render(state)[..., :3].astype(float)
    luma = points.mean(-1)
    assert (luma[mask] >= 4).mean() > lit_fraction  # most of the ground visibly lit
    # The brightest ground (smoothed over the texture's grain) lies below some balloon: within
    # half its height above the ground of the point straight below its burner.
    smooth = box_mean(np.where(mask, luma, 0.0), mask, 5)
    y, x = np.unravel_index(np.argmax(smooth), smooth.shape)
    below, height = pools(scene, state)
    centre = state.camera.project(below, w, h)
    edge = state.camera.project(below + [0.5, 0, 0] * height[:, None], w, h)
    radius = np.maximum(np.hypot(*(edge - centre)[:, :2].T), 3.0)
    distance = np.hypot(centre[:, 0] - x, centre[:, 1] - y)
    assert np.min(distance / radius) < 1.0, (x, y, centre[:, :2].round(), radius.round())


@pytest.mark.slow
def test_points_only_lights_the_ground_under_the_balloons_in_the_default_scene(ctx):
    assert_ground_lit_under_balloons(ctx, tiny("output.width=320", "output.height=180"))


def test_points_only_lights_a_flat_ground_under_the_balloons(ctx, tmp_path):
    Image.new("L", (16, 16), 0).save(tmp_path / "flat.png")
    Image.new("RGB", (8, 8), (170, 170, 170)).save(tmp_path / "grey.png")
    scene = tiny(
        "output.width=320",
        "output.height=180",
        "terrain.heightmap=flat.png",
        "terrain.textures=[grey.png, grey.png]",
        "terrain.noise.amplitude=0",
        base_dir=tmp_path,
    )
    assert_ground_lit_under_balloons(ctx, scene)


@pytest.mark.slow
def test_flat_normals_leave_every_terrain_normal_straight_up(ctx):
    view = "camera={position: [0, 70, 90], target: [0, 0, 0], fov: 50}"
    flat = tiny("terrain.normals=flat", "look.chimneys=false", view)  # the terrain alone
    state = frame_state(flat, 0.0)
    normals = Renderer(ctx, flat, "normals").render(state)[..., :3].astype(int)
    ground = terrain_mask(ctx, flat, state)
    assert ground.mean() > 0.5
    assert np.all(np.abs(normals[ground] - (128, 255, 128)) <= 1)
    recomputed = tiny(view)
    varied = Renderer(ctx, recomputed, "normals").render(state)[..., :3].astype(int)
    assert np.abs(varied[ground] - (128, 255, 128)).max() > 40
