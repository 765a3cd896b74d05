"""What Ctrl-C (SIGINT) and SIGTERM do at each moment of cappa's work, decided in one place.

PHASES below is the table: each phase of a command and what both signals do in it.

`during(phase)` applies a phase to a block (or, as a decorator, to a function); `enter(phase)`
puts the process in one for good. A new phase is a row of PHASES and a `with during(...)`.
Python runs signal handlers in the main thread only: a phase that swaps handlers does nothing
elsewhere (no handler can interrupt that thread), while `gl`, a mask, holds in every thread.
"""

from __future__ import annotations

import contextlib
import enum
import functools
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator
from types import FrameType
from typing import Any, NoReturn, ParamSpec, TypeVar

from renderer.errors import Interrupted

SIGNALS = (signal.SIGINT, signal.SIGTERM)
_P = ParamSpec("_P")
_R = TypeVar("_R")


class Policy(enum.Enum):
    EXIT = "end the process at once, 130"
    RAISE = "raise Interrupted"
    HOLD = "block in the thread's mask, delivered after"
    DEFER = "record, raised after"
    IGNORE = "ignore"
    WORKER = "stop the job once, then ignore"


PHASES: dict[str, Policy] = {
    # the imports before any command (cli/__init__): nothing is written yet
    "starting": Policy.EXIT,
    # a command's body (cli/main, the pipeline, --jobs' parent): the work stops, its sink is
    # aborted, exit 130 (Ctrl-C as Python's KeyboardInterrupt, SIGTERM as Interrupted)
    "working": Policy.RAISE,
    # a GL call (gl/context, gl/renderer): a signal landing inside Mesa can crash it
    "gl": Policy.HOLD,
    # renames of a commit, making temporaries (output/commit): never between two renames
    "committing": Policy.DEFER,
    # aborting a sink after a failure (pipeline): the clean-up runs to its end
    "undoing": Policy.IGNORE,
    # after a command, done or undone (cli/main): the output is whole, and the interpreter's
    # shutdown must not end cappa by a signal
    "finished": Policy.IGNORE,
    # a --jobs worker process (batch/jobs): see _Worker
    "worker": Policy.WORKER,
}


def raise_interrupted(signum: int, _frame: FrameType | None) -> NoReturn:
    """The `working` handler: SIGTERM (or SIGINT) stops the work like Ctrl-C does."""
    raise Interrupted(f"interrupted by {signal.Signals(signum).name}")


class during(contextlib.ContextDecorator):
    """The block (or the decorated function) in `phase`; the process's handlers come back after,
    and a signal deferred meanwhile is raised then. `only_if_default`: leave alone a handler
    that the process installed itself (a library's caller says what its signals mean)."""

    def __init__(self, phase: str, only_if_default: bool = False):
        self.policy = PHASES[phase]
        self.only_if_default = only_if_default
        self._stack: list[tuple[dict[int, Any], list[int], Any]] = []

    def __enter__(self) -> during:
        caught: list[int] = []
        previous: dict[int, Any] = {}
        mask = None
        if self.policy is Policy.HOLD:
            mask = signal.pthread_sigmask(signal.SIG_BLOCK, SIGNALS)
        elif threading.current_thread() is threading.main_thread():
            for sig in SIGNALS:
                if self.only_if_default and signal.getsignal(sig) not in (signal.SIG_DFL, None):
                    continue
                if self.only_if_default and sig == signal.SIGINT:
                    continue  # Python's own Ctrl-C already raises KeyboardInterrupt
                previous[sig] = signal.signal(sig, _handler(self.policy, caught, sig))
        self._stack.append((previous, caught, mask))
        return self

    def __exit__(self, *exc: object) -> None:
        previous, caught, mask = self._stack.pop()
        if mask is not None:
            signal.pthread_sigmask(signal.SIG_SETMASK, mask)
        for sig, handler in previous.items():
            signal.signal(sig, handler if handler is not None else signal.SIG_DFL)
        if caught:
            signal.raise_signal(caught[0])  # now, to the handler it was meant for


def enter(phase: str) -> None:
    """Put the whole process in `phase` from now on (its main thread's handlers)."""
    for sig in SIGNALS:
        signal.signal(sig, _handler(PHASES[phase], [], sig))


def _handler(policy: Policy, caught: list[int], sig: int) -> Any:
    if policy is Policy.RAISE:  # Ctrl-C as Python's own KeyboardInterrupt, SIGTERM like it
        return signal.default_int_handler if sig == signal.SIGINT else raise_interrupted
    if policy is Policy.IGNORE:
        return signal.SIG_IGN
    if policy is Policy.DEFER:
        return lambda signum, _frame: caught.append(signum)
    if policy is Policy.EXIT:
        return _exit_starting
    if policy is Policy.WORKER:
        return worker.stop
    raise ValueError(f"{policy} has no handler: it is a mask")


