"""Batch work on the command line: shards, chunked renders, `cappa variants` and `cappa concat`."""

from __future__ import annotations

import json
import os
import re
import shlex
import sys
import time
from pathlib import Path

import click

from cli.options import (
    OUTPUT_PATH,
    OUTPUTS_PATH,
    batch_options,
    device_option,
    pass_option,
    scene_arguments,
    warn_unused_scheduler,
    worker_path,
)
from cli.options import load as load_scene_args
from cli.progress import Progress
from renderer.batch.jobs import Job, Result
from renderer.batch.plan import plan_render, run_chunks
from renderer.errors import SceneError
from renderer.output.formats import resolve_output
from renderer.scene.model import MAX_FRAMES

SHEET_WIDTH = 320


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


def summary(result: Result) -> dict:
    return {
        "status": result.status,
        "frames": result.frames,  # drawn by this run
        "kept": result.kept,  # of the output, drawn by an earlier run (a resume)
        "wall_s": round(result.wall_s, 3),
        "fps": round(result.fps, 3),
        "first_frame_s": round(result.first_frame_s, 3),
        "output": result.output,
    }


def render_chunked(
    scene, job: Job, jobs: int, executor: str, scheduler, chunks, quiet, render_threads=None
) -> dict:
    """One render split into chunks of whole segments (renderer/batch/plan.py), with progress."""
    started = time.perf_counter()
    plan = plan_render(scene, job)
    progress = Progress(len(plan.frames), quiet=quiet)

    def report(_, result: Result) -> None:
        if result.status == "failed" or (not quiet and executor == "dask"):
            progress.note(f"{result.label}: {result.status} {_detail(result)}")

    units, results = run_chunks(
        plan, jobs, executor, scheduler, chunks, report, progress, render_threads
    )
    done = sum(r.frames for r in results)
    wall = time.perf_counter() - started
    joined = bool(results)  # nothing ran: the output was whole already
    return {
        "status": "ok" if joined else "skipped",
        "frames": done,
        "kept": len(plan.frames) - done if joined else 0,
        "wall_s": round(wall, 3),
        "fps": round(done / wall, 3) if wall > 0 else 0.0,
        "first_frame_s": round(min((r.first_frame_s for r in results if r.frames), default=0), 3),
        "output": str(plan.output),
        "chunks": len(units),
    }


def said(summary: dict) -> str:
    """The summary line of a render: what it drew, what an earlier run had, how long it took."""
    if summary["status"] == "skipped":
        return f"up to date in {summary['wall_s']:.1f}s → {summary['output']}"
    did = f"rendered {plural(summary['frames'], 'frame')}"
    if summary.get("kept"):
        did += f" ({summary['kept']} kept from an earlier run)"
    rate = f" ({summary['fps']:.2f} fps)" if summary["frames"] else ""
    return f"{did} in {summary['wall_s']:.1f}s{rate} → {summary['output']}"


def _detail(result: Result) -> str:
    if result.status == "failed":
        return f"— {result.error}"
    if result.status == "ok":
        where = f" on {result.host}" if result.host else ""
        kept = f", {result.kept} kept" if result.kept else ""
        drawn = plural(result.frames, "frame")
        return f"({drawn}{kept}, {result.wall_s:.1f}s{where}) → {result.output}"
    return f"→ {result.output}"


