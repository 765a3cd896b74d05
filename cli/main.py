"""cappa: render the balloons of Cappadocia at sunset, headless.

Exit codes: 0 ok, 1 render or runtime failure, 2 bad usage or bad scene, 130 interrupted.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import click

from cli import batch
from cli.options import (
    OUT_DIR,
    OUTPUT_PATH,
    OUTPUTS_PATH,
    batch_options,
    device_option,
    load,
    parse_frame_range,
    pass_option,
    pick_frame,
    scene_arguments,
    warn,
    warn_unused_scheduler,
    worker_path,
)
from renderer import __version__, interrupts
from renderer.batch.plan import auto_jobs, shard_output
from renderer.errors import CappaError, OutputError, SceneError
from renderer.output.formats import FORMATS, GIF, MP4, check_output, default_output, format_of
from renderer.output.gif_timing import MAX_PLAYED_FPS
from renderer.scene.model import MAX_FRAMES, Output


class CappaGroup(click.Group):
    """Prints cappa's errors as one clear message (no traceback) with the right exit code."""

    def main(self, *args, **kwargs):
        from renderer.output.commit import cause, remove_temporaries

        interrupts.enter("working")  # SIGTERM like Ctrl-C, in every command
        interrupted = False
        try:
            return super().main(*args, standalone_mode=False, **kwargs)
        except click.exceptions.Exit as exc:
            sys.exit(exc.exit_code)
        except click.exceptions.NoArgsIsHelpError as exc:  # `cappa` alone: the help
            exc.show()
            sys.exit(exc.exit_code)
        except click.UsageError as exc:  # one line, as every other error (not click's four)
            where = f" (see `{exc.ctx.command_path} --help`)" if exc.ctx else ""
            click.echo(f"cappa: error: {exc.format_message()}{where}", err=True)
            sys.exit(exc.exit_code)
        except click.ClickException as exc:
            exc.show()
            sys.exit(exc.exit_code)
        except click.exceptions.Abort:
            click.echo("cappa: interrupted", err=True)
            interrupted = True
        except CappaError as exc:
            gone = _removed_working_folder() if isinstance(exc, OutputError) else None
            why = f" (the working folder {gone} was removed)" if gone else ""
            click.echo(f"cappa: error: {exc}{why}", err=True)
            sys.exit(exc.exit_code)
        except KeyboardInterrupt:
            click.echo("cappa: interrupted", err=True)
            interrupted = True
        except OSError as exc:  # a path no layer below named: still one line, never a traceback
            gone = None if exc.filename else _removed_working_folder()
            if gone:  # a relative path is looked up from it: os.getcwd() fails, naming nothing
                where = (
                    f"the working folder {gone} was removed, so no relative path leads anywhere: "
                )
            else:
                where = f"{exc.filename}: " if exc.filename else ""
            click.echo(f"cappa: error: {where}{cause(exc)}", err=True)
            sys.exit(1)
        finally:
            remove_temporaries()  # whatever an interrupt caught half-made
            interrupts.enter("finished")  # done or undone: a signal now changes nothing
        if interrupted:  # cleaned up: end now, 130, not by whatever the shutdown meets
            sys.stdout.flush()
            sys.stderr.flush()
            os._exit(130)


def _removed_working_folder() -> str | None:
    """The working folder's path if it was removed while cappa runs in it, else None."""
    try:
        os.getcwd()
        return None
    except OSError:
        pass
    try:
        return os.readlink("/proc/self/cwd").removesuffix(" (deleted)")
    except OSError:
        return os.environ.get("PWD") or "(unknown)"


@click.group(
    cls=CappaGroup, context_settings={"help_option_names": ["-h", "--help"], "show_default": True}
)
@click.version_option(__version__, prog_name="cappa")
def main():
    """Render the hot-air balloons of Cappadocia at sunset, headless and offline."""


