"""One unit of batch work: render (part of) one scene to one output, with its manifest.

A Job is plain, picklable data (the scene's text, not a loaded Scene, so a Dask worker on another
machine resolves bundled assets from its own install), and `run_job` is the one function every
executor calls: in this process, in a local worker process, or on a Dask worker. Frame k is a pure
function of (scene, k), so any split of the frames gives the same pixels as a full run.
"""

from __future__ import annotations

import contextlib
import itertools
import os
import platform
import threading
import time
import traceback
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from renderer import interrupts
from renderer.errors import CappaError, Interrupted, SceneError
from renderer.frame.passes import is_truth, parse_passes
from renderer.output import ffmpeg, manifest
from renderer.output.commit import claim, clean_stale, commit, discard, remove_temporaries
from renderer.output.formats import (
    check_in_the_way,
    check_not_inputs,
    check_output,
    files_of,
    format_of,
    manifest_path,
)
from renderer.output.pass_folders import (
    PassFolders,
    coco_file,
    frame_digest,
    pass_files,
    stale_in_pass_folders,
)
from renderer.output.segments import SegmentStore, store_of
from renderer.output.sinks import MIN_SEGMENT, FrameSink, PngSequence
from renderer.scene.load import load_scene_text
from renderer.scene.model import Scene
from renderer.scene.yaml_reader import read_scene_file

if TYPE_CHECKING:
    import moderngl

    from renderer.gl.renderer import Renderer
    from renderer.gl.truth import TruthRenderer

OnFrame = Callable[[int], None]  # called with each frame rendered (`expect(n)`: n to render)


@dataclass(frozen=True)
class SceneSource:
    """A scene file's text and where it came from, plus the overrides to apply and the folder
    they were given in (their relative paths are from there, on whichever worker loads it)."""

    text: str
    source: str
    base_dir: str | None = None
    name: str | None = None
    overrides: tuple[str, ...] = ()
    command_dir: str | None = None

    @classmethod
    def from_path(cls, path: str | Path, overrides: Iterable[str] = ()) -> SceneSource:
        path = Path(path)
        text = read_scene_file(path)  # bounded: size, encoding, regular file
        folder = str(path.resolve().parent)
        try:
            here: str | None = os.getcwd()
        except OSError:  # the current folder was removed: overrides' relative paths find nothing
            here = None
        return cls(text, str(path), folder, path.stem, tuple(overrides), here)

    def with_overrides(self, extra: Iterable[str]) -> SceneSource:
        return replace(self, overrides=self.overrides + tuple(extra))

    def load(self) -> Scene:
        return load_scene_text(
            self.text, self.overrides, self.source, self.base_dir, self.name, self.command_dir
        )


def select_frames(
    total: int,
    frame_range: tuple[int, int] | None = None,
    shard: tuple[int, int] | None = None,
    align: int = 1,
) -> range:
    """Frames A..B (inclusive) of the run, then the i-th (1-based) of n contiguous chunks, each
    made of whole units of `align` frames (MP4 segments: [m·align, (m+1)·align), clipped to the
    range), so that every split of the work encodes the same segments."""
    frames = range(total)
    if frame_range is not None:
        a, b = frame_range
        if not 0 <= a <= b < total:
            raise SceneError(f"--frame-range {a}-{b}: needs 0 <= A <= B < {total} (frame count)")
        frames = range(a, b + 1)
    if shard is not None:
        i, n = shard
        if not 1 <= i <= n:
            raise SceneError(f"--shard {i}/{n}: needs 1 <= i <= n")
        units = len(unit_bounds(frames, align)) - 1
        if n > units:
            if align == 1:
                raise SceneError(f"--shard {i}/{n}: only {units} frames to split into {n} shards")
            fits = segment_for(frames, n)
            allow = (
                f"output.segment={fits} would allow {n}"
                if fits
                else f"no segment of {MIN_SEGMENT} frames or more allows {n}"
            )
            raise SceneError(
                f"--shard {i}/{n}: {len(frames)} frames make only {units} MP4 segments of {align} "
                f"frames (output.segment), and shards are whole segments; {allow} shards"
            )
        frames = split(frames, n, align)[i - 1]
    return frames


