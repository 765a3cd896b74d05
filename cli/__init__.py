"""The command line. Ctrl-C or SIGTERM while it starts (imports; nothing is written yet) ends
cappa with one line and exit 130, not a traceback from whatever import it caught; each command
then installs the handlers that stop its work cleanly (cli/main.py's CappaGroup)."""

import signal
import sys


def _stop_while_starting(_signum, _frame):
    if not _a_worker():  # a worker starting leaves the saying to cappa
        sys.stderr.write("cappa: interrupted\n")
    raise SystemExit(130)


def _a_worker() -> bool:
    """Is this a worker process that multiprocessing spawned? (No import here: the signal may
    have landed in the middle of one; a spawned worker has multiprocessing whole already.)"""
    try:
        return sys.modules["multiprocessing"].parent_process() is not None
    except Exception:  # not imported, or half-imported: not a worker
        return False


if signal.getsignal(signal.SIGTERM) == signal.SIG_DFL:
    signal.signal(signal.SIGTERM, _stop_while_starting)
if signal.getsignal(signal.SIGINT) is signal.default_int_handler:
    signal.signal(signal.SIGINT, _stop_while_starting)