@main.command()
@scene_arguments
@click.option(
    "-o",
    "--output",
    type=OUTPUTS_PATH,
    help=", ".join(
        f"frames/f_####{f.suffix}" if f.sequence else f"out{f.suffix}" for f in FORMATS.values()
    )
    + " or a folder; default out/<scene name>.mp4",  # fmt: skip
)
@click.option(
    "--frame-range",
    metavar="K|A-|A-B",
    help="Render only frame K, frames A to the last, or frames A..B (inclusive).",
)
@click.option("--shard", metavar="I/N", help="Only the I-th (1-based) of N contiguous chunks.")
@click.option(
    "--shard-index-env", metavar="VAR", help="Read the shard index (0-based) from $VAR instead."
)
@click.option("--shard-count", type=click.IntRange(1), help="N, with --shard-index-env.")
@click.option(
    "--chunks",
    type=click.IntRange(1, MAX_FRAMES),
    help="Split the frames into K jobs (default: 1 per worker).",
)
@batch_options
@pass_option
@click.option(
    "--crf",
    type=click.IntRange(0, 51),
    help=f"H.264 quality, lower is better (MP4 only) [default: output.crf, {Output.crf}]",
)
@click.option(
    "--preset",
    help=f"x264 preset, ultrafast … veryslow (MP4 only) [default: output.preset, {Output.preset}]",
)
@device_option
@click.option("--quiet", is_flag=True, help="No progress output.")
@click.option("--json", "as_json", is_flag=True, help="Print the summary as one JSON object.")
def render(scene_path, overrides, seed, size, fps, frames, output, frame_range, shard,
           shard_index_env, shard_count, chunks, jobs, executor, scheduler, resume, pass_name,
           crf, preset, device, quiet, as_json):  # fmt: skip
    """Render a scene to a video or a PNG sequence."""
    started = time.perf_counter()
    if crf is not None:
        overrides += (f"output.crf={crf}",)
    if preset is not None:
        overrides += (f"output.preset={preset}",)
    source, scene = load(scene_path, overrides, seed, size, fps, frames)
    span = parse_frame_range(frame_range, scene.output.frames)
    part = batch.parse_shard(shard, shard_index_env, shard_count)
    path = Path(output) if output else default_output(scene.name, OUT_DIR)
    kind = format_of(check_output(path, scene.output.width, scene.output.height))
    if kind is not MP4:
        for flag, value in (("--crf", crf), ("--preset", preset)):
            if value is not None:
                warn(f"{flag} {value}: ignored, only an MP4 output is H.264 (-o {path})")
    if kind is GIF and scene.output.fps > MAX_PLAYED_FPS:
        warn(
            f"output.fps={scene.output.fps:g}: a GIF's delays are in 1/100 s and browsers play "
            f"those under 2/100 s as 1/10 s: above {MAX_PLAYED_FPS:g} fps it plays slower there"
        )
    warn_unused_scheduler(executor, scheduler)
    if part is not None:
        path = shard_output(path, *part)
    job = batch.Job(source, worker_path(path, executor), span, part, pass_name, device, resume)
    threads = None
    if jobs is None and not chunks:
        jobs, threads = auto_jobs(scene, job, executor)
    jobs = jobs or 1
    if jobs > 1 or executor == "dask" or chunks:
        summary = batch.render_chunked(
            scene, job, jobs, executor, scheduler, chunks, quiet or as_json, threads
        )
    else:
        from cli.progress import Progress
        from renderer.batch.jobs import execute, select_frames

        frames = select_frames(
            scene.output.frames, span, part, kind.segment(scene.output.segment_frames)
        )
        progress = Progress(len(frames), quiet or as_json)
        try:
            summary = batch.summary(execute(job, progress, started, scene))
        finally:
            progress.close()
    summary.update(size=f"{scene.output.width}x{scene.output.height}", **{"pass": pass_name})
    if as_json:
        click.echo(json.dumps(summary))
    elif not quiet:
        click.echo(batch.said(summary))


@main.command()
@scene_arguments
@click.option("--time", "time_s", type=float, help="Scene time in seconds.")
@click.option(
    "--frame", type=int, help="Frame number (t = output.start + K / fps) [default: 0, or --time]"
)
@click.option("-o", "--output", type=OUTPUT_PATH, required=True, help="Where to write the PNG.")
@pass_option
@device_option
def still(scene_path, overrides, seed, size, fps, frames, time_s, frame, output, pass_name, device):
    """Render one frame to a PNG."""
    from renderer.batch.still import write_still
    from renderer.frame.passes import is_truth

    if is_truth(pass_name):
        raise SceneError(
            f"--pass {pass_name}: ground truth is rendered by `cappa render -o FOLDER/` "
            "(lossless PNGs, one folder a pass); a still is a picture pass"
        )
    source, scene = load(scene_path, overrides, seed, size, fps, frames)
    t, k = pick_frame(scene, time_s, frame)
    path = Path(output)
    write_still(source, scene, t, k, path, pass_name, device)
    click.echo(f"wrote {path} ({scene.output.width}x{scene.output.height}, t={t:g}s)")


