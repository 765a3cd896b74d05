"""Ground-truth passes (frame/ground_truth.py, gl/truth.py): each value checked against what numpy
works out from the scene's state alone (the camera, the balloons' positions and meshes), read
back from the files as written (16-bit PNGs; the grey ones through Pillow)."""

from __future__ import annotations

import io
from pathlib import Path

import click
import numpy as np
import pytest
from PIL import Image

from renderer.frame import geometry
from renderer.frame.ground_truth import (
    FIRST_BALLOON,
    SKY,
    SUN,
    TERRAIN,
    channel_slices,
    depth_scale,
)
from renderer.frame.state import frame_state
from renderer.gl.renderer import Renderer
from renderer.gl.truth import TruthRenderer
from renderer.output.png16 import decode_png16, encode_png16
from tests.conftest import tiny

PASSES = ("depth", "instance", "normals", "flow")
ORBIT = Path(__file__).parent.parent / "scenes" / "orbit.yaml"


def truth(ctx, scene, k: int) -> dict[str, np.ndarray]:
    """Frame k's passes as their PNG files hold them (grey through Pillow, RGB through cappa's)."""
    renderer = TruthRenderer(ctx, scene, PASSES)
    values = renderer.render(frame_state(scene, scene.frame_time(k), k))
    out = {}
    for name, where in channel_slices(PASSES).items():
        data = encode_png16(
            values[..., where].squeeze(-1) if where.stop - where.start == 1 else values[..., where]
        )
        if where.stop - where.start == 1:
            out[name] = np.asarray(Image.open(io.BytesIO(data))).astype(np.int64)
        else:
            out[name] = decode_png16(data).astype(np.int64)
    return out


def ray_hits(origin: np.ndarray, rays: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """Nearest distance along each ray to any triangle (Möller–Trumbore); inf for a miss."""
    a, b, c = triangles[:, 0], triangles[:, 1], triangles[:, 2]
    e1, e2 = b - a, c - a
    p = np.cross(rays[:, None], e2[None])
    det = np.einsum("tk,rtk->rt", e1, p)
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1 / det
        s = origin - a
        u = np.einsum("tk,rtk->rt", s, p) * inv
        q = np.cross(s, e1)
        v = np.einsum("rk,tk->rt", rays, q) * inv
        t = np.einsum("tk,tk->t", e2, q)[None] * inv
    hit = (np.abs(det) > 1e-12) & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 0)
    return np.where(hit, t, np.inf).min(axis=1)


def pixel_ray(camera, x: float, y: float, width: int, height: int) -> np.ndarray:
    ndc = np.array([x / width * 2 - 1, 1 - y / height * 2, 1.0, 1.0])
    far = np.linalg.inv(camera.projection @ camera.view) @ ndc
    ray = far[:3] / far[3] - camera.position
    return ray / np.linalg.norm(ray)


@pytest.mark.slow
def test_depth_at_a_balloons_basket_is_its_distance_along_the_view_axis(ctx):
    scene = tiny("output.width=640", "output.height=360")
    w, h = 640, 360
    state = frame_state(scene, 0.0, 0)
    got = truth(ctx, scene, 0)
    scale = depth_scale(scene)
    cam = state.camera
    forward = -cam.view[2, :3]
    rig = geometry.basket_and_rigging(scene.balloons.stretch).vertices[:, :3]
    checked = 0
    for i in np.argsort(np.linalg.norm(state.positions - cam.position, axis=1))[:3]:
        c, s = np.cos(state.yaw[i]), np.sin(state.yaw[i])
        turn = np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
        world = state.positions[i] + (rig * state.size[i]) @ turn.T
        triangles = world.reshape(-1, 3, 3)
        basket = triangles.reshape(-1, 3).mean(axis=0)  # about the basket's centre
        bx, by, _ = cam.project(basket[None], w, h)[0]
        for y in range(int(by) - 2, int(by) + 3):
            for x in range(int(bx) - 2, int(bx) + 3):
                if got["instance"][y, x] != FIRST_BALLOON + i:
                    continue
                ray = pixel_ray(cam, x + 0.5, y + 0.5, w, h)
                distance = ray_hits(cam.position, ray[None], triangles)[0]
                if not np.isfinite(distance):
                    continue  # the envelope, not the basket, at this pixel
                expected = distance * ray @ forward
                assert abs(got["depth"][y, x] / scale - expected) <= 0.5 / scale + 1e-3
                checked += 1
    print(f"{checked} basket pixels checked")
    assert checked >= 5


