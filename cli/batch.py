"""Batch work on the command line: shards, chunked renders, `cappa variants` and `cappa concat`."""

from __future__ import annotations

import json
import os
import re
import shutil
import sys
import time
from pathlib import Path

import click

from cli.options import (
    batch_options,
    device_option,
    pass_option,
    scene_arguments,
    warn_unused_scheduler,
    worker_path,
)
from cli.options import load as load_scene_args
from cli.progress import Progress
from renderer.batch.jobs import Job, Result, select_frames, split
from renderer.errors import CappaError, SceneError
from renderer.scene.model import MAX_FRAMES

SHEET_WIDTH = 320
MIN_FRAMES_PER_PROCESS = 30  # below this, starting another render process costs more than it gives


_SHARD = re.compile(r" *([0-9]{1,7}) */ *([0-9]{1,7}) *", re.ASCII)  # ASCII digits only


def parse_shard(shard: str | None, index_env: str | None, count: int | None):
    """(i, n), 1-based, from `--shard I/N` or from `--shard-index-env VAR --shard-count N`."""
    if shard and index_env:
        raise SceneError("give --shard I/N or --shard-index-env VAR, not both")
    if shard:
        match = _SHARD.fullmatch(shard)
        if not match:
            shown = ascii(shard if len(shard) <= 40 else shard[:37] + "...")[1:-1]
            raise SceneError(f"--shard {shown}: expected I/N, e.g. 2/4 (1-based)")
        i, n = int(match.group(1)), int(match.group(2))
        if not 1 <= i <= n <= MAX_FRAMES:
            raise SceneError(f"--shard {i}/{n}: needs 1 <= I <= N <= {MAX_FRAMES}")
        return i, n
    if index_env:
        if not count:
            raise SceneError(f"--shard-index-env {index_env}: needs --shard-count N")
        if count > MAX_FRAMES:
            raise SceneError(f"--shard-count {count}: at most {MAX_FRAMES}")
        raw = os.environ.get(index_env)
        if raw is None or not re.fullmatch(r" *[0-9]{1,7} *", raw, re.ASCII):
            shown = "unset" if raw is None else ascii(raw[:40])
            raise SceneError(
                f"--shard-index-env {index_env}: ${index_env} is {shown}, not a 0-based index"
            )
        if not int(raw) < count:
            shards = f"0..{count - 1}"
            raise SceneError(
                f"--shard-index-env {index_env}: ${index_env} is {int(raw)}, not {shards}"
            )
        return int(raw) + 1, count
    if count:
        raise SceneError("--shard-count needs --shard-index-env VAR")
    return None


def shard_output(path: Path, i: int, n: int) -> Path:
    """A video shard gets its own file: `{shard}` in the name, else NAME.partIofN.mp4. Sequence
    shards write into the same numbered pattern as a full run."""
    from renderer.output.formats import format_of, resolve_output

    width = len(str(n))
    name = path.name.replace("{shard}", f"{i:0{width}d}").replace("{shards}", str(n))
    if name != path.name or format_of(resolve_output(path)).sequence:
        return path.with_name(name)
    return path.with_name(f"{path.stem}.part{i:0{width}d}of{n}{path.suffix}")


def summary(result: Result) -> dict:
    return {
        "status": result.status,
        "frames": result.frames,
        "wall_s": round(result.wall_s, 3),
        "fps": round(result.fps, 3),
        "first_frame_s": round(result.first_frame_s, 3),
        "output": result.output,
    }


def _raise_first_failure(results: list[Result]) -> None:
    failed = [r for r in results if r.status == "failed"]
    if failed:
        worst = failed[0]
        error = CappaError(f"{worst.label or worst.output}: {worst.error}")
        error.exit_code = worst.exit_code or 1
        raise error


