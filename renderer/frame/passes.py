"""What a frame can show: the picture or a debug view, listed once; and the ground truth a
dataset takes beside it.

The list is read by the shaders (each pass is a generated `#define PASS_<NAME> <index>` that GLSL
compares `u_pass` with), by the renderer (which extra work a pass needs), by `--pass`, by the
docs' grid of passes and by the tests and golden images that go through every pass. A new pass is
a row here and the branch in the shaders that draws it.
"""

from __future__ import annotations

from dataclasses import dataclass

from renderer.errors import SceneError


@dataclass(frozen=True)
class Pass:
    name: str
    shows: str  # one line, for --help and the docs
    sun_shadows: bool = False  # the balloons' shadow map is drawn (the sun's light is shown)
    fxaa: bool = False  # output.fxaa may smooth it (debug views stay exact)
    lit: bool = False  # shaded by the lights (the rest show a surface's data, drawn as they are)

    @property
    def define(self) -> str:
        return "PASS_" + self.name.upper().replace("-", "_")


PASS_LIST = (
    Pass("beauty", "the picture", sun_shadows=True, fxaa=True, lit=True),
    Pass(
        "sun-only", "the sun's light alone (with the balloons' shadows)", sun_shadows=True, lit=True
    ),
    Pass("points-only", "the burners' point lights alone", lit=True),
    Pass("albedo", "surface colours, unlit"),
    Pass("normals", "world normals as colours"),
    Pass("height", "the terrain's texture blend factor as grey"),
)
PASSES = tuple(p.name for p in PASS_LIST)  # the names --pass accepts, in the docs' order


@dataclass(frozen=True)
class TruthPass:
    """A ground-truth pass: a lossless file per frame, worked out from one G-buffer readback
    (gl/truth.py: every surface's world position, kind, normal and index; frame/ground_truth.py)
    rather than drawn by a branch of its own, so any set of them draws the scene once a frame."""

    name: str
    shows: str
    encoding: str  # what its PNGs hold, for the docs and the manifest


TRUTH_LIST = (
    TruthPass(
        "depth",
        "distance along the view axis, lossless",
        "16-bit grey PNG: depth = value / depth_scale scene units (the manifest's; a power of two "
        "that fits the clip's far plane, 256 at most, as KITTI's); 0 = no surface (sky, sun)",
    ),
    TruthPass(
        "instance",
        "one id per balloon, basket and envelope alike; the sky, sun, terrain, chimneys",
        "16-bit grey PNG: 0 sky, 1 sun, 2 terrain and the land beyond, 3 chimneys, "
        "16 + i balloon i",
    ),
    TruthPass(
        "normals",
        "world normals, lossless",
        "16-bit RGB PNG: n = value / 65535 * 2 - 1 (unit length); 0,0,0 = no surface",
    ),
    TruthPass(
        "flow",
        "optical flow from frame k to k+1, the camera's motion included",
        "KITTI 16-bit RGB PNG: u, v = (value - 2^15) / 64 pixels, blue 1 where valid",
    ),
    TruthPass(
        "annotations",
        "the camera, each balloon's 3-D position, box, mask and visible fraction; the clip's COCO",
        "JSON a frame (annotations/frame_####.json), and annotations.json: COCO instances with "
        "RLE masks for the whole clip, written once every frame is there",
    ),
)
TRUTHS = tuple(p.name for p in TRUTH_LIST)


def parse_passes(text: str) -> tuple[str, ...]:
    """`--pass` as given: one picture pass, or ground-truth passes joined by commas, with at
    most one picture pass among them (its frames beside theirs); each once, in the order given.
    Anything else is a one-line error."""
    names = tuple(part.strip() for part in text.split(","))
    for name in names:
        if name not in PASSES and name not in TRUTHS:
            raise SceneError(f"--pass: unknown pass '{name}' (one of {', '.join(PASSES + TRUTHS)})")
    if len(set(names)) != len(names):
        raise SceneError(f"--pass {text}: a pass is named twice")
    pictures = [
        name for name in names if name in PASSES and (len(names) == 1 or name not in TRUTHS)
    ]
    if len(pictures) > 1:
        raise SceneError(
            f"--pass {text}: {' and '.join(pictures)} are both picture passes; one render draws "
            "one picture (ground-truth passes may go beside it)"
        )
    if names == ("annotations",):
        raise SceneError(
            f"--pass {text}: COCO's images need a pass of pixels beside the annotations to name "
            "(e.g. beauty,annotations or instance,annotations)"
        )
    return names


def is_truth(pass_name: str) -> bool:
    """Whether `--pass` (as given) asks for ground truth: files of data, a folder a pass. Alone,
    `normals` is the picture pass (the 8-bit view, as before); among others, its lossless file."""
    names = [part.strip() for part in pass_name.split(",")]
    return len(names) > 1 or names[0] in TRUTHS and names[0] not in PASSES


def picture_pass(passes: tuple[str, ...]) -> str | None:
    """The picture pass among ground-truth passes, if one is (`normals` there is ground truth)."""
    return next((name for name in passes if name in PASSES and name not in TRUTHS), None)


def pass_index(name: str) -> int:
    """The pass's number (u_pass); an unknown name is a one-line error naming the choices."""
    if name not in PASSES:
        raise SceneError(f"--pass: unknown pass '{name}' (one of {', '.join(PASSES)})")
    return PASSES.index(name)


def pass_defines() -> dict[str, int]:
    """`PASS_<NAME>: index` for every pass: prepended to every shader stage."""
    return {p.define: i for i, p in enumerate(PASS_LIST)}
