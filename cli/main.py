"""cappa: render the balloons of Cappadocia at sunset, headless.

Exit codes: 0 ok, 1 render or runtime failure, 2 bad usage or bad scene, 130 interrupted.
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
import time
from pathlib import Path

import click

from renderer import __version__
from renderer.errors import CappaError, SceneError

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


def load(scene_path, overrides, seed=None, size=None, fps=None, frames=None):
    from renderer.load import load_scene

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
    return load_scene(scene_path, extra)


def parse_frame_range(text: str | None, total: int) -> range:
    if text is None:
        return range(total)
    match = re.fullmatch(r"\s*(\d+)\s*-\s*(\d+)\s*", text)
    if not match:
        raise SceneError(f"--frame-range {text}: expected A-B, e.g. 0-99")
    a, b = int(match.group(1)), int(match.group(2))
    if not a <= b < total:
        raise SceneError(f"--frame-range {text}: needs 0 <= A <= B < {total} (the frame count)")
    return range(a, b + 1)


def pick_frame(scene, time_s: float | None, frame: int | None) -> tuple[float, int | None]:
    if (time_s is None) == (frame is None):
        raise SceneError("give exactly one of --time T or --frame K")
    if frame is not None:
        if frame < 0:
            raise SceneError(f"--frame {frame}: frames are numbered from 0")
        return scene.frame_time(frame), frame
    return time_s, None


def pass_option(func):
    from renderer.gl.renderer import PASSES

    return click.option(
        "--pass",
        "pass_name",
        type=click.Choice(PASSES),
        default="beauty",
        show_default=True,
        help="What to draw: the picture or a debug view.",
    )(func)


def device_option(func):
    return click.option(
        "--device",
        type=int,
        default=None,
        help="EGL device index (see `cappa info`); default: the driver's first.",
    )(func)


class CappaGroup(click.Group):
    """Prints cappa's errors as one clear message (no traceback) with the right exit code."""

    def main(self, *args, **kwargs):
        try:
            return super().main(*args, standalone_mode=False, **kwargs)
        except click.exceptions.Exit as exc:
            sys.exit(exc.exit_code)
        except click.ClickException as exc:
            exc.show()
            sys.exit(exc.exit_code)
        except click.exceptions.Abort:
            click.echo("cappa: interrupted", err=True)
            sys.exit(130)
        except CappaError as exc:
            click.echo(f"cappa: error: {exc}", err=True)
            sys.exit(exc.exit_code)
        except KeyboardInterrupt:
            click.echo("cappa: interrupted", err=True)
            sys.exit(130)


@click.group(cls=CappaGroup)
@click.version_option(__version__, prog_name="cappa")
def main():
    """Render the hot-air balloons of Cappadocia at sunset, headless and offline."""


@main.command()
@scene_arguments
@click.option(
    "-o",
    "--output",
    type=click.Path(),
    help="out.mp4, out.gif, frames/f_####.png or a folder; default out/<scene name>.mp4",
)
@click.option("--frame-range", metavar="A-B", help="Render only frames A..B (inclusive).")
@pass_option
@click.option("--crf", type=click.IntRange(0, 51), help="H.264 quality (lower is better).")
@click.option("--preset", help="x264 preset (ultrafast … veryslow).")
@device_option
@click.option("--quiet", is_flag=True, help="No progress output.")
@click.option("--json", "as_json", is_flag=True, help="Print the summary as one JSON object.")
def render(
    scene_path,
    overrides,
    seed,
    size,
    fps,
    frames,
    output,
    frame_range,
    pass_name,
    crf,
    preset,
    device,
    quiet,
    as_json,
):
    """Render a scene to a video or a PNG sequence."""
    started = time.perf_counter()
    if crf is not None:
        overrides += (f"output.crf={crf}",)
    if preset is not None:
        overrides += (f"output.preset={preset}",)
    scene = load(scene_path, overrides, seed, size, fps, frames)
    selected = parse_frame_range(frame_range, scene.output.frames)
    path = Path(output) if output else OUT_DIR / f"{scene.name}.mp4"
    from renderer.gl.context import create_context
    from renderer.gl.renderer import Renderer
    from renderer.pipeline import render_to_sink
    from renderer.sinks import open_sink

    o = scene.output
    sink = open_sink(path, o.width, o.height, o.fps, o.crf, o.preset)
    try:
        renderer = Renderer(create_context(device), scene, pass_name)
    except BaseException:
        sink.abort()
        raise
    from cli.progress import Progress

    progress = Progress(len(selected), quiet=quiet or as_json)
    stats = render_to_sink(scene, renderer, selected, sink, progress, started)
    summary = {
        "frames": stats.frames,
        "wall_s": round(stats.wall_s, 3),
        "fps": round(stats.fps, 3),
        "first_frame_s": round(stats.first_frame_s, 3),
        "output": str(sink.path),
        "size": f"{o.width}x{o.height}",
        "pass": pass_name,
    }
    if as_json:
        click.echo(json.dumps(summary))
    elif not quiet:
        click.echo(
            f"rendered {stats.frames} frames in {stats.wall_s:.1f}s "
            f"({stats.fps:.2f} fps) → {sink.path}"
        )


