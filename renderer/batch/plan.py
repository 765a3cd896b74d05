"""A chunked render as a plan of work units: `render --jobs N`, `--chunks K` and `--executor dask`.

`plan_render` works out, touching no file, what the CLI asked for: the output and its format, the
frames, the manifest of the whole, and the hidden `.NAME.parts/` folder where finished MP4 chunks
wait for their join. `ChunkPlan.units(k)` splits the frames into k contiguous chunks of whole
segments, one Job each, in frame order (the join order). `run_chunks` claims the output, runs the
units on an executor, and joins the parts (MP4, losslessly) or merges the chunks' manifests (a PNG
sequence); finished parts stay until the join succeeds, so `--resume` reuses them.
`auto_jobs` picks the local process count for `--jobs auto`.
"""

from __future__ import annotations

import os
import shutil
import time
import typing
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from renderer.batch.jobs import Job, Result, select_frames, split
from renderer.errors import CappaError, SceneError
from renderer.output import manifest
from renderer.output.commit import claim, own_folder
from renderer.output.formats import (
    Format,
    check_in_the_way,
    check_not_inputs,
    format_of,
    manifest_path,
    resolve_output,
)
from renderer.output.segments import store_of
from renderer.scene.model import Scene

if typing.TYPE_CHECKING:  # executors and the join: imported where a chunked render runs
    from renderer.batch.executors import OnFrames, OnResult

MIN_FRAMES_PER_PROCESS = 30  # below this, starting another render process costs more than it gives


@dataclass(frozen=True)
class ChunkPlan:
    job: Job  # the whole render as the CLI asked for it
    output: Path  # resolved: a file, or a PNG sequence's pattern
    kind: Format
    frames: range
    total: int  # the clip's frame count (a sequence's manifest names its range by it)
    align: int  # chunks are whole units of this many frames (an MP4's segments)
    work: manifest.Record  # what the whole render's manifest must say to be this render

    @property
    def record_file(self) -> Path:
        """The manifest of the whole render."""
        return manifest_path(self.output, self.frames, self.total)

    @property
    def parts_dir(self) -> Path:
        return store_of(self.output)

    def units(self, count: int) -> list[Job]:
        """`count` contiguous chunks of whole units (fewer if there are fewer units), in frame
        order: an MP4's into the parts folder, a sequence's into the pattern itself."""
        spans = split(self.frames, count, self.align)
        return [
            Job(self.job.scene, self._part(span), (span[0], span[-1]), None, self.job.pass_name,
                self.job.device, self.job.resume, f"chunk {n}/{len(spans)}",
                segments=str(self.parts_dir))
            for n, span in enumerate(spans, start=1)
        ]  # fmt: skip

    def _part(self, span: range) -> str:
        if not self.kind.joinable:
            return str(self.output)
        return str(self.parts_dir / f"part-{span[0]:07d}-{span[-1]:07d}{self.kind.suffix}")

    def finish(self, units: list[Job], results: list[Result], wall_s: float | None = None) -> None:
        """After every unit ran: the first failure is the render's; else join the MP4 parts in
        frame order (then drop the parts folder), or leave one manifest for a whole sequence.
        `wall_s`: how long the units took, side by side (the manifest's time)."""
        failed = [r for r in results if r.status == "failed"]
        if failed:
            worst = failed[0]
            error = CappaError(f"{worst.label or worst.output}: {worst.error}")
            error.exit_code = worst.exit_code or 1
            raise error
        if self.kind.joinable:
            from renderer.output.concat import join_parts

            run = None if wall_s is None else (wall_s, sum(r.frames for r in results))
            join_parts([Path(u.output) for u in units], self.output, False, self.frames, run)
            shutil.rmtree(self.parts_dir, ignore_errors=True)
        else:
            self._merge_manifests(units, wall_s, sum(r.frames for r in results))

    def _merge_manifests(self, units: list[Job], wall_s: float | None, drawn: int) -> None:
        """Chunks of a sequence each wrote PATTERN.A-B.json; leave one manifest for the whole."""
        spans = [typing.cast(tuple[int, int], u.frame_range) for u in units]  # chunks: all set
        files = [manifest_path(self.output, range(a, b + 1), self.total) for a, b in spans]
        records = [r for r in map(manifest.read, files) if r]
        if len(records) < len(files):
            return
        target = self.record_file
        manifest.write(target, manifest.merge(records, self.output, None, wall_s, drawn))
        for f in files:
            if f != target:
                f.unlink(missing_ok=True)


def plan_render(scene: Scene, job: Job) -> ChunkPlan:
    """What a chunked render of `job` covers; refused here if its output cannot be split or would
    replace one of its inputs."""
    output = resolve_output(Path(job.output))
    kind = format_of(output)
    if not kind.splittable:
        raise SceneError(f"-o {output}: a {kind.name.upper()} cannot be split into chunks")
    total, align = scene.output.frames, kind.segment(scene.output.segment_frames)
    frames = select_frames(total, job.frame_range, job.shard, align)
    plan = ChunkPlan(
        job, output, kind, frames, total, align, manifest.work(scene, frames, job.pass_name)
    )
    check_not_inputs(output, plan.record_file, [job.scene.source, *manifest.input_files(scene)])
    check_in_the_way(output, [plan.record_file], [plan.parts_dir] if kind.joinable else [])
    return plan


