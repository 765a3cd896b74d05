"""The command line. Ctrl-C or SIGTERM while it starts (imports; nothing is written yet) ends
cappa with one line and exit 130, not a traceback from whatever import it caught; each command
then installs the handlers that stop its work cleanly (cli/main.py's CappaGroup)."""

import os
import signal
import sys


def _stop_while_starting(_signum=None, _frame=None):
    """Nothing is written yet: end now (an exception raised here could surface in the middle of
    the import machinery, as an 'Exception ignored' with its traceback)."""
    if not _a_worker():  # a worker starting leaves the saying to cappa
        sys.stderr.write("cappa: interrupted\n")
        sys.stderr.flush()
    os._exit(130)


def _a_worker() -> bool:
    """Is this a worker process that multiprocessing spawned? (No import here: the signal may
    have landed in the middle of one; a spawned worker has multiprocessing whole already.)"""
    try:  # (a spawned worker is named before it imports the main module, cappa's CLI)
        return sys.modules["multiprocessing"].current_process().name != "MainProcess"
    except Exception:  # not imported, or half-imported: not a worker
        return False


def _interrupted_hook(kind, value, traceback):
    """Ctrl-C before a command catches it (in an import) ends cappa as SIGTERM does, also where
    Python wrapped it in another error (a KeyboardInterrupt in a class's __set_name__ surfaces as
    a RuntimeError caused by it); any other exception that nothing caught is Python's to show.
    (A hook, not a SIGINT handler: whatever else imports this package, a test runner say, keeps
    its own Ctrl-C.)"""
    if not _from_an_interrupt(value):
        return sys.__excepthook__(kind, value, traceback)
    _stop_while_starting()


def _from_an_interrupt(error) -> bool:
    """Is `error` a KeyboardInterrupt, or an exception raised while handling one or from one?"""
    seen = set()
    while error is not None and id(error) not in seen:
        if isinstance(error, KeyboardInterrupt):
            return True
        seen.add(id(error))
        error = error.__cause__ or error.__context__
    return False


if signal.getsignal(signal.SIGTERM) == signal.SIG_DFL:
    signal.signal(signal.SIGTERM, _stop_while_starting)
sys.excepthook = _interrupted_hook
