"""The deferred path (a G-buffer, then one light pass per kind of surface) shades every pixel as
the forward path does, and only where it can: the lit passes with one sample."""

from __future__ import annotations

import numpy as np
import pytest

from renderer.frame.state import frame_state
from renderer.gl.renderer import Renderer, shades_deferred
from tests.conftest import tiny


@pytest.mark.slow
@pytest.mark.parametrize("pass_name", ["beauty", "sun-only", "points-only"])
def test_deferred_shading_matches_shading_as_drawn(ctx, pass_name):
    # Every kind of surface in view (terrain, land beyond, chimneys, envelopes, baskets), their
    # shadows, glow and haze; FXAA off so that pixels are compared as shaded.
    scene = tiny("balloons.count=40", "output.width=256", "output.height=144", "output.fxaa=false")
    state = frame_state(scene, 3.0)
    deferred = Renderer(ctx, scene, pass_name)
    forward = Renderer(ctx, scene, pass_name, deferred=False)
    assert deferred.lighting is not None and forward.lighting is None
    a, b = deferred.render(state).copy(), forward.render(state).astype(int)
    # The same floats through the same GLSL: equal here; a compiler may fuse differently.
    assert np.abs(a - b).max() <= 1 and (a != b).any(axis=2).mean() < 1e-3
    # …and the frame shows each kind: not a picture of one surface.
    kinds = np.frombuffer(deferred.canvas.gbuffer.textures[0].read(), "f4").reshape(144, 256, 4)
    assert set(np.unique(kinds[..., 3]).astype(int)) == {0, 1, 2, 3, 4}


def test_only_a_cpu_rasteriser_shades_deferred():
    llvmpipe = "llvmpipe (LLVM 15.0.6, 256 bits)"
    assert shades_deferred(llvmpipe, True, 1, 1280 * 720)
    assert not shades_deferred("NVIDIA H100 80GB HBM3/PCIe/SSE2", True, 1, 1280 * 720)
    assert not shades_deferred(llvmpipe, False, 1, 1280 * 720)  # a debug view
    assert not shades_deferred(llvmpipe, True, 4, 1280 * 720)
    assert not shades_deferred(llvmpipe, True, 1, 4096 * 2160)


@pytest.mark.slow
def test_only_lit_single_sample_frames_are_deferred(ctx):
    scene = tiny("output.width=64", "output.height=36")
    assert Renderer(ctx, scene).lighting is not None
    assert Renderer(ctx, scene, "normals").lighting is None  # a surface's data, drawn as it is
    msaa = tiny("output.width=64", "output.height=36", "output.samples=4")
    assert Renderer(ctx, msaa).lighting is None  # shaded per pixel and triangle, not per sample
    huge = tiny("output.width=4096", "output.height=2160")  # its G-buffer would pass 400 MB
    assert Renderer(ctx, huge).lighting is None
