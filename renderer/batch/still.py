"""One frame to a PNG (`cappa still`), claimed and written like every other output."""

from __future__ import annotations

from pathlib import Path

from renderer.batch.jobs import SceneSource
from renderer.errors import SceneError
from renderer.frame.state import frame_state
from renderer.gl.context import create_context
from renderer.gl.renderer import Renderer
from renderer.output.commit import claim
from renderer.output.formats import FORMATS, PNG, check_not_inputs
from renderer.output.manifest import input_files
from renderer.output.sinks import write_png
from renderer.scene.model import Scene


def write_still(
    source: SceneSource,
    scene: Scene,
    t: float,
    frame: int | None,
    path: Path,
    pass_name: str = "beauty",
    device: int | None = None,
) -> None:
    """The frame at scene time `t` (frame number `frame`, if it is one) as a PNG at `path`."""
    if FORMATS.get(path.suffix.lower()) is not PNG:
        raise SceneError(f"-o {path}: a still is a .png file")
    check_not_inputs(path, path, [source.source, *input_files(scene)])
    with claim(path):
        renderer = Renderer(create_context(device), scene, pass_name)
        pixels = renderer.render(frame_state(scene, t, frame))
        write_png(path, pixels, compress_level=6)