def test_each_balloons_mask_lies_where_it_projects(ctx):
    scene = tiny("output.width=320", "output.height=180")
    state = frame_state(scene, 0.0, 0)
    ids = truth(ctx, scene, 0)["instance"]
    cam = state.camera
    f = cam.projection[1, 1] * 180 / 2  # pixels a unit at distance 1
    seen = 0
    for i in range(scene.balloons.count):
        ys, xs = np.nonzero(ids == FIRST_BALLOON + i)
        x, y, z = cam.project(state.positions[i][None], 320, 180)[0]
        if not len(xs):
            continue
        seen += 1
        # Inside the circle its envelope and basket fit in (3 radii round the centre).
        reach = 3 * state.size[i] * f / z + 1
        assert np.all(np.hypot(xs + 0.5 - x, ys + 0.5 - y) <= reach)
    assert seen >= scene.balloons.count - 2  # the few a ridge or another balloon may hide
    # The rest of the frame: land below the horizon, sky above, the sun's disc.
    assert np.mean(ids[-10:] == TERRAIN) > 0.9
    assert np.mean(ids[:5] == SKY) > 0.9
    x, y, _ = cam.project(state.sun.position[None], 320, 180)[0]
    assert ids[int(y), int(x)] == SUN


def test_normals_decode_to_unit_vectors_and_agree_with_the_normals_view(ctx):
    scene = tiny()
    n = truth(ctx, scene, 0)["normals"]
    drawn = n.any(axis=-1)
    decoded = n[drawn] / 65535 * 2 - 1
    assert np.abs(np.linalg.norm(decoded, axis=1) - 1).max() < 1e-4
    view = Renderer(ctx, scene, "normals").render(frame_state(scene, 0.0, 0))[..., :3]
    step = np.abs((decoded + 1) / 2 * 255 - view[drawn])
    assert np.mean(step.max(axis=1) <= 1.0) > 0.99  # the 8-bit view rounds the same normals


@pytest.mark.slow
def test_flow_warps_frame_k_onto_frame_k_plus_1(ctx):
    # The camera circles (scenes/orbit.yaml) and the balloons drift: half a second a frame.
    scene = tiny("output.width=320", "output.height=180", "output.fps=2", text=ORBIT.read_text())
    w, h = 320, 180
    now, then = truth(ctx, scene, 0), truth(ctx, scene, 1)
    u = (now["flow"][..., 0] - 2**15) / 64
    v = (now["flow"][..., 1] - 2**15) / 64
    valid = now["flow"][..., 2] == 1
    albedo = Renderer(ctx, scene, "albedo")
    a0 = albedo.render(frame_state(scene, scene.frame_time(0), 0))[..., :3].astype(float).copy()
    a1 = albedo.render(frame_state(scene, scene.frame_time(1), 1))[..., :3].astype(float)
    ys, xs = np.nonzero(valid)
    tx, ty = np.rint(xs + u[ys, xs]).astype(int), np.rint(ys + v[ys, xs]).astype(int)
    inside = (tx >= 0) & (tx < w) & (ty >= 0) & (ty < h)
    ys, xs, tx, ty = ys[inside], xs[inside], tx[inside], ty[inside]
    # Unoccluded: the same thing is at the flow's end in frame k+1.
    same = then["instance"][ty, tx] == now["instance"][ys, xs]
    ys, xs, tx, ty = ys[same], xs[same], tx[same], ty[same]
    assert len(ys) > 0.5 * w * h
    assert np.hypot(u, v)[valid].mean() > 2  # it moves: a still frame would prove nothing
    warped = np.abs(a1[ty, tx] - a0[ys, xs]).mean()
    still = np.abs(a1[ys, xs] - a0[ys, xs]).mean()
    print(f"albedo error warped {warped:.2f}, unwarped {still:.2f} on {len(ys)} pixels")
    assert warped < 0.4 * still
    assert not valid[now["instance"] == SKY].any()


