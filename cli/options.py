"""Arguments and options that several commands share, and the helpers that read them."""

from __future__ import annotations

import re
from pathlib import Path

import click

from renderer.errors import SceneError
from renderer.notices import warn
from renderer.scene.model import MAX_FRAMES, check_time

OUT_DIR = Path("out")


def scene_arguments(func):
    """SCENE [KEY=VALUE…] plus the shorthand flags; flags win over overrides of the same key."""
    options = [
        click.argument("scene_path", metavar="SCENE", type=click.Path(dir_okay=False)),
        click.argument("overrides", metavar="[KEY.PATH=VALUE]...", nargs=-1),
        click.option("--seed", type=int, help="Shorthand for seed=N."),
        click.option("--size", metavar="WxH", help="Shorthand for output.width/height."),
        click.option("--fps", type=float, help="Shorthand for output.fps=F."),
        click.option("--frames", type=int, help="Shorthand for output.frames=N."),
    ]
    for option in reversed(options):
        func = option(func)
    return func


def find_scene(name: str) -> Path:
    """A scene file by path, else by the name of a bundled scene (`cappa scenes` lists them)."""
    from renderer.resources import bundled_scenes

    path = Path(name)
    if path.exists():
        return path
    bundled = bundled_scenes()
    if name in bundled:
        return bundled[name]
    names = ", ".join(bundled) or "none"
    raise SceneError(f"{name}: no such scene file, nor a bundled scene (bundled: {names})")


def load(scene_path, overrides, seed=None, size=None, fps=None, frames=None):
    """The scene's source (text + overrides, what jobs carry) and the scene it loads to."""
    from renderer.batch.jobs import SceneSource

    scene_path = find_scene(scene_path)
    extra = list(overrides)
    if seed is not None:
        extra.append(f"seed={seed}")
    if size is not None:
        match = re.fullmatch(r"\s*(\d+)\s*[xX]\s*(\d+)\s*", size)
        if not match:
            raise SceneError(f"--size {size}: expected WIDTHxHEIGHT, e.g. 1280x720")
        extra += [f"output.width={match.group(1)}", f"output.height={match.group(2)}"]
    if fps is not None:
        extra.append(f"output.fps={fps}")
    if frames is not None:
        extra.append(f"output.frames={frames}")
    source = SceneSource.from_path(scene_path, extra)
    return source, source.load()


def parse_frame_range(text: str | None, total: int) -> tuple[int, int] | None:
    """`K` (one frame), `A-` (A to the last) or `A-B` (inclusive), as (A, B)."""
    if text is None:
        return None
    match = re.fullmatch(r"\s*(\d+)\s*(?:(-)\s*(\d+)?\s*)?", text)
    if not match:
        raise SceneError(f"--frame-range {text}: expected K, A- or A-B, e.g. 0-99")
    a = int(match.group(1))
    b = a if not match.group(2) else total - 1 if match.group(3) is None else int(match.group(3))
    if not a <= b < total:
        raise SceneError(f"--frame-range {text}: needs 0 <= A <= B < {total} (the frame count)")
    return a, b


def pick_frame(scene, time_s: float | None, frame: int | None) -> tuple[float, int | None]:
    """(t, k) from --time or --frame; neither: frame 0, at t = output.start."""
    if time_s is not None and frame is not None:
        raise SceneError("give one of --time T or --frame K, not both")
    if time_s is None and frame is None:
        frame = 0
    if frame is not None:
        if not 0 <= frame <= MAX_FRAMES:
            raise SceneError(f"--frame {frame}: frames are numbered from 0 to {MAX_FRAMES}")
        return check_time(scene.frame_time(frame), f"--frame {frame}"), frame
    assert time_s is not None  # neither given was made frame 0 above
    return check_time(time_s, f"--time {time_s}"), None


def pass_option(func):
    from renderer.frame.passes import PASS_LIST, TRUTH_LIST

    return click.option(
        "--pass",
        "pass_name",
        multiple=True,
        default=("beauty",),
        show_default=True,
        callback=_passes,
        help="What to draw: "
        + "; ".join(f"{p.name}, {p.shows}" for p in PASS_LIST)
        + ". Or ground truth, lossless PNGs in a folder a pass (-o frames/), several joined by "
        "commas or given as more --pass (drawn once a frame), one picture pass beside them if "
        "asked: " + "; ".join(f"{p.name}, {p.shows}" for p in TRUTH_LIST) + ".",
    )(func)