@main.command()
@scene_arguments
@click.option(
    "-o",
    "--output",
    type=OUTPUTS_PATH,
    help="Check it for this output too, as render would; default out/<scene name>.mp4",
)
def validate(scene_path, overrides, seed, size, fps, frames, output):
    """Check a scene file (and overrides) without rendering: what `render` would refuse."""
    _, scene = load(scene_path, overrides, seed, size, fps, frames)
    path = Path(output) if output else default_output(scene.name, OUT_DIR)
    check_output(path, scene.output.width, scene.output.height)
    o = scene.output
    click.echo(
        f"ok: {scene_path}: '{scene.name}', seed {scene.seed}, {o.width}x{o.height}, "
        f"{o.frames} frames at {o.fps:g} fps, {scene.balloons.count} balloons"
    )


@main.command()
@scene_arguments
def config(scene_path, overrides, seed, size, fps, frames):
    """Print the resolved scene as YAML: defaults filled in, overrides applied, assets found.

    The output is itself a scene file that loads to the same scene (saved beside the scene file,
    or anywhere if its assets are bundled ones)."""
    from renderer.scene.config import scene_yaml

    source, scene = load(scene_path, overrides, seed, size, fps, frames)
    click.echo(scene_yaml(scene, source.base_dir), nl=False)


@main.command()
def scenes():
    """List the scenes that come with cappa: `cappa render NAME` finds them from any folder."""
    from renderer.resources import bundled_scenes

    for name, path in bundled_scenes().items():
        lines = path.read_text(encoding="utf-8").splitlines()
        about = lines[0].lstrip("# ").strip() if lines and lines[0].startswith("#") else ""
        click.echo(f"{name:<16} {about}".rstrip())


@main.command()
def schema():
    """Print the scene file's JSON schema (for editors)."""
    from renderer.scene.schema import json_schema

    click.echo(json.dumps(json_schema(), indent=2))


@main.command()
@scene_arguments
@click.option("--time", "time_s", type=float, help="Scene time in seconds.")
@click.option(
    "--frame", type=int, help="Frame number (t = output.start + K / fps) [default: 0, or --time]"
)
def state(scene_path, overrides, seed, size, fps, frames, time_s, frame):
    """Print the state of one frame as JSON (the same numbers the renderer draws)."""
    from renderer.frame.state import frame_state
    from renderer.frame.state_json import state_to_dict

    _, scene = load(scene_path, overrides, seed, size, fps, frames)
    t, k = pick_frame(scene, time_s, frame)
    click.echo(json.dumps(state_to_dict(scene, frame_state(scene, t, k)), indent=2))


@main.command()
@click.option("--json", "as_json", is_flag=True, help="One JSON object.")
@device_option
def info(as_json, device):
    """The GL context, the EGL devices and ffmpeg this machine gives cappa."""
    from renderer.batch.machine import egl_devices, gl_info

    report: dict = {"cappa": __version__}
    failure = None
    try:
        report["gl"] = gl_info(device)
    except CappaError as exc:
        failure = exc
        report["gl"] = {"error": str(exc)}
    if failure and not as_json:
        raise failure  # one line and a non-zero exit: `cappa info` serves as a health check
    report["egl_devices"] = egl_devices()
    try:
        report["ffmpeg"] = ffmpeg_info()
    except CappaError as exc:
        failure = failure or exc
        report["ffmpeg"] = {"error": str(exc)}
    if failure and not as_json:
        raise failure
    if as_json:
        click.echo(json.dumps(report, indent=2))
        if failure:
            sys.exit(failure.exit_code)
        return
    exe, encoders = report["ffmpeg"]["path"], report["ffmpeg"]["video_encoders"]
    gl = report["gl"]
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


def ffmpeg_info() -> dict:
    """The ffmpeg cappa runs: its path, version and video encoders (an EncoderError if there is
    none that runs)."""
    import imageio_ffmpeg

    from renderer.errors import EncoderError
    from renderer.output.ffmpeg import exe

    path = exe()
    try:
        listing = subprocess.run(
            [path, "-hide_banner", "-encoders"], capture_output=True, text=True, timeout=60
        )
        version = imageio_ffmpeg.get_ffmpeg_version()
    except (OSError, subprocess.SubprocessError) as exc:
        raise EncoderError(f"ffmpeg {path} does not run: {exc}") from None
    return {"path": path, "version": version, "video_encoders": video_encoders(listing.stdout)}


def video_encoders(listing: str) -> list[str]:
    """The video encoders' names in `ffmpeg -encoders` output: the rows below its legend's rule."""
    rows = listing.split("------", 1)[-1].splitlines() if "------" in listing else []
    return [row.split()[1] for row in rows if row.startswith(" V") and len(row.split()) > 1]


main.add_command(batch.variants)
main.add_command(batch.concat)

if __name__ == "__main__":
    main()
