"""Progress for long renders: a bar on a terminal, plain periodic lines in logs and CI."""

from __future__ import annotations

import os
import sys
import time


class Progress:
    def __init__(self, total: int, quiet: bool = False, stream=None, every_s: float = 5.0):
        self.total, self.stream = total, stream or sys.stderr
        self.quiet = quiet
        self.bar = not quiet and self.stream.isatty() and not os.environ.get("CI")
        self.every_s = every_s
        self.start = time.perf_counter()
        self.last = self.start

    def __call__(self, done: int) -> None:
        if self.quiet:
            return
        now = time.perf_counter()
        if not self.bar and now - self.last < self.every_s and done != self.total:
            return
        if self.bar and now - self.last < 0.1 and done != self.total:
            return
        self.last = now
        elapsed = now - self.start
        fps = done / elapsed if elapsed > 0 else 0.0
        eta = (self.total - done) / fps if fps > 0 else 0.0
        if self.bar:
            width = 30
            filled = int(width * done / self.total)
            line = (
                f"\r[{'#' * filled}{'.' * (width - filled)}] {done}/{self.total} "
                f"{fps:5.1f} fps  ETA {eta:5.0f}s"
            )
            self.stream.write(line + ("\n" if done == self.total else ""))
        else:
            self.stream.write(f"frame {done}/{self.total}  {fps:.2f} fps  ETA {eta:.0f}s\n")
        self.stream.flush()
