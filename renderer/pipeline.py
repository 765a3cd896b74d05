"""The render loop: frames stream from the GPU to the sink through a bounded queue.

The main thread renders frame i+1 while writer threads encode frame i; buffers are recycled
from a fixed pool, so memory stays flat whatever the frame count (a PNG sequence's first frame
is written before the second is drawn: it is on disk a frame sooner). An exception in a writer is
re-raised in the main thread at once; an interrupt or failure aborts the sink (no partial file).
"""

from __future__ import annotations

import queue
import threading
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from renderer import interrupts
from renderer.errors import Interrupted
from renderer.frame.state import frame_state
from renderer.output.sinks import FrameSink, Pairs
from renderer.scene.model import Scene

if TYPE_CHECKING:  # the renderer is handed in; its module is not needed at run time
    from renderer.gl.renderer import Renderer
    from renderer.gl.truth import TruthRenderer

_STOP = None


@dataclass
class RenderStats:
    frames: int
    wall_s: float
    first_frame_s: float
    files: Pairs  # the sink's finished temporary files and their targets, to commit

    @property
    def fps(self) -> float:
        return self.frames / self.wall_s if self.wall_s > 0 else 0.0


class _Writers:
    def __init__(self, sink: FrameSink, pool: queue.Queue[np.ndarray], depth: int):
        self.sink, self.pool = sink, pool
        self.work: queue.Queue[tuple[int, np.ndarray] | None] = queue.Queue(maxsize=depth)
        self.error: BaseException | None = None
        self.threads = [
            threading.Thread(target=self._run, daemon=True, name=f"cappa-writer-{i}")
            for i in range(sink.workers)
        ]
        for thread in self.threads:
            thread.start()

    def _run(self) -> None:
        while True:
            item = self.work.get()
            if item is _STOP:
                return
            index, buffer = item
            try:
                if self.error is None:
                    self.sink.write(index, buffer)
            except BaseException as exc:  # handed to the main thread, never swallowed
                self.error = self.error or exc
            finally:
                self.pool.put(buffer)

    def check(self) -> None:
        if self.error is not None:
            raise self.error

    def put(self, index: int, buffer: np.ndarray) -> None:
        while True:
            self.check()
            try:
                self.work.put((index, buffer), timeout=0.1)
                return
            except queue.Full:
                continue

    def join(self) -> None:
        for _ in self.threads:
            self.work.put(_STOP)
        for thread in self.threads:
            thread.join()
        self.check()


def render_to_sink(
    scene: Scene,
    renderer: Renderer | TruthRenderer,
    frames: Iterable[int],
    sink: FrameSink,
    on_frame: Callable[[int], None] | None = None,
    started: float | None = None,
) -> RenderStats:
    """Render `frames` (indices into the full run) into `sink` and finish it; the caller commits
    the finished files (with their manifest), or the sink is aborted if anything fails."""
    started = time.perf_counter() if started is None else started
    frames = list(frames)
    depth = 2 * sink.workers + 1
    pool: queue.Queue[np.ndarray] = queue.Queue()
    for _ in range(depth + sink.workers + 1):
        pool.put(renderer.buffer())
    # SIGTERM stops the render like Ctrl-C, unless the process already says what it means.
    with interrupts.during("working", only_if_default=True):
        writers = _Writers(sink, pool, depth)
        first_frame_s = 0.0
        try:
            for done, index in enumerate(frames, start=1):
                buffer = pool.get()
                renderer.render(frame_state(scene, scene.frame_time(index), index), buffer)
                if done == 1:
                    first_frame_s = time.perf_counter() - started
                if done == 1 and sink.frame_files:
                    # Written here, before the next frame is drawn: a writer thread would wait for
                    # that draw to end (the GL calls hold the GIL), and the first file is the one
                    # someone is waiting to look at.
                    sink.write(index, buffer)
                    pool.put(buffer)
                else:
                    writers.put(index, buffer)
                if on_frame:
                    on_frame(done)
            writers.join()
            files = sink.finish()
        except KeyboardInterrupt as exc:
            _abort(writers, sink)
            if isinstance(exc, Interrupted):
                raise
            raise Interrupted("interrupted by SIGINT") from None
        except BaseException:
            _abort(writers, sink)
            raise
    return RenderStats(len(frames), time.perf_counter() - started, first_frame_s, files)


def _abort(writers: _Writers, sink: FrameSink) -> None:
    """Stop the writers and undo the sink; a second Ctrl-C or SIGTERM meanwhile is ignored, so
    the partial file is always removed."""
    with interrupts.during("undoing"):
        _stop_and_undo(writers, sink)


def _stop_and_undo(writers: _Writers, sink: FrameSink) -> None:
    writers.error = writers.error or Interrupted("stopped")
    try:
        while True:
            writers.work.get_nowait()
    except queue.Empty:
        pass
    for _ in writers.threads:
        writers.work.put(_STOP)
    sink.abort()  # first: a writer blocked on ffmpeg's pipe is released when ffmpeg goes
    for thread in writers.threads:
        thread.join(timeout=10)