@click.command()
@scene_arguments
@click.option(
    "--matrix",
    "axes",
    metavar="KEY=V1,V2,…",
    multiple=True,
    help="One axis of the sweep; repeat for the cartesian product.",
)
@click.option(
    "--sample",
    "samples",
    type=click.IntRange(1, 10_000),
    help="Draw N variants from the --range keys (with --matrix: N for each of its combinations).",
)
@click.option(
    "--range",
    "ranges",
    metavar="KEY=LOW:HIGH[:log]|V1,V2,…",
    multiple=True,
    help="A key --sample draws: between two numbers (log-uniform with :log), or from a list.",
)
@click.option(
    "--sample-seed",
    type=click.IntRange(0, 2**32 - 1),
    default=0,
    show_default=True,
    help="The seed of the --sample design (not the scene's seed).",
)
@click.option(
    "-o",
    "--output",
    "template",
    required=True,
    type=OUTPUTS_PATH,
    help="Output per variant, e.g. 'out/sweep/seed{seed}-n{balloons.count}.mp4'.",
)
@click.option("--list", "list_only", is_flag=True, help="Print the variants; render nothing.")
@click.option("--json", "as_json", is_flag=True, help="JSON: the list, or the final table.")
@click.option("--keep-going", is_flag=True, help="Render the rest after a failure.")
@click.option("--contact-sheet", type=OUTPUT_PATH, help="A PNG grid of stills.")
@click.option(
    "--index",
    "index_path",
    type=OUTPUT_PATH,
    help="A dataset index: one JSON line per variant (values, output, status), e.g. index.jsonl.",
)
@click.option("--sheet-frame", type=int, help="Frame shown on the sheet (default: the middle).")
@batch_options
@pass_option
@device_option
@click.option("--quiet", is_flag=True, help="Only failures and the table.")
def variants(scene_path, overrides, seed, size, fps, frames, axes, samples, ranges, sample_seed,
             template, list_only, as_json, keep_going, contact_sheet, index_path, sheet_frame, jobs,
             executor, scheduler, resume, pass_name, device, quiet):  # fmt: skip
    """Render the cartesian product of --matrix axes, or --sample N draws from --range keys (or
    both: N draws for each combination), one output per variant."""
    from renderer.batch.executors import run_jobs
    from renderer.batch.sampling import parse_range, sample, typed
    from renderer.batch.variants import check_outputs, parse_axis, plan, total_frames
    from renderer.output.formats import FORMATS, PNG

    if not axes and not samples:
        raise SceneError("variants: give --matrix KEY=V1,V2,… or --sample N with --range")
    if bool(samples) != bool(ranges):
        raise SceneError("--sample N and --range KEY=… go together: one draws from the other")
    if contact_sheet and FORMATS.get(Path(contact_sheet).suffix.lower()) is not PNG:
        raise SceneError(f"--contact-sheet {contact_sheet}: the sheet is a .png file")
    source, scene = load_scene_args(scene_path, overrides, seed, size, fps, frames)
    drawn = (
        sample(typed(source, [parse_range(r) for r in ranges]), samples, sample_seed)
        if samples
        else []
    )
    planned = plan(source, [parse_axis(a) for a in axes], template, drawn)
    check_outputs(planned, template, contact_sheet)
    if list_only:
        if as_json:
            entries = [listed(v, scene_path, pass_name, device, resume) for v in planned]
            click.echo(json.dumps(entries))
        else:
            for v in planned:
                click.echo(f"{v.index:>3}  {v.output}  {' '.join(v.overrides)}")
        return
    sheet_at = sheet_frame if sheet_frame is not None else scene.output.frames // 2
    if not 0 <= sheet_at < scene.output.frames:
        last = scene.output.frames - 1
        raise SceneError(f"--sheet-frame {sheet_at}: the clip's frames are 0 to {last}")
    thumbnail = (sheet_at, SHEET_WIDTH) if contact_sheet else None
    work = [
        Job(v.source, worker_path(v.output, executor), None, None, pass_name, device, resume,
            v.label, thumbnail)
        for v in planned
    ]  # fmt: skip
    count = len(work)
    warn_unused_scheduler(executor, scheduler)
    progress = Progress(total_frames(scene, planned), quiet or as_json)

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
    if index_path:
        from renderer.batch.dataset_index import write_index

        write_index(Path(index_path), planned, results)
    _print_table(results, wall, as_json)
    failed = [r for r in results if r.status in ("failed", "cancelled")]
    if failed:
        sys.exit(max((r.exit_code for r in failed), default=1) or 1)


def listed(variant, scene_path: str, pass_name: str, device: int | None, resume: bool) -> dict:
    """A variant as a whole job for a CI matrix: every override that makes it (the shared ones
    and the shorthands' before its matrix values, which win, as in `variants`), its output, and
    the `cappa render` command that renders exactly what `variants` would (run from the same
    folder: relative paths are from there)."""
    argv = ["cappa", "render", scene_path, *variant.source.overrides, "-o", variant.output]
    if pass_name != "beauty":
        argv += ["--pass", pass_name]
    if device is not None:
        argv += ["--device", str(device)]
    if resume:
        argv.append("--resume")
    return {
        "index": variant.index,
        "label": variant.label,
        "values": variant.values,
        "matrix": list(variant.overrides),
        "overrides": list(variant.source.overrides),
        "output": variant.output,
        "resolved_output": str(resolve_output(variant.output)),
        "argv": argv,
        "command": shlex.join(argv),
    }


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
@click.option("-o", "--output", required=True, type=OUTPUT_PATH, help="OUT.mp4")
@click.option(
    "--excerpt", is_flag=True, help="Join parts that are not the whole clip (its manifest says so)."
)
def concat(parts, output, excerpt):
    """Join MP4 parts (e.g. shards) losslessly into the whole clip, after checking they fit."""
    from renderer.output.concat import concat as join

    record = join([Path(p) for p in parts], Path(output), excerpt)
    held = record["frames"]
    what = "" if record.get("complete") else f", frames {held['first']}-{held['last']}: an excerpt"
    click.echo(f"joined {plural(len(parts), 'part')}, {plural(held['count'], 'frame')}{what}"
               f" → {output}")  # fmt: skip


def plural(count: int, noun: str) -> str:
    return f"{count} {noun}{'' if count == 1 else 's'}"