def run_chunks(
    plan: ChunkPlan,
    workers: int,
    executor: str = "local",
    scheduler: str | None = None,
    chunks: int | None = None,
    on_result: OnResult | None = None,
    on_frames: OnFrames | None = None,
    render_threads: int | None = None,
) -> tuple[list[Job], list[Result]]:
    """Claim the output, run the plan's units (`chunks` of them, else one per worker: local
    processes or a Dask cluster's threads) and finish it. Returns the units and their results."""
    from renderer.batch.executors import dask_client, run_dask, run_local

    started = time.perf_counter()
    output, record_file = plan.output, plan.record_file
    # The cluster first: one that cannot run anything is said before any file is touched.
    client = dask_client(scheduler) if executor == "dask" else None
    try:
        with claim(
            record_file if plan.kind.sequence else output, stale=[output.name, record_file.name]
        ):
            # --resume of a joined output that is already whole: nothing to do. (A sequence's
            # chunks each skip the frames already on disk themselves.) Checked only on
            # --resume: it hashes the whole output.
            if (
                plan.job.resume
                and plan.kind.joinable
                and manifest.is_complete_output(record_file, plan.work, output)
            ):
                return [], []
            if plan.kind.joinable:
                own_folder(plan.parts_dir)  # never a link planted in its place
            try:
                if client:
                    workers = sum(client.nthreads().values())
                    if not workers:  # gone since dask_client saw one
                        where = client.scheduler.address if client.scheduler else scheduler
                        raise CappaError(f"the Dask scheduler at {where} has no workers left")
                units = plan.units(chunks or workers)
                if client:
                    results = run_dask(units, client, on_result=on_result)
                else:
                    results = run_local(units, workers, False, on_result, on_frames, render_threads)
            finally:
                try:
                    plan.parts_dir.rmdir()  # only if no finished part is left for --resume
                except OSError:
                    pass
            plan.finish(units, results, time.perf_counter() - started)
    finally:
        if client:
            client.close()
    return units, results


# What splitting a render into single-threaded processes gave on llvmpipe, measured end to end
# against one process (benchmarks/README.md), by core count: the least and the most of the runs.
# `--jobs auto` splits only where even the least was faster; with no measurement, it does not.
MEASURED_SPLIT_SPEEDUP = {2: (0.85, 1.0)}  # 2 cores, 150 and 300 frames at 1280x720
MIN_SPEEDUP = 1.05  # below this a split is not worth its start-up, join and memory


def auto_jobs(
    scene: Scene,
    job: Job,
    executor: str,
    cores: int | None = None,
    gl_renderer: Callable[[], str] | None = None,
    measured: dict[int, tuple[float, float]] | None = None,
) -> tuple[int, int | None]:
    """(processes, llvmpipe threads each) for `--jobs auto`. `cores`: default os.cpu_count();
    `gl_renderer`: the GL's renderer string, asked only when it decides (it makes a context);
    `measured`: MEASURED_SPLIT_SPEEDUP.

    On a CPU, llvmpipe runs each frame's vertex work on one thread and only its rasterization on
    all, so several single-threaded processes can beat one, where a measurement on as many cores
    says so (on 2 cores it no longer does: 0.85-1.0x). A GPU, a GIF (no lossless join) or a short
    clip (each process costs about a second to start) renders in this process.
    """
    cores = cores if cores is not None else os.cpu_count() or 1
    least, _ = (MEASURED_SPLIT_SPEEDUP if measured is None else measured).get(cores, (0.0, 0.0))
    kind = format_of(resolve_output(Path(job.output)))
    align = kind.segment(scene.output.segment_frames)
    frames = select_frames(scene.output.frames, job.frame_range, job.shard, align)
    if executor != "local" or cores < 2 or not kind.splittable or least < MIN_SPEEDUP:
        return 1, None
    if len(frames) < 2 * MIN_FRAMES_PER_PROCESS:
        return 1, None
    name = gl_renderer() if gl_renderer else gl_renderer_name(job.device)
    if "llvmpipe" not in name.lower():
        return 1, None
    processes = min(cores, 4, len(frames) // MIN_FRAMES_PER_PROCESS)
    processes = len(split(frames, processes, align))  # no more than there are whole segments
    # Chunks are whole segments: fewer processes where one would get most of the frames anyway.
    while processes > 1 and max(map(len, split(frames, processes, align))) > 0.75 * len(frames):
        processes -= 1
    return processes, (max(1, cores // processes) if processes > 1 else None)


def gl_renderer_name(device: int | None) -> str:
    """The GL renderer on `device`; the context is kept for the render that follows here."""
    from renderer.batch.jobs import context_for
    from renderer.gl.context import context_info

    return str(context_info(context_for(device))["renderer"])


def shard_output(path: Path, i: int, n: int) -> Path:
    """A video shard gets its own file: `{shard}` in the name, else NAME.partIofN.mp4. Sequence
    shards write into the same numbered pattern as a full run."""
    width = len(str(n))
    name = path.name.replace("{shard}", f"{i:0{width}d}").replace("{shards}", str(n))
    if name != path.name or format_of(resolve_output(path)).sequence:
        return path.with_name(name)
    return path.with_name(f"{path.stem}.part{i:0{width}d}of{n}{path.suffix}")
