"""Shared fixtures: one EGL context for the whole session (llvmpipe in CI), tiny scenes."""

from __future__ import annotations

import pytest

from renderer.load import load_scene_text
from renderer.resources import DEFAULT_SCENE


@pytest.fixture(scope="session")
def ctx():
    from renderer.gl.context import create_context

    context = create_context()
    # A standalone context has no default framebuffer; transform-feedback tests need one bound.
    scratch = context.simple_framebuffer((4, 4))
    scratch.use()
    yield context
    context.release()


@pytest.fixture(autouse=True)
def _gl_stays_clean(request):
    """Every GL test must leave the context without a pending error."""
    yield
    if "ctx" in request.fixturenames:
        context = request.getfixturevalue("ctx")
        assert context.error == "GL_NO_ERROR"


def tiny(*overrides: str, text: str | None = None, base_dir=None):
    """The default scene at 160×90 (no MSAA unless asked), with overrides."""
    source = DEFAULT_SCENE.read_text() if text is None else text
    return load_scene_text(
        source,
        ["output.width=160", "output.height=90", "output.samples=1", *overrides],
        base_dir=base_dir or DEFAULT_SCENE.parent,
    )