def held(function: Callable[_P, _R]) -> Callable[_P, _R]:
    """`function` in the `gl` phase (SIGINT and SIGTERM held back from this thread until it
    returns). A signal that lands inside Mesa can crash it: Ctrl-C during shader compilation
    ended cappa with a segfault about once in 30 tries. The threads Mesa starts (llvmpipe's
    rasterizers, its shader cache's) inherit the mask, so no signal ever lands in them."""

    @functools.wraps(function)
    def in_gl(*args: _P.args, **kwargs: _P.kwargs) -> _R:
        with during("gl"):
            return function(*args, **kwargs)

    return in_gl


def _exit_starting(_signum: int = 0, _frame: FrameType | None = None) -> None:
    """`starting`: nothing is written yet, so end now (an exception raised here could surface in
    the middle of the import machinery, as an 'Exception ignored' with its traceback)."""
    if not _a_worker():  # a worker starting leaves the saying to cappa
        sys.stderr.write("cappa: interrupted\n")
        sys.stderr.flush()
    os._exit(130)


def _a_worker() -> bool:
    """Is this a worker process that multiprocessing spawned? (No import here: the signal may
    have landed in the middle of one; a spawned worker has multiprocessing whole already.)"""
    try:  # (a spawned worker is named before it imports the main module, cappa's CLI)
        return bool(sys.modules["multiprocessing"].current_process().name != "MainProcess")
    except Exception:  # not imported, or half-imported: not a worker
        return False


def from_an_interrupt(error: BaseException | None) -> bool:
    """Is `error` a KeyboardInterrupt, or an exception raised while handling one or from one?"""
    seen = set()
    while error is not None and id(error) not in seen:
        if isinstance(error, KeyboardInterrupt):
            return True
        seen.add(id(error))
        error = error.__cause__ or error.__context__
    return False


def install_starting() -> None:
    """The `starting` phase, for the imports before any command: SIGTERM ends cappa with one line
    and 130, and so does a Ctrl-C that an import caught (a hook, not a SIGINT handler: whatever
    else imports this package, a test runner say, keeps its own Ctrl-C)."""
    if signal.getsignal(signal.SIGTERM) == signal.SIG_DFL:
        signal.signal(signal.SIGTERM, _exit_starting)

    def hook(kind: type[BaseException], value: BaseException, traceback: Any) -> None:
        if not from_an_interrupt(value):
            sys.__excepthook__(kind, value, traceback)
            return
        _exit_starting()

    sys.excepthook = hook


class _Worker:
    """A --jobs worker process's `worker` phase: the first SIGINT or SIGTERM stops the job at
    hand cleanly (its sink aborted) and every job after it, and ends an idle worker at once;
    later ones are ignored, so the clean-up runs to its end (a Ctrl-C reaches the whole process
    group, and the parent may send a SIGTERM on top)."""

    def __init__(self) -> None:
        self.stopping = False  # told to stop: no further job starts
        self.busy = False  # a job is running in this process

    def stop(self, signum: int, frame: FrameType | None) -> None:
        if not self.busy:  # between jobs there is nothing to undo: an idle worker just ends
            os._exit(130)
        if not self.stopping:
            self.stopping = True
            raise_interrupted(signum, frame)

    @contextlib.contextmanager
    def job(self) -> Iterator[None]:
        self.busy = True
        try:
            yield
        finally:
            self.busy = False

    def die_with(self, parent: int) -> None:
        """End this worker when its parent goes: the kernel sends it SIGTERM then (Linux's
        PR_SET_PDEATHSIG), and a watcher thread does the same wherever the parent's pid stops
        being its parent's."""
        if sys.platform.startswith("linux"):
            import ctypes

            pr_set_pdeathsig = 1
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(pr_set_pdeathsig, int(signal.SIGTERM), 0, 0, 0)
        if os.getppid() != parent:  # it died before that took effect
            os._exit(130)

        def watch() -> None:
            while os.getppid() == parent:
                time.sleep(0.5)
            os.kill(os.getpid(), signal.SIGTERM)  # a busy job aborts its sink; idle: gone
            deadline = time.monotonic() + 60
            while self.busy and time.monotonic() < deadline:
                time.sleep(0.1)
            os._exit(130)

        threading.Thread(target=watch, daemon=True, name="cappa-parent-watch").start()


worker = _Worker()  # this process's, when it is a worker
