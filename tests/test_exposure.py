"""Crowds keep their colour: the exposure is metered down by the burners' light on the land, so
100 and 1,000 balloons leave the land's texture and the envelopes' colours, not white."""

from __future__ import annotations

import numpy as np
import pytest

from renderer.frame.exposure import burner_light, daylight, exposure
from renderer.frame.state import frame_state
from renderer.gl.renderer import Renderer
from tests.conftest import tiny

W, H = 320, 180
CLIPPED = 235  # every channel at or above: white


def ground_and_frame(ctx, *overrides):
    """The beauty frame, and where it shows the land (the height pass over limits 0-1: the land
    is grey there, balloons, chimneys and sky black; the camera is the same)."""
    size = f"output.width={W}", f"output.height={H}"
    scene = tiny(*size, *overrides)
    beauty = Renderer(ctx, scene).render(frame_state(scene, 0.0))[..., :3].copy()
    probe = tiny(*size, *overrides, "terrain.limits.low=0", "terrain.limits.high=1")
    height = Renderer(ctx, probe, "height").render(frame_state(probe, 0.0))[..., 0]
    return beauty, height > 0


@pytest.mark.slow
@pytest.mark.parametrize("count", [100, 1000])
def test_a_crowd_leaves_the_land_unclipped_and_textured(ctx, count):
    beauty, ground = ground_and_frame(ctx, f"balloons.count={count}")
    assert ground.mean() > 0.1
    clipped = (beauty.min(-1) >= CLIPPED)[ground].mean()
    assert clipped < 0.02, clipped
    # Still lit: the land is neither black nor flat.
    luma = beauty.astype(float) @ (0.2126, 0.7152, 0.0722)
    assert 40 < np.median(luma[ground]) < 200
    assert luma[ground].std() > 10


def test_the_default_fleet_keeps_the_scenes_exposure_and_a_crowd_is_metered_down():
    assert exposure(tiny()) == tiny().sky.exposure
    levels = [exposure(tiny(f"balloons.count={n}")) for n in (9, 100, 1000)]
    assert levels[0] > levels[1] > levels[2] > 0
    # The crowd's burner light grows with its count, the daylight does not.
    assert burner_light(tiny("balloons.count=1000")) > 50 * burner_light(tiny())
    assert daylight(tiny("balloons.count=1000")) == daylight(tiny())


def test_the_exposure_is_the_scenes_alone_the_same_for_every_frame_and_shard():
    scene = tiny("balloons.count=100")
    again = tiny("balloons.count=100", "output.start=60")
    assert exposure(scene) == exposure(again)
    assert exposure(tiny("balloons.count=100", "sky.exposure=2")) == pytest.approx(
        2 * exposure(scene)
    )