@main.command()
@scene_arguments
@click.option("--time", "time_s", type=float, help="Scene time in seconds.")
@click.option("--frame", type=int, help="Frame number (t = output.start + K / fps).")
@click.option("-o", "--output", type=click.Path(), required=True, help="Where to write the PNG.")
@pass_option
@device_option
def still(scene_path, overrides, seed, size, fps, frames, time_s, frame, output, pass_name, device):
    """Render one frame to a PNG."""
    from renderer.gl.context import create_context
    from renderer.gl.renderer import Renderer
    from renderer.motion import frame_state
    from renderer.sinks import write_png

    scene = load(scene_path, overrides, seed, size, fps, frames)
    t, k = pick_frame(scene, time_s, frame)
    path = Path(output)
    if path.suffix.lower() != ".png":
        raise SceneError(f"-o {output}: a still is a .png file")
    renderer = Renderer(create_context(device), scene, pass_name)
    pixels = renderer.render(frame_state(scene, t, k))
    path.parent.mkdir(parents=True, exist_ok=True)
    write_png(path, pixels, compress_level=6)
    click.echo(f"wrote {path} ({scene.output.width}x{scene.output.height}, t={t:g}s)")


@main.command()
@scene_arguments
def validate(scene_path, overrides, seed, size, fps, frames):
    """Check a scene file (and overrides) without rendering."""
    scene = load(scene_path, overrides, seed, size, fps, frames)
    o = scene.output
    click.echo(
        f"ok: {scene_path}: '{scene.name}', seed {scene.seed}, {o.width}x{o.height}, "
        f"{o.frames} frames at {o.fps:g} fps, {scene.balloons.count} balloons"
    )


@main.command()
def schema():
    """Print the scene file's JSON schema (for editors)."""
    from renderer.load import json_schema

    click.echo(json.dumps(json_schema(), indent=2))


@main.command()
@scene_arguments
@click.option("--time", "time_s", type=float, help="Scene time in seconds.")
@click.option("--frame", type=int, help="Frame number.")
def state(scene_path, overrides, seed, size, fps, frames, time_s, frame):
    """Print the state of one frame as JSON (the same numbers the renderer draws)."""
    from renderer.motion import frame_state
    from renderer.state_json import state_to_dict

    scene = load(scene_path, overrides, seed, size, fps, frames)
    t, k = pick_frame(scene, time_s, frame)
    click.echo(json.dumps(state_to_dict(scene, frame_state(scene, t, k)), indent=2))


@main.command()
@click.option("--json", "as_json", is_flag=True, help="One JSON object.")
@device_option
def info(as_json, device):
    """The GL context, the EGL devices and ffmpeg this machine gives cappa."""
    import imageio_ffmpeg

    from renderer.gl.context import context_info, create_context, egl_devices

    report: dict = {"cappa": __version__}
    try:
        ctx = create_context(device)
        report["gl"] = context_info(ctx)
        ctx.release()
    except CappaError as exc:
        report["gl"] = {"error": str(exc)}
    report["egl_devices"] = egl_devices()
    exe = imageio_ffmpeg.get_ffmpeg_exe()
    listing = subprocess.run([exe, "-hide_banner", "-encoders"], capture_output=True, text=True)
    encoders = [
        line.split()[1]
        for line in listing.stdout.splitlines()
        if line.startswith(" V") and len(line.split()) > 1
    ]
    report["ffmpeg"] = {
        "path": exe,
        "version": imageio_ffmpeg.get_ffmpeg_version(),
        "video_encoders": encoders,
    }
    if as_json:
        click.echo(json.dumps(report, indent=2))
        return
    gl = report["gl"]
    if "error" in gl:
        click.echo(f"GL:       {gl['error']}")
    else:
        click.echo(
            f"GL:       {gl['renderer']} ({gl['vendor']}), {gl['version']}, "
            f"MSAA up to {gl['max_samples']}x"
        )
    for d in report["egl_devices"]:
        kind = "software" if d.get("software") else (d.get("drm") or "device")
        click.echo(f"EGL:      device {d['index']}: {kind}")
    click.echo(f"ffmpeg:   {report['ffmpeg']['version']} ({exe})")
    wanted = [e for e in ("libx264", "libx265", "h264_nvenc", "gif", "png") if e in encoders]
    click.echo(f"encoders: {', '.join(wanted)} (+{len(encoders) - len(wanted)} more)")


if __name__ == "__main__":
    main()