def unit_bounds(frames: range, align: int) -> list[int]:
    """Where the units of `align` frames in `frames` start, and where the last one ends. No unit
    at either end is shorter than MIN_SEGMENT frames (it joins its neighbour): x264 delays the
    timestamps of a stream by its B-frame depth only once it has that many frames, and segments
    joined with different delays would not play at an even pace."""
    start, stop = frames.start, frames.stop
    inner = list(range((start // align + 1) * align, stop, align))
    if align > 1:
        while inner and inner[0] - start < MIN_SEGMENT:
            inner.pop(0)
        while inner and stop - inner[-1] < MIN_SEGMENT:
            inner.pop()
    return [start, *inner, stop]


def segment_for(frames: range, count: int) -> int | None:
    """The longest MP4 segment that splits `frames` into `count` shards, if any does."""
    for align in range(len(frames) // count, MIN_SEGMENT - 1, -1):
        if len(unit_bounds(frames, align)) - 1 >= count:
            return align
    return None


def split(frames: range, count: int, align: int = 1) -> list[range]:
    """`frames` as `count` contiguous chunks of whole units, balanced by units (fewer chunks
    where there are fewer units)."""
    bounds = unit_bounds(frames, align)
    units = len(bounds) - 1
    count = min(count, units)
    return [
        range(bounds[units * c // count], bounds[units * (c + 1) // count]) for c in range(count)
    ]


@dataclass(frozen=True)
class Job:
    scene: SceneSource
    output: str
    frame_range: tuple[int, int] | None = None  # inclusive; None: the whole run
    shard: tuple[int, int] | None = None  # (i, n), 1-based
    pass_name: str = "beauty"
    device: int | None = None
    resume: bool = False
    label: str = ""
    thumbnail: tuple[int, int] | None = None  # (frame, width): a small still for a contact sheet
    segments: str | None = None  # where an MP4's finished segments wait (default: store_of)


@dataclass
class Result:
    label: str
    output: str
    status: str  # "ok", "skipped" (resumed: already complete) or "failed"
    frames: int = 0  # drawn by this run
    kept: int = 0  # frames of the output that an earlier run drew (a resume)
    wall_s: float = 0.0
    first_frame_s: float = 0.0
    error: str | None = None
    exit_code: int = 0
    host: str = ""  # machine:pid of the process that rendered it
    thumbnail: np.ndarray | None = field(default=None, repr=False)

    @property
    def fps(self) -> float:
        return self.frames / self.wall_s if self.wall_s > 0 and self.frames else 0.0


_local = threading.local()


def context_for(device: int | None) -> moderngl.Context:
    """One EGL context per thread and device, kept for the next job (contexts cost ~0.1 s).

    It is made current each time it is handed out: GL calls go to the thread's current context,
    and one made since (another device's, a test's) would otherwise receive them."""
    from renderer.gl.context import create_context

    contexts: dict[int | None, moderngl.Context] | None = getattr(_local, "contexts", None)
    if contexts is None:
        contexts = _local.contexts = {}
    if device not in contexts:
        contexts[device] = create_context(device)
    # Entering makes it current (its __exit__ would leave none current); the stub is unannotated.
    contexts[device].__enter__()  # type: ignore[no-untyped-call]
    return contexts[device]


def execute(
    job: Job,
    on_frame: OnFrame | None = None,
    started: float | None = None,
    scene: Scene | None = None,
) -> Result:
    """Render a job here and now; CappaErrors propagate (the CLI turns them into exit codes).
    `scene`: job.scene already loaded, where the caller has it (a load reads every asset's
    header)."""
    started = time.perf_counter() if started is None else started
    scene = job.scene.load() if scene is None else scene
    o = scene.output
    output = check_output(Path(job.output), o.width, o.height)  # refused before anything starts
    kind = format_of(output)
    if job.shard is not None and not kind.splittable:
        raise SceneError(f"-o {output}: a {kind.name.upper()} cannot be split into shards")
    if not kind.sequence:
        ffmpeg.exe()  # none to encode with is said now, not after the first frame
    frames = select_frames(o.frames, job.frame_range, job.shard, kind.segment(o.segment_frames))
    manifest_file = manifest_path(output, frames, o.frames)
    check_not_inputs(output, manifest_file, [job.scene.source, *manifest.input_files(scene)])
    # A sequence is claimed by its manifest (shards of one pattern run side by side), a file
    # by itself; either way the lock covers the files and the manifest.
    passes, truth = parse_passes(job.pass_name), is_truth(job.pass_name)
    if truth and not kind.sequence:
        raise SceneError(
            f"-o {output}: ground-truth passes ({job.pass_name}) are PNG sequences, one folder "
            "each: give a folder or a frame pattern (frames/f_####.png)"
        )
    frame_files = pass_files(output, passes, frames) if truth else None
    owned = (frame_files or files_of(output, frames)) + [manifest_file]
    store = [Path(job.segments) if job.segments else store_of(output)] if kind.joinable else []
    check_in_the_way(output, owned if kind.sequence else [manifest_file], store)
    with claim(manifest_file if kind.sequence else output, stale=[p.name for p in owned]):
        for folder, names in stale_in_pass_folders(output, passes, frame_files or []).items():
            clean_stale(folder, names)  # what a killed run left in the passes' folders
        return _render_claimed(job, scene, output, frames, manifest_file, on_frame, started)


def _render_claimed(
    job: Job,
    scene: Scene,
    output: Path,
    frames: range,
    manifest_file: Path,
    on_frame: OnFrame | None,
    started: float,
) -> Result:
    from renderer.gl.context import context_info
    from renderer.gl.renderer import Renderer
    from renderer.gl.truth import TruthRenderer
    from renderer.pipeline import render_to_sink

    o, kind = scene.output, format_of(output)
    passes, truth = parse_passes(job.pass_name), is_truth(job.pass_name)
    expected = manifest.work(scene, frames, job.pass_name)
    spans = segment_spans(frames, kind.segment(o.segment_frames))
    store = SegmentStore(Path(job.segments) if job.segments else store_of(output), expected)
    kept: dict[int, Path] = {}  # an MP4's segments that an earlier run of this work finished
    todo: Sequence[int] = frames
    if job.resume and not kind.sequence:
        if manifest.is_complete_output(manifest_file, expected, output):
            todo = range(0)
        elif kind.joinable:
            kept = {n: p for n, span in enumerate(spans) if (p := store.kept(span)) is not None}
            todo = [k for n, span in enumerate(spans) if n not in kept for k in span]
    done: dict[int, str] = {}
    if job.resume and kind.sequence:
        if truth:
            done = manifest.frames_done(output, expected, lambda k: frame_digest(output, passes, k))
        else:
            done = manifest.frames_done(
                output, expected, lambda k: manifest.frame_digest(files_of(output, [k])[0])
            )
        todo = [k for k in frames if k not in done]

    expect = getattr(on_frame, "expect", None)  # a progress display: the frames to draw
    if expect is not None and len(todo) != len(frames):
        expect(len(todo))
    result = Result(job.label, str(output), "skipped", host=f"{platform.node()}:{os.getpid()}")
    clip = manifest.work(scene, range(o.frames), job.pass_name)  # what the clip's COCO is of
    if not todo and truth:  # its COCO, if a race of shards left none
        commit(coco_file(output, passes, scene, clip, set()))
    if not todo and not kept and job.thumbnail is None:
        result.wall_s = time.perf_counter() - started
        return result
    ctx = context_for(job.device)
    renderer: Renderer | TruthRenderer | None = None
    try:
        if truth:
            renderer = TruthRenderer(ctx, scene, passes)
        else:
            renderer = Renderer(ctx, scene, job.pass_name)
        if todo or kept:
            record = manifest.new_manifest(
                scene, job.scene.source, job.scene.overrides, output, expected, context_info(ctx)
            )
            record["used"] = renderer.used  # where the GL could not do what the scene asks
            if isinstance(renderer, TruthRenderer):
                record["ground_truth"] = renderer.describe()
            if kind.joinable:  # parts join bit-exactly only on these bounds
                record["segment_frames"] = o.segment_frames
            starts = [span[0] for span in spans]
            sink: FrameSink
            if truth:
                sink = PassFolders(output, passes, scene)
            elif kind.joinable:
                sink = kind.open(output, o.width, o.height, o.fps, o.crf, o.preset, starts, kept,
                                 lambda n, finished: store.keep(spans[n], finished))  # fmt: skip
            else:
                sink = kind.open(output, o.width, o.height, o.fps, o.crf, o.preset, starts)
            journal = None
            if isinstance(sink, PngSequence):  # PNGs land one by one: each recorded as it lands
                journal = manifest.FrameJournal(manifest_file, record, done)
                journal.flush()
                sink.on_written = journal.note
            try:
                stats = render_to_sink(scene, renderer, todo, sink, on_frame, started)
            except BaseException:
                if journal is not None:  # the frames it finished, for --resume
                    with contextlib.suppress(Exception):
                        journal.flush()
                raise
            content = stats.files[0][0] if stats.files and not kind.sequence else None
            files = list(stats.files)
            try:
                if truth and journal is not None:
                    # This run's frames in its manifest first: of shards ending side by side,
                    # the last to look sees every other's, and writes the clip's COCO.
                    journal.flush()
                    files += coco_file(output, passes, scene, clip, set(todo))
                final = manifest.finish(
                    record, output, stats.wall_s, stats.first_frame_s, content, stats.frames
                )
                manifest_temp = manifest.write_temporary(manifest_file, final)
            except BaseException:
                discard(*(temp for temp, _ in files))
                raise
            commit([*files, (manifest_temp, manifest_file)])
            if kind.joinable:
                store.drop(spans)  # in the output now
            result.status, result.frames = "ok", stats.frames
            result.kept = len(frames) - stats.frames
            result.first_frame_s = stats.first_frame_s
        picture = renderer if isinstance(renderer, Renderer) else renderer.picture
        if job.thumbnail is not None and picture is not None:  # ground truth alone: no still
            result.thumbnail = _thumbnail(scene, picture, *job.thumbnail)
        result.wall_s = time.perf_counter() - started
        return result
    finally:
        del renderer
        ctx.gc()


def segment_spans(frames: range, align: int) -> list[range]:
    """The frames of each independently encoded unit of `frames` (an MP4's segments)."""
    bounds = unit_bounds(frames, align)
    return [range(a, b) for a, b in itertools.pairwise(bounds)]


def _thumbnail(scene: Scene, renderer: Renderer, frame: int, width: int) -> np.ndarray:
    from PIL import Image

    from renderer.frame.state import frame_state

    frame = min(max(frame, 0), scene.output.frames - 1)
    width = min(width, renderer.width)  # never blown up past the render
    pixels = renderer.render(frame_state(scene, scene.frame_time(frame), frame))
    image = Image.fromarray(np.ascontiguousarray(pixels[..., :3]))
    height = max(1, round(width * renderer.height / renderer.width))
    return np.asarray(image.resize((width, height), Image.Resampling.LANCZOS))


_frames_done = None  # in a local worker process: the counter its parent shows progress from


def worker_init(
    frames_done: Any = None, render_threads: int | None = None, parent: int = 0
) -> None:
    """For local worker processes: the `worker` phase of renderer/interrupts.py (the first
    SIGINT or SIGTERM stops the job at hand cleanly and every job after it, an idle worker ends
    at once), dying with its parent (`parent`: its pid). `frames_done`: the shared counter of
    frames drawn; `render_threads`: llvmpipe's rasterizer threads in this process (read when its
    first context is made)."""
    global _frames_done
    _frames_done = frames_done
    if render_threads:
        os.environ["LP_NUM_THREADS"] = str(render_threads)
    interrupts.enter("worker")
    if parent:
        interrupts.worker.die_with(parent)


def _count_frame(_done: int) -> None:
    counter = _frames_done
    assert counter is not None, "set by worker_init"
    with counter.get_lock():
        counter.value += 1


def run_job(job: Job, in_worker: bool = True, on_frame: OnFrame | None = None) -> Result:
    """`execute`, with every failure turned into a failed Result (what executors collect). Here in
    the main process (`in_worker=False`) an interrupt stops the whole batch instead."""
    worker = interrupts.worker
    started = time.perf_counter()
    if worker.stopping:
        return cancelled(job)
    if on_frame is None and _frames_done is not None:
        on_frame = _count_frame
    try:
        with worker.job():
            return execute(job, on_frame, started)
    except (Interrupted, KeyboardInterrupt) as exc:
        if not in_worker:
            raise
        worker.stopping = True
        if _frames_done is not None:  # a local worker process: its one job made them all
            remove_temporaries()
        error = exc if isinstance(exc, Interrupted) else Interrupted("interrupted by SIGINT")
        return failed(job, str(error), error.exit_code, started)
    except CappaError as exc:
        return failed(job, str(exc), exc.exit_code, started)
    except Exception as exc:  # a bug: report it with its traceback, never lose the other jobs
        detail = "".join(traceback.format_exception_only(type(exc), exc)).strip()
        where = traceback.extract_tb(exc.__traceback__)[-1]
        return failed(job, f"{detail} (at {where.filename}:{where.lineno})", 1, started)


def failed(job: Job, error: str, code: int = 1, started: float | None = None) -> Result:
    wall_s = 0.0 if started is None else time.perf_counter() - started
    return Result(job.label, job.output, "failed", wall_s=wall_s, error=error, exit_code=code)


def cancelled(job: Job) -> Result:
    return Result(job.label, job.output, "cancelled")
