"""Clustered light culling and balloon level of detail: what they keep must be all that matters."""

from __future__ import annotations

import numpy as np
import pytest

from renderer.frame.camera import make_camera
from renderer.frame.exposure import exposure
from renderer.frame.lights import ClusterGrid, _expand, bin_lights, cluster_grid, reaches_everything
from renderer.frame.lod import ENVELOPE_LODS, draw_order, envelope_lod
from renderer.frame.state import frame_state
from renderer.gl.renderer import Renderer
from tests.conftest import tiny

W, H = 320, 180


def camera():
    return make_camera((0.0, 30.0, 90.0), (0.0, 20.0, 0.0), 42.0, W / H, 600.0)


def cluster_of(points, cam, grid: ClusterGrid) -> np.ndarray:
    """The cluster a fragment at each world point reads, computed as glsl/lighting.glsl does."""
    projected = cam.project(points, W, H)
    tx = np.clip((projected[:, 0] // grid.tile).astype(int), 0, grid.tiles_x - 1)
    ty = np.clip((projected[:, 1] // grid.tile).astype(int), 0, grid.tiles_y - 1)
    forward = -cam.view[2, :3]
    depth = (points - cam.position) @ forward
    s = grid.slice_of(depth)
    return (s * grid.tiles_y + ty) * grid.tiles_x + tx


def test_every_light_that_reaches_a_visible_point_is_in_its_cluster():
    rng = np.random.default_rng(3)
    cam = camera()
    grid = cluster_grid(cam, W, H)
    lights = rng.uniform((-60, 0, -60), (60, 50, 60), size=(300, 3))
    reach = 12.0
    data = bin_lights(lights, reach, cam, grid)
    # Points on screen at all depths, plus points right next to lights.
    ndc = rng.uniform(-0.999, 0.999, size=(4000, 2))
    depth = np.exp(rng.uniform(np.log(0.6), np.log(400), size=4000))
    inv = np.linalg.inv(cam.view)
    view = np.c_[ndc[:, 0] * depth / cam.projection[0, 0], ndc[:, 1] * depth / cam.projection[1, 1]]
    points = (np.c_[view, -depth, np.ones(4000)] @ inv.T)[:, :3]
    near_lights = lights[rng.integers(0, 300, 2000)] + rng.normal(scale=5.0, size=(2000, 3))
    near_lights = near_lights[(cam.project(near_lights, W, H)[:, 2] > 1.0)]
    on_screen = cam.project(near_lights, W, H)
    inside = (on_screen[:, 0] >= 0) & (on_screen[:, 0] < W) & (on_screen[:, 1] >= 0)
    inside &= on_screen[:, 1] < H
    points = np.concatenate([points, near_lights[inside]])
    clusters = cluster_of(points, cam, grid)
    listed_total = 0
    for point, c in zip(points, clusters, strict=True):
        first, count = data[2 * c], data[2 * c + 1]
        listed = set(data[first : first + count].tolist())
        reaching = set(np.flatnonzero(np.linalg.norm(lights - point, axis=1) < reach).tolist())
        assert reaching <= listed, (point, reaching - listed)
        listed_total += count
    # …and culling is worth it: a cluster lists far fewer than all the lights.
    assert listed_total / len(points) < 0.1 * len(lights)


@pytest.mark.slow
@pytest.mark.parametrize("pass_name", ["beauty", "points-only"])
def test_a_frame_with_clusters_is_within_a_step_of_the_exact_sum(ctx, pass_name):
    # Lights cut short (binned in clusters) and lights that reach the whole scene (the default:
    # one shared list, skipped where the land beyond is out of every light's range): each within
    # 1 step (float sums in another order) of every light summed everywhere.
    # A crowd of 60 is metered down (frame/exposure.py), which shortens the lights' reach: the
    # default case is shown at the exposure 1 where every light reaches the whole scene.
    crowd = ("balloons.count=60", "output.width=192", "output.height=108")
    unmetered = f"sky.exposure={1 / exposure(tiny(*crowd))}"
    for reach, shared_lights in (("balloons.light.range=14", 0), (unmetered, 60)):
        scene = tiny(*crowd, reach)
        state = frame_state(scene, 2.0)
        renderer = Renderer(ctx, scene, pass_name)
        culled = renderer.render(state).copy()
        grid = cluster_grid(state.camera, scene.output.width, scene.output.height)
        shared = np.frombuffer(renderer.lights.tiles.read(), np.uint32)[2 * grid.count + 1]
        assert shared == shared_lights
        exact = Renderer(ctx, scene, pass_name, cull=False).render(state)
        assert np.abs(culled.astype(int) - exact).max() <= 1


def test_lights_that_reach_the_whole_box_go_in_the_shared_list_only():
    cam = camera()
    grid = cluster_grid(cam, W, H)
    lights = np.array([[0.0, 20, 0], [50.0, 20, 0], [0.0, 20, 10]])
    lo, hi = np.array([-40.0, 0, -40]), np.array([40.0, 30, 40])
    everywhere = reaches_everything(lights, np.array([70.0, 70.0, 10.0]), lo, hi)
    # the far corner 60 from light 0 (inside 70), 100 from light 1; light 2 reaches 10
    assert everywhere.tolist() == [True, False, False]
    data = bin_lights(lights, np.array([70.0, 70.0, 10.0]), cam, grid, everywhere)
    first, count = data[2 * grid.count], data[2 * grid.count + 1]
    assert data[first : first + count].tolist() == [0]
    assert set(data[2 * (grid.count + 1) : first].tolist()) == {1, 2}  # the clusters' ids


def test_balloons_are_drawn_nearest_first_with_finer_meshes_near():
    cam = camera()
    positions = np.array([[0, 20, 80.0], [0, 20, -200.0], [0, 20, 40.0], [5, 20, 0.0]])
    order = draw_order(positions, cam)
    assert order.tolist() == [0, 2, 3, 1]
    radii = np.full(4, 2.0)
    level = envelope_lod(positions, radii, cam, 720)
    assert level[0] == 0 and level[1] == len(ENVELOPE_LODS) - 1
    assert all(level[i] <= level[j] for i, j in zip(order, order[1:], strict=False))
    assert envelope_lod(positions, radii * 50, cam, 720).tolist() == [0, 0, 0, 0]


def test_a_coarser_mesh_is_used_only_where_its_outline_error_is_sub_pixel():
    cam = camera()
    depths = np.geomspace(5, 500, 400)
    ahead = np.stack([np.zeros_like(depths), np.zeros_like(depths), -depths], 1)  # view space
    positions = ahead @ cam.view[:3, :3] + cam.position  # straight ahead, near to far
    radii = np.full(len(depths), 2.0)
    level = envelope_lod(positions, radii, cam, 720)
    nearest = np.maximum(depths - radii, 1e-3)
    pixels = radii * cam.projection[1, 1] * 720 / 2 / nearest
    sides = np.array([ENVELOPE_LODS[i][0] for i in level])
    error = pixels * (1 - np.cos(np.pi / sides))
    assert np.all(error[level > 0] <= 0.3 + 1e-9)  # a coarse mesh only where it is sub-pixel
    assert set(level.tolist()) == {0, 1, 2}  # each mesh is used somewhere along the way
    # and the next coarser mesh would have been over the budget where a finer one was chosen
    finer = level < len(ENVELOPE_LODS) - 1
    coarser_sides = np.array([ENVELOPE_LODS[i + 1][0] for i in level[finer]])
    assert np.all(pixels[finer] * (1 - np.cos(np.pi / coarser_sides)) > 0.3)


def test_a_light_in_the_last_slice_beside_the_centre_line_is_kept():
    # 1280 px / 64-px tiles: a tile edge lies on the screen's centre line (NDC x = 0), where a
    # far bound of +inf once made the cluster box NaN and dropped the light.
    cam = make_camera((0.0, 30.0, 90.0), (0.0, 20.0, 0.0), 42.0, 1280 / 720, 600.0)
    grid = cluster_grid(cam, 1280, 720)
    ahead = -cam.view[2, :3]
    right = cam.view[0, :3]
    point = cam.position + ahead * (cam.far * 0.995) + right * 1.0
    data = bin_lights(point[None], 3.0, cam, grid)
    projected = cam.project(point[None], 1280, 720)[0]
    tx, ty = int(projected[0] // grid.tile), int(projected[1] // grid.tile)
    c = (grid.slices - 1) * grid.tiles_x * grid.tiles_y + ty * grid.tiles_x + tx
    assert tx * grid.tile == 640 and grid.slice_of(np.array([cam.far * 0.99]))[0] == grid.slices - 1
    assert data[2 * c + 1] == 1 and data[data[2 * c]] == 0


def test_light_boxes_expand_to_every_cluster_they_cover_in_order():
    rng = np.random.default_rng(3)
    starts = [rng.integers(0, 5, 40) for _ in range(3)]
    stops = [a + rng.integers(-1, 4, 40) for a in starts]  # some empty, some one wide
    light, coords = _expand(starts, stops)
    expected = [
        (i, s, y, x)
        for i in range(40)
        for s in range(starts[0][i], stops[0][i])
        for y in range(starts[1][i], stops[1][i])
        for x in range(starts[2][i], stops[2][i])
    ]
    assert len(expected) > 50
    assert list(zip(light.tolist(), *(c.tolist() for c in coords), strict=True)) == expected


@pytest.mark.slow
def test_the_light_table_reads_the_same_from_storage_as_from_a_uniform_block(ctx, monkeypatch):
    # Scenes with more lights than a uniform block holds (2,048 on llvmpipe) read storage.
    import renderer.gl.light_table as light_table

    scene = tiny("balloons.count=30", "output.width=160", "output.height=90")
    state = frame_state(scene, 2.0)
    block = Renderer(ctx, scene, "points-only")
    assert block.lights.block
    in_block = block.render(state).copy()
    monkeypatch.setattr(light_table, "in_uniform_block", lambda ctx, scene: False)
    storage = Renderer(ctx, scene, "points-only")
    assert not storage.lights.block
    assert np.array_equal(storage.render(state), in_block) and in_block[..., :3].mean() > 5