def _passes(ctx, param, value: tuple[str, ...]) -> str:
    """Every --pass given (each may join several by commas), checked as one list
    (frame/passes.parse_passes): the names joined by commas; none given, beauty. A repeated
    --pass adds its passes, where click would keep only the last."""
    from renderer.frame.passes import parse_passes

    try:
        return ",".join(parse_passes(",".join(value) or "beauty"))
    except SceneError as exc:
        raise click.BadParameter(str(exc).removeprefix("--pass: ")) from None


MAX_DEVICE = 1023  # EGL device indices: a bound, where the driver crashed on -2147483648


def device_option(func):
    return click.option(
        "--device",
        type=click.IntRange(0, MAX_DEVICE),
        default=None,
        help="EGL device index (see `cappa info`); default: the driver's first.",
    )(func)


MAX_JOBS = 256


class Jobs(click.ParamType):
    """A count of local worker processes, or `auto` (None: the command chooses)."""

    name = "N|auto"

    def convert(self, value, param, ctx):
        if value is None or value == "auto":
            return None
        if isinstance(value, int) or str(value).strip().isdigit():
            if 1 <= int(value) <= MAX_JOBS:
                return int(value)
        self.fail(f"{value!r}: expected a count from 1 to {MAX_JOBS} or 'auto'", param, ctx)


def warn_unused_scheduler(executor: str, scheduler: str | None) -> None:
    if scheduler and executor != "dask":
        warn(f"--scheduler {scheduler}: ignored without --executor dask")


def worker_path(path: str | Path, executor: str) -> str:
    """An output path as a worker must see it: a Dask worker runs in a folder of its own, so a
    relative path is made absolute here, where the user meant it."""
    return str(Path(path).absolute() if executor == "dask" else path)


def batch_options(func):
    """How work is spread: local processes or a Dask cluster, and what a failure does."""
    options = [
        click.option("--jobs", type=Jobs(), default="auto", show_default=True, metavar="N|auto",
                     help="Local worker processes, each with its own EGL context; auto: render "
                          "splits only where a measurement shows it faster (1 on a 2-core CPU), "
                          "variants runs 1."),
        click.option("--executor", type=click.Choice(["local", "dask"]), default="local",
                     show_default=True, help="Where the work runs."),
        click.option("--scheduler", metavar="ADDRESS",
                     help="Dask scheduler (default: $DASK_SCHEDULER_ADDRESS)."),
        click.option("--resume", is_flag=True,
                     help="Skip outputs (or PNG frames) that a matching manifest says are done."),
    ]  # fmt: skip
    for option in reversed(options):
        func = option(func)
    return func


class OutputPath(click.Path):
    """A path to write: an empty one is refused (it would quietly mean the default); with
    `sequences`, one that ends in '/' is a PNG sequence's folder."""

    def __init__(self, sequences: bool = False):
        super().__init__()
        self.sequences = sequences

    def convert(self, value, param, ctx):
        if isinstance(value, str) and not value.strip():
            self.fail("an empty path; name a file or a folder", param, ctx)
        from renderer.output.formats import FORMATS

        if isinstance(value, str) and value.endswith("/") and Path(value).suffix.lower() in FORMATS:
            # a.mp4/ would write the file a.mp4: the '/' says a folder was meant
            name = Path(value).name
            self.fail(
                f"{value}: a '/' at the end names a folder, but {name} is a file's name; drop"
                " the '/', or name the folder without a suffix",
                param,
                ctx,
            )
        if self.sequences and isinstance(value, str) and value.endswith("/"):
            # a folder, whatever its name looks like (out/v1.5/): pathlib would drop the '/' and
            # read '.5' as a file type
            value = str(Path(value) / "frame_####.png")
        return super().convert(value, param, ctx)


OUTPUT_PATH = OutputPath()  # a file
OUTPUTS_PATH = OutputPath(sequences=True)  # a file, or a PNG sequence's pattern or folder
