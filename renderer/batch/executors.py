"""Where jobs run: here, in local worker processes, or on a Dask distributed cluster.

Every executor calls the same `jobs.run_job` and hands each Result to `on_result` as soon as it
arrives, so a failure is reported while the rest still render. Without `keep_going` the first
failure cancels the jobs not yet started (those running finish: their outputs are atomic anyway).
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing
import os
import signal
import tempfile
import threading
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

from renderer import interrupts
from renderer.batch.dask_address import scheduler_address
from renderer.batch.jobs import Job, Result, cancelled, failed, run_job, worker_init
from renderer.errors import OutputError, SceneError
from renderer.output.commit import cause

if TYPE_CHECKING:
    from distributed import Client

OnResult = Callable[[int, Result], None]
OnFrames = Callable[[int], None]  # frames rendered so far, all jobs together
DASK_HINT = "the Dask executor needs the extra: pip install 'cappa[dask]'"
SHARED_MEMORY = "/dev/shm"  # where multiprocessing puts its shared values first
STOP_GRACE_S = 10.0  # how long a stopped worker may take to abort its sink before it is killed


def run_local(
    jobs: Sequence[Job],
    workers: int = 1,
    keep_going: bool = False,
    on_result: OnResult | None = None,
    on_frames: OnFrames | None = None,
    render_threads: int | None = None,
) -> list[Result]:
    """`workers` 1: one after another in this process (one EGL context for all); more: that many
    spawned processes (a forked process must not inherit a GL driver's threads), each with its own
    context and `render_threads` llvmpipe threads."""
    results: list[Result | None] = [None] * len(jobs)

    def settle(i: int, result: Result) -> bool:
        results[i] = result
        if on_result:
            on_result(i, result)
        return result.status == "failed" and not keep_going

    if workers <= 1 or len(jobs) <= 1:
        before = 0
        for i, job in enumerate(jobs):
            count = None if on_frames is None else (lambda done, b=before: on_frames(b + done))
            result = run_job(job, in_worker=False, on_frame=count)
            if settle(i, result):
                break
            before += result.frames
        return [r or cancelled(j) for r, j in zip(results, jobs, strict=True)]

    spawn = multiprocessing.get_context("spawn")
    try:
        frames_done = spawn.Value("q", 0)  # a file in shared memory, sized by ftruncate
    except OSError as exc:
        where = f"{SHARED_MEMORY} or {tempfile.gettempdir()}"
        raise OutputError(
            f"--jobs {workers}: cannot make the frame counter the render processes share (a file "
            f"in {where}): {cause(exc)}; --jobs 1 renders in this process"
        ) from None
    pool = cf.ProcessPoolExecutor(
        max_workers=min(workers, len(jobs)),
        mp_context=spawn,
        initializer=worker_init,
        initargs=(frames_done, render_threads, os.getpid()),
    )
    with interrupts.during("working"):
        try:
            futures = {pool.submit(run_job, job): i for i, job in enumerate(jobs)}
            waiting = set(futures)
            while waiting:
                finished, waiting = cf.wait(waiting, timeout=0.25, return_when=cf.FIRST_COMPLETED)
                if on_frames:
                    on_frames(frames_done.value)
                for future in finished:
                    i = futures[future]
                    if settle(i, _outcome(future, jobs[i])):
                        for other in futures:
                            other.cancel()
            pool.shutdown(wait=True)
        except BaseException:
            workers_now = list(getattr(pool, "_processes", {}) or {})
            _signal(workers_now, signal.SIGTERM)  # they abort their own sinks
            # One that does not end within the grace (stuck in a driver's wait, say) is killed: the
            # shutdown below would otherwise wait on it for ever. Its unfinished part is a temporary
            # file that the next run clears; no output it owns is touched.
            killer = threading.Timer(STOP_GRACE_S, _signal, (workers_now, signal.SIGKILL))
            killer.daemon = True
            killer.start()
            pool.shutdown(wait=True, cancel_futures=True)
            killer.cancel()
            raise
    return [r or cancelled(j) for r, j in zip(results, jobs, strict=True)]


def _signal(pids: Sequence[int], signum: int) -> None:
    for pid in pids:
        try:
            os.kill(pid, signum)
        except OSError:  # gone already
            pass


def _outcome(future: cf.Future[Result], job: Job) -> Result:
    if future.cancelled():
        return cancelled(job)
    try:
        return future.result()
    except Exception as exc:  # the worker process itself died (a crash in a driver, say)
        return failed(job, f"worker lost: {exc}")


def dask_client(address: str | None) -> Client:
    try:
        from distributed import Client
    except ImportError:
        raise SceneError(DASK_HINT) from None
    address = scheduler_address(address, os.environ.get("DASK_SCHEDULER_ADDRESS"))
    try:
        return Client(address, timeout="20s")
    except OSError as exc:
        raise SceneError(f"cannot reach the Dask scheduler at {address}: {exc}") from None


def run_dask(
    jobs: Sequence[Job],
    client: Client,
    keep_going: bool = False,
    on_result: OnResult | None = None,
) -> list[Result]:
    """Each job is one Dask task; workers render with their own EGL context and write the outputs
    themselves (shared storage), sending back only the small Result."""
    from distributed import as_completed

    results: list[Result | None] = [None] * len(jobs)
    futures = {client.submit(run_job, job, pure=False): i for i, job in enumerate(jobs)}
    try:
        for future in as_completed(list(futures)):
            i = futures[future]
            try:
                result = future.result()
            except Exception as exc:  # e.g. KilledWorker: the worker died under the task
                result = failed(jobs[i], str(exc))
            if future.cancelled():
                result = cancelled(jobs[i])
            results[i] = result
            if on_result:
                on_result(i, result)
            if result.status == "failed" and not keep_going:
                client.cancel([f for f, k in futures.items() if results[k] is None])
                break
    finally:
        client.cancel([f for f, k in futures.items() if results[k] is None])
    return [r or cancelled(j) for r, j in zip(results, jobs, strict=True)]


def run_jobs(
    jobs: Sequence[Job],
    executor: str = "local",
    workers: int = 1,
    scheduler: str | None = None,
    keep_going: bool = False,
    on_result: OnResult | None = None,
    on_frames: OnFrames | None = None,
) -> list[Result]:
    if executor == "dask":
        client = dask_client(scheduler)
        try:
            return run_dask(jobs, client, keep_going, on_result)
        finally:
            client.close()
    return run_local(jobs, workers, keep_going, on_result, on_frames)
