"""One error hierarchy; every message names where the problem is."""

from __future__ import annotations


class CappaError(Exception):
    """Base of every error cappa reports to a user (printed without a traceback)."""

    exit_code = 1


class SceneError(CappaError):
    """A scene file, an override or a command-line value is wrong."""

    exit_code = 2


class ShaderError(CappaError):
    """A shader failed to compile or link; the message points at glsl/<file>:<line>."""


class GpuError(CappaError):
    """No usable OpenGL context, or the GPU reported an error."""


class OutputError(CappaError):
    """An output could not be written (disk full, read-only folder, file-size limit, …)."""


class EncoderError(OutputError):
    """The encoder (ffmpeg) failed."""


class OutputBusy(OutputError):
    """Another process is writing the same output."""


class Interrupted(KeyboardInterrupt):
    """The work was stopped by SIGINT or SIGTERM. Like Ctrl-C's KeyboardInterrupt it is no
    Exception, so no `except Exception` on the way (ours or a library's) can swallow it."""

    exit_code = 130
