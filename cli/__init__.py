"""The command line. SIGTERM while it starts (imports; nothing is written yet) ends cappa like
Ctrl-C, exit 130; each command then installs the handler that stops its work cleanly."""

import signal
import sys


def _stop_while_starting(_signum, _frame):
    sys.stderr.write("cappa: interrupted\n")
    raise SystemExit(130)


if signal.getsignal(signal.SIGTERM) == signal.SIG_DFL:
    signal.signal(signal.SIGTERM, _stop_while_starting)
