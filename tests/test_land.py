"""The land's detail (look.detail): the valley floor's texture does not repeat visibly, and the
assignment's blend of two textures by height is still the base under it."""

from __future__ import annotations

import numpy as np
import pytest

from renderer.frame.state import frame_state
from renderer.frame.terrain_data import height_field
from renderer.gl.renderer import Renderer
from tests.conftest import tiny

N = 256  # pixels a side


def top_down_albedo(ctx, *overrides):
    """The albedo pass looking straight down at the valley floor, and one texture tile in pixels."""
    scene = tiny(f"output.width={N}", f"output.height={N}", *overrides)
    field = height_field(scene.terrain, scene.seed)
    y = float(field.world_height(np.array([0.0]), np.array([0.0]))[0])
    span = 40.0  # world units across the frame
    fov = np.degrees(2 * np.arctan(span / 2 / 60.0))
    scene = tiny(f"output.width={N}", f"output.height={N}", *overrides,
                 f"camera.position=[0,{y + 60},0.001]", f"camera.target=[0,{y},0]",
                 f"camera.fov={fov}", "balloons.count=1", "look.chimneys=false")  # fmt: skip
    pixels = Renderer(ctx, scene, "albedo").render(frame_state(scene, 0.0))[..., :3]
    tile = scene.terrain.size / scene.terrain.texture_repeat / span * N
    return pixels.astype(float).mean(-1), tile


def tile_correlation(image, tile):
    """The correlation of the image with itself one texture tile across (x) and down (y)."""
    k = int(round(tile))
    a, b = image[:, :-k].ravel(), image[:, k:].ravel()
    c, d = image[:-k].ravel(), image[k:].ravel()
    return min(np.corrcoef(a, b)[0, 1], np.corrcoef(c, d)[0, 1])


@pytest.mark.parametrize("detail", [True, False])
def test_the_valley_floor_does_not_repeat_at_its_tile(ctx, detail):
    image, tile = top_down_albedo(ctx, f"look.detail={str(detail).lower()}")
    assert 20 < tile < N / 2
    correlation = tile_correlation(image, tile)
    if detail:
        assert correlation < 0.5, correlation  # a repeat no eye lines up
    else:
        assert correlation > 0.6, correlation  # the bare texture: the tiling the detail hides