def auto_jobs(scene, job: Job, executor: str) -> tuple[int, int | None]:
    """How many local render processes, with how many llvmpipe threads each, for `--jobs auto`.

    On a CPU, llvmpipe runs each frame's vertex work on one thread and only its rasterization on
    all, so one process leaves cores idle: two single-threaded processes on 2 cores render about
    1.2× as fast (benchmarks/README.md). A GPU, a GIF (no lossless join) or a short clip (each
    process costs about a second to start) renders in this process.
    """
    from renderer.batch.jobs import context_for
    from renderer.gl.context import context_info

    cores = os.cpu_count() or 1
    kind = _format(job.output)
    align = kind.segment(scene.output.segment)
    frames = select_frames(scene.output.frames, job.frame_range, job.shard, align)
    if executor != "local" or cores < 2 or not kind.splittable:
        return 1, None
    if len(frames) < 2 * MIN_FRAMES_PER_PROCESS:
        return 1, None
    if "llvmpipe" not in context_info(context_for(job.device))["renderer"].lower():
        return 1, None
    processes = min(cores, 4, len(frames) // MIN_FRAMES_PER_PROCESS)
    # Chunks are whole segments: fewer processes where one would get most of the frames anyway.
    while processes > 1 and max(map(len, split(frames, processes, align))) > 0.75 * len(frames):
        processes -= 1
    return processes, (max(1, cores // processes) if processes > 1 else None)


def _format(output: str | Path):
    from renderer.output.formats import format_of, resolve_output

    return format_of(resolve_output(Path(output)))


def render_chunked(
    scene, job: Job, jobs: int, executor: str, scheduler, chunks, quiet, render_threads=None
) -> dict:
    """One render split into contiguous chunks of whole segments run by workers; MP4 chunks are
    joined losslessly into the same bytes as one process makes. Finished chunks stay (with
    manifests) until the join succeeds, so `--resume` reuses them."""
    from renderer.batch.executors import dask_client, run_dask, run_local
    from renderer.output import manifest
    from renderer.output.commit import claim
    from renderer.output.concat import join_parts
    from renderer.output.formats import check_not_inputs, manifest_path, resolve_output

    started = time.perf_counter()
    output = resolve_output(Path(job.output))
    kind = _format(output)
    if not kind.splittable:
        raise SceneError(f"-o {output}: a {kind.name.upper()} cannot be split into chunks")
    total, align = scene.output.frames, kind.segment(scene.output.segment)
    frames = select_frames(total, job.frame_range, job.shard, align)
    record_file = manifest_path(output, frames, total)
    check_not_inputs(output, record_file, [job.scene.source, *manifest.input_files(scene)])
    parts_dir = output.with_name(f".{output.name}.parts")
    with claim(record_file if kind.sequence else output, stale=[output.name, record_file.name]):
        client = dask_client(scheduler) if executor == "dask" else None
        try:
            workers = sum(client.nthreads().values()) if client else jobs
            spans = split(frames, chunks or workers, align)
            parts = [
                Job(job.scene,
                    str(parts_dir / f"part-{c[0]:07d}-{c[-1]:07d}{kind.suffix}") if kind.joinable
                    else str(output),
                    (c[0], c[-1]), None, job.pass_name, job.device, job.resume,
                    f"chunk {n}/{len(spans)}")
                for n, c in enumerate(spans, start=1)
            ]  # fmt: skip
            progress = Progress(len(frames), quiet=quiet)

            def report(_, result: Result) -> None:
                if result.status == "failed" or (not quiet and client):
                    progress.note(f"{result.label}: {result.status} {_detail(result)}")

            if client:
                results = run_dask(parts, client, on_result=report)
            else:
                results = run_local(parts, jobs, False, report, progress, render_threads)
        finally:
            if client:
                client.close()
            try:
                parts_dir.rmdir()  # only if no finished part is left for --resume
            except OSError:
                pass
        _raise_first_failure(results)
        if kind.joinable:
            join_parts([Path(p.output) for p in parts], output)
            shutil.rmtree(parts_dir, ignore_errors=True)
        else:
            _merge_sequence_manifests(output, spans, frames, total)
    done = sum(r.frames for r in results)
    wall = time.perf_counter() - started
    status = "ok" if done else "skipped"
    return {
        "status": status,
        "frames": done,
        "wall_s": round(wall, 3),
        "fps": round(done / wall, 3) if wall > 0 else 0.0,
        "first_frame_s": round(min((r.first_frame_s for r in results if r.frames), default=0), 3),
        "output": str(output),
        "chunks": len(spans),
    }


def _merge_sequence_manifests(pattern: Path, spans: list[range], frames: range, total: int):
    """Chunks of a sequence each wrote PATTERN.A-B.json; leave one manifest for the whole."""
    from renderer.output import manifest
    from renderer.output.formats import manifest_path

    files = [manifest_path(pattern, span, total) for span in spans]
    records = [manifest.read(f) for f in files]
    if not all(records):
        return
    target = manifest_path(pattern, frames, total)
    manifest.write(target, manifest.merge(records, pattern))
    for f in files:
        if f != target:
            f.unlink(missing_ok=True)


def _detail(result: Result) -> str:
    if result.status == "failed":
        return f"— {result.error}"
    if result.status == "ok":
        where = f" on {result.host}" if result.host else ""
        return f"({result.frames} frames, {result.wall_s:.1f}s{where}) → {result.output}"
    return f"→ {result.output}"


@click.command()
@scene_arguments
@click.option(
    "--matrix",
    "axes",
    metavar="KEY=V1,V2,…",
    multiple=True,
    required=True,
    help="One axis of the sweep; repeat for the cartesian product.",
)
@click.option(
    "-o",
    "--output",
    "template",
    required=True,
    help="Output per variant, e.g. 'out/sweep/seed{seed}-n{balloons.count}.mp4'.",
)
@click.option("--list", "list_only", is_flag=True, help="Print the variants; render nothing.")
@click.option("--json", "as_json", is_flag=True, help="JSON: the list, or the final table.")
@click.option("--keep-going", is_flag=True, help="Render the rest after a failure.")
@click.option("--contact-sheet", type=click.Path(), help="A PNG grid of stills.")
@click.option("--sheet-frame", type=int, help="Frame shown on the sheet (default: the middle).")
@batch_options
@pass_option
@device_option
@click.option("--quiet", is_flag=True, help="Only failures and the table.")
def variants(scene_path, overrides, seed, size, fps, frames, axes, template, list_only, as_json,
             keep_going, contact_sheet, sheet_frame, jobs, executor, scheduler, resume, pass_name,
             device, quiet):  # fmt: skip
    """Render the cartesian product of --matrix axes, one output per variant."""
    from renderer.batch.executors import run_jobs
    from renderer.batch.variants import parse_axis, plan
    from renderer.output.formats import FORMATS, PNG

    if contact_sheet and FORMATS.get(Path(contact_sheet).suffix.lower()) is not PNG:
        raise SceneError(f"--contact-sheet {contact_sheet}: the sheet is a .png file")
    source, scene = load_scene_args(scene_path, overrides, seed, size, fps, frames)
    planned = plan(source, [parse_axis(a) for a in axes], template)
    _check_variant_outputs(planned, template, contact_sheet)
    if list_only:
        if as_json:
            listing = [
                {"index": v.index, "label": v.label, "values": v.values,
                 "overrides": list(v.overrides), "output": v.output}
                for v in planned
            ]  # fmt: skip
            click.echo(json.dumps(listing))
        else:
            for v in planned:
                click.echo(f"{v.index:>3}  {v.output}  {' '.join(v.overrides)}")
        return
    sheet_at = sheet_frame if sheet_frame is not None else scene.output.frames // 2
    thumbnail = (sheet_at, SHEET_WIDTH) if contact_sheet else None
    work = [
        Job(v.source, worker_path(v.output, executor), None, None, pass_name, device, resume,
            v.label, thumbnail)
        for v in planned
    ]  # fmt: skip
    count = len(work)
    warn_unused_scheduler(executor, scheduler)
    progress = Progress(_total_frames(scene, planned, axes), quiet or as_json)

    def report(i: int, result: Result) -> None:
        if not quiet or result.status == "failed":
            progress.note(f"[{i + 1}/{count}] {result.status}: {result.label} {_detail(result)}")

    started = time.perf_counter()
    try:
        results = run_jobs(work, executor, jobs or 1, scheduler, keep_going, report, progress)
    finally:
        progress.close()
    wall = time.perf_counter() - started
    if contact_sheet:
        from renderer.output.contact_sheet import contact_sheet as make_sheet

        cells = [(f"{r.label} ({r.status})" if r.status != "ok" else r.label, r.thumbnail)
                 for r in results]  # fmt: skip
        columns, rows = make_sheet(cells, Path(contact_sheet))
        click.echo(f"contact sheet: {contact_sheet} ({columns}x{rows})", err=True)
    _print_table(results, wall, as_json)
    failed = [r for r in results if r.status in ("failed", "cancelled")]
    if failed:
        sys.exit(max((r.exit_code for r in failed), default=1) or 1)


def _total_frames(scene, planned, axes) -> int:
    """Frames all variants render together (each loads again only if the sweep varies them)."""
    if any(axis.partition("=")[0].strip() == "output.frames" for axis in axes):
        return sum(v.source.load().output.frames for v in planned)
    return scene.output.frames * len(planned)


def _check_variant_outputs(planned, template: str, contact_sheet: str | None) -> None:
    """Every variant's output stays in the template's folder, and no two outputs (or a variant
    and the contact sheet) are one file, even where case does not count."""
    from renderer.output.formats import check_distinct, inside, resolve_output, template_folder

    base = template_folder(template)
    for v in planned:
        inside(v.output, base, f"variant {v.index} ({v.label})")
    outputs = [(f"variant {v.index} ({v.label})", resolve_output(v.output)) for v in planned]
    if contact_sheet:
        outputs.append(("--contact-sheet", Path(contact_sheet)))
    check_distinct(outputs)


def _print_table(results: list[Result], wall: float, as_json: bool) -> None:
    if as_json:
        rows = [dict(summary(r), label=r.label, error=r.error) for r in results]
        click.echo(json.dumps({"wall_s": round(wall, 3), "variants": rows}))
        return
    label_w = max(len("variant"), *(len(r.label) for r in results))
    click.echo(f"{'variant':<{label_w}}  {'status':<9} {'time':>8}  output")
    for r in results:
        took = f"{r.wall_s:7.1f}s" if r.status != "cancelled" else "       -"
        click.echo(f"{r.label:<{label_w}}  {r.status:<9} {took}  {r.output}")
        if r.error:
            click.echo(f"{'':<{label_w}}  {r.error}")
    ok = sum(r.status in ("ok", "skipped") for r in results)
    click.echo(f"{ok}/{len(results)} done in {wall:.1f}s")


@click.command()
@click.argument("parts", nargs=-1, required=True, type=click.Path())
@click.option("-o", "--output", required=True, type=click.Path(), help="OUT.mp4")
def concat(parts, output):
    """Join MP4 parts (e.g. shards) losslessly, after checking they fit together."""
    from renderer.output.concat import concat as join

    record = join([Path(p) for p in parts], Path(output))
    frames = record["frames"]["count"]
    click.echo(f"joined {len(parts)} parts, {frames} frames → {output}")
