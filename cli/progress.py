"""Progress for long renders: a bar on a terminal, plain periodic lines in logs and CI."""

from __future__ import annotations

import os
import sys
import time


def in_ci() -> bool:
    """CI systems set CI=true (or 1); CI=false, 0 or empty means a person is watching."""
    return os.environ.get("CI", "").strip().lower() not in ("", "0", "false", "no", "off")


class Progress:
    """Called with the frames done so far, as often as the caller likes: it prints at most every
    0.1 s (a bar) or `every_s` (a log line), and the finished state exactly once."""

    def __init__(self, total: int, quiet: bool = False, stream=None, every_s: float = 5.0):
        self.total, self.stream = total, stream or sys.stderr
        self.quiet = quiet or total <= 0
        self.bar = not self.quiet and self.stream.isatty() and not in_ci()
        self.every_s = every_s
        self.start = time.perf_counter()
        self.last = float("-inf")  # the first call shows at once
        self.first: tuple[float, int] | None = None  # (when, done) at the first frame seen
        self.finished = False
        self.shown = ""  # the bar's text on screen, to redraw after a note

    def __call__(self, done: int) -> None:
        if self.quiet or self.finished:
            return
        now = time.perf_counter()
        if done and self.first is None:
            self.first = (now, done)
        final = done >= self.total
        if not final and now - self.last < (0.1 if self.bar else self.every_s):
            return
        self.last = now
        self.finished = final
        count = f"{done}/{self.total}  {self._speed(done)}".rstrip()
        if self.bar:
            filled = int(30 * min(done, self.total) / self.total)
            text = f"[{'#' * filled}{'.' * (30 - filled)}] {count}"
            if text == self.shown and not final:
                return
            self.shown = text
            self.stream.write("\r" + text + ("\n" if final else ""))
        else:
            self.stream.write(f"frame {count}\n")
        self.stream.flush()

    def _speed(self, done: int) -> str:
        """fps and ETA from the frames since the first one seen (start-up is not render speed);
        until there are two measurements, nothing to say."""
        if done >= self.total:
            elapsed = time.perf_counter() - self.start
            return f"{done / elapsed:.2f} fps" if elapsed > 0 else ""
        if self.first is None or done <= self.first[1]:
            return "starting…" if not done else ""
        fps = (done - self.first[1]) / (time.perf_counter() - self.first[0])
        return f"{fps:.2f} fps  ETA {(self.total - done) / fps:.0f}s"

    def expect(self, total: int) -> None:
        """The work turned out to be `total` frames (a resume skips what an earlier run drew)."""
        self.total = total
        self.quiet = self.quiet or total <= 0

    def close(self) -> None:
        """End the bar's line if the count stopped short (frames a resume skipped)."""
        if self.bar and self.shown and not self.finished:
            self.stream.write("\n")
            self.stream.flush()
        self.finished = True

    def note(self, line: str) -> None:
        """A line of its own (a variant finished, say) without breaking the bar."""
        if self.bar and self.shown and not self.finished:
            self.stream.write("\r\033[K" + line + "\n" + self.shown)
        else:
            self.stream.write(line + "\n")
        self.stream.flush()