def test_16_bit_pngs_round_trip_and_pillow_reads_the_grey_ones():
    rng = np.random.default_rng(3)
    grey = rng.integers(0, 65536, (7, 5), dtype=np.uint16)
    rgb = rng.integers(0, 65536, (4, 6, 3), dtype=np.uint16)
    assert np.array_equal(decode_png16(encode_png16(grey)), grey)
    assert np.array_equal(decode_png16(encode_png16(rgb)), rgb)
    assert np.array_equal(np.asarray(Image.open(io.BytesIO(encode_png16(grey)))), grey)
    assert Image.open(io.BytesIO(encode_png16(rgb))).size == (6, 4)


def test_a_balloons_flow_is_its_own_motion_seen_by_the_moving_camera(ctx):
    scene = tiny("output.width=320", "output.height=180", "output.fps=2", text=ORBIT.read_text())
    now, then = (frame_state(scene, scene.frame_time(k), k) for k in (0, 1))
    got = truth(ctx, scene, 0)
    uv = (got["flow"][..., :2] - 2**15) / 64
    start = now.camera.project(now.positions, 320, 180)[:, :2]
    moved = then.camera.project(then.positions, 320, 180)[:, :2] - start
    fixed = then.camera.project(now.positions, 320, 180)[:, :2] - start  # were it not to move
    checked = 0
    for i in range(scene.balloons.count):
        mask = got["instance"] == FIRST_BALLOON + i
        if mask.sum() < 20 or np.linalg.norm(moved[i] - fixed[i]) < 1:
            continue
        median = np.median(uv[mask], axis=0)  # its turn (a few hundredths of a radian) aside
        assert np.linalg.norm(median - moved[i]) < 0.5
        assert np.linalg.norm(median - fixed[i]) > 0.75
        checked += 1
    assert checked >= 3


def test_a_picture_pass_goes_beside_ground_truth_and_normals_alone_is_the_picture_view():
    from renderer.frame.passes import is_truth, parse_passes, picture_pass

    assert parse_passes("beauty, depth,flow") == ("beauty", "depth", "flow")
    assert picture_pass(parse_passes("beauty,normals")) == "beauty"  # normals: the lossless one
    assert picture_pass(parse_passes("normals,depth")) is None
    assert not is_truth("normals") and not is_truth("beauty")  # as before: 8-bit, any output
    assert is_truth("depth") and is_truth("normals,depth") and is_truth("beauty,instance")


@pytest.mark.parametrize("command", ["render", "still", "variants"])
def test_a_repeated_pass_adds_its_passes_and_none_given_is_the_picture(command):
    from cli.main import main

    def parsed(*args: str) -> str:
        scene = ("scenes/cappadocia.yaml", "-o", "out/x/")
        return main.commands[command].make_context(command, [*scene, *args]).params["pass_name"]

    assert parsed() == "beauty"
    assert (
        parsed("--pass", "depth", "--pass", "instance,annotations") == "depth,instance,annotations"
    )
    assert parsed("--pass", "albedo") == "albedo"
    with pytest.raises(click.BadParameter, match="named twice"):
        parsed("--pass", "depth", "--pass", "depth")


@pytest.mark.slow
def test_msaa_and_fxaa_blend_no_ids_the_truth_is_drawn_with_one_sample(ctx):
    plain = truth(ctx, tiny(), 0)
    smoothed = truth(ctx, tiny("output.samples=4", "output.fxaa=true"), 0)
    for name in PASSES:
        assert np.array_equal(plain[name], smoothed[name]), name
