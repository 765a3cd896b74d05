"""The sun's disc is round wherever it is in the frame: drawn facing the camera, not as a world
sphere that the perspective stretches off the view's axis."""

from __future__ import annotations

import numpy as np
import pytest

from renderer.frame.state import frame_state
from renderer.gl.renderer import Renderer
from tests.conftest import tiny

W, H = 480, 270
SUN = (255, 128, 51)  # the albedo pass draws the disc in the sun's colour as given


def disc_extent(ctx, *overrides):
    """(half width, height above its centre) of the sun's disc in pixels, and its radius as the
    view's axis would see it. Measured above the centre: a low sun's lower half can be behind
    the land."""
    scene = tiny(f"output.width={W}", f"output.height={H}", "sun.color=[1.0,0.5,0.2]", *overrides)
    state = frame_state(scene, 0.0)
    pixels = Renderer(ctx, scene, "albedo").render(state)[..., :3].astype(int)
    disc = np.all(np.abs(pixels - SUN) <= 2, axis=-1)
    x, y, _ = state.camera.project(state.sun.position[None], W, H)[0]
    ys, xs = np.nonzero(disc)
    assert len(xs) and ys.min() > 0, "the disc's top is in the frame"
    half_width = 0.5 * (xs.max() - xs.min() + 1)
    above = y - ys.min()
    axis = H / 2 / np.tan(np.radians(state.camera.fov) / 2) * np.tan(state.sun.angular_radius)
    return half_width, above, axis


CASES = [(e, a) for e in (1, 4.5, 15, 25, 45, 60) for a in (0, 70, -70)] + [(25, 80), (60, -80)]


@pytest.mark.parametrize(("elevation", "azimuth"), CASES)
@pytest.mark.slow
def test_the_disc_is_round_anywhere_in_the_frame(ctx, elevation, azimuth):
    # framing.azimuth turns the camera across the sun, which the framing widens the view to keep
    # (to 140 degrees): there the disc is near the frame's edge, where a world sphere was an
    # ellipse twice as wide as high (88x42 pixels at 960x540, sun 25 up, azimuth 80).
    half_width, above, axis = disc_extent(
        ctx, f"sun.elevation={elevation}", f"framing.azimuth={azimuth}", "sun.radius=60"
    )
    assert half_width > 6  # big enough to measure to a pixel in 10%
    assert above == pytest.approx(half_width, rel=0.1)
    # As wide as the sun's angle, wherever it is.
    assert half_width == pytest.approx(axis, rel=0.1, abs=1.0)
