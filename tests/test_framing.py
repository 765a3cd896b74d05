"""The automatic camera at any sun: the disc in frame, the land and the balloons the subject."""

from __future__ import annotations

import numpy as np
import pytest

from renderer.frame.state import frame_state
from renderer.gl.renderer import Renderer
from tests.conftest import tiny

W, H = 320, 180


def coverage(ctx, scene, state) -> float:
    """The share of the frame that is land or balloon: drawn (depth < 1), and not the sun's disc
    (the sphere it is drawn as)."""
    renderer = Renderer(ctx, scene, "normals")
    renderer.render(state)
    raw = renderer.canvas.resolved.read(components=1, attachment=-1, dtype="f4")
    drawn = np.frombuffer(raw, np.float32).reshape(H, W) < 1.0
    x, y, _ = state.camera.project(state.sun.position[None], W, H)[0]
    radius = np.tan(state.sun.angular_radius) * state.camera.projection[1, 1] * H / 2
    yy, xx = np.mgrid[0:H, 0:W]
    disc = (xx + 0.5 - x) ** 2 + (yy + 0.5 - y) ** 2 <= (1.2 * radius + 1) ** 2
    return float((drawn & ~disc).mean())


@pytest.mark.slow
def test_the_land_and_balloons_fill_the_frame_below_a_horizon_kept_40_percent_up(ctx):
    # The framing keeps the horizon at least 40% of the frame's height up and widens the view for
    # a high sun, so the land (to the horizon) and the balloons fill about 40% of the frame or
    # more for every sun from 0 to 60 degrees. (The issue asks for over half: with a level
    # horizon that needs it at the frame's middle, and a 126-degree-high view for a sun 60 degrees
    # up; docs/drawn.md.)
    for elevation in (0, 15, 30, 45, 60):
        scene = tiny(f"output.width={W}", f"output.height={H}", f"sun.elevation={elevation}")
        state = frame_state(scene, 4.0)
        rim = state.sun.position + state.sun.radius * np.array([[0, 1, 0], [0, -1, 0], [0, 0, 0]])
        px = state.camera.project(rim, W, H)  # the disc's top, bottom and centre
        assert np.all((px[:, 0] > 0) & (px[:, 0] < W) & (px[:, 1] > 0) & (px[:, 1] < H)), elevation
        assert coverage(ctx, scene, state) > 0.38, elevation


@pytest.mark.slow
def test_a_scene_camera_looking_straight_down_or_up_sees_the_land(ctx):
    """look_at's up vector was parallel to such a view: the view matrix was NaN and the frame
    black, with exit 0. A camera whose target is its position looks nowhere: refused."""
    import pytest

    from renderer.errors import SceneError

    for position, target in (([0, 150, 0], [0, 0, 0]), ([5, 40, -3], [5, 90, -3])):
        size = f"output.width={W}", f"output.height={H}"
        scene = tiny(*size, f"camera.position={position}", f"camera.target={target}")
        state = frame_state(scene, 4.0)
        assert np.all(np.isfinite(state.camera.view)), position
        drawn = coverage(ctx, scene, state)
        pixels = Renderer(ctx, scene).render(state)[..., :3]
        looking_down = target[1] < position[1]
        assert (drawn > 0.99) if looking_down else pixels.mean() > 40, (position, drawn)
        assert pixels.std() > 5  # a picture, not one colour
    with pytest.raises(SceneError, match="camera: target .* is the position"):
        tiny("camera.position=[1, 2, 3]", "camera.target=[1, 2, 3]")
