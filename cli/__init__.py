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
    """Ctrl-C before a command catches it (in an import) ends cappa as SIGTERM does; any other
    exception that nothing caught is Python's to show. (A hook, not a SIGINT handler: whatever
    else imports this package, a test runner say, keeps its own Ctrl-C.)"""
    if not issubclass(kind, KeyboardInterrupt):
        return sys.__excepthook__(kind, value, traceback)
    _stop_while_starting()


if signal.getsignal(signal.SIGTERM) == signal.SIG_DFL:
    signal.signal(signal.SIGTERM, _stop_while_starting)
sys.excepthook = _interrupted_hook
