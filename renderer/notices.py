"""Warnings for settings that cannot be used as given: one line on stderr, once per process."""

from __future__ import annotations

import sys

_said: set[str] = set()


def warn(message: str) -> None:
    """Say what is used instead (and the manifest records what was used), then carry on."""
    if message not in _said:
        _said.add(message)
        print(f"cappa: warning: {message}", file=sys.stderr, flush=True)
