"""The command line. Ctrl-C or SIGTERM while it starts (imports; nothing is written yet) ends
cappa with one line and exit 130, not a traceback from whatever import it caught (the `starting`
phase of renderer/interrupts.py); each command then enters the `working` phase (cli/main.py's
CappaGroup)."""

from renderer.interrupts import install_starting

install_starting()
