"""A console progress bar of a study: clips done / total, rate, time left, failures so far (stderr)."""

from __future__ import annotations

import sys
import time


def _clock(seconds: float) -> str:
    if seconds != seconds or seconds == float("inf"):
        return "--:--"
    seconds = int(round(seconds))
    h, rest = divmod(seconds, 3600)
    return f"{h}:{rest // 60:02d}:{rest % 60:02d}" if h else f"{rest // 60:02d}:{rest % 60:02d}"


class ClipProgress:
    """``[#####-----] 12/40 clips  0.8 clip/s  ETA 00:35  1 failed``; silent when disabled.

    Redrawn in place (carriage return) on a terminal, at most every
    ``interval`` seconds (and at the end); on a pipe or file, one line every 5 s.
    """

    def __init__(self, total: int, *, enabled: bool = True, stream=None, width: int = 28, interval=0.2):
        self.total, self.done, self.failed = total, 0, 0
        self.enabled, self.width, self.interval = enabled, width, interval
        self.stream = stream or sys.stderr
        self.start = time.perf_counter()
        self._drawn = self.start
        self._tty = getattr(self.stream, "isatty", lambda: False)()
        if not self._tty:  # a log file: a line every few seconds, not a flood
            self.interval = max(interval, 5.0)

    def step(self, *, failed: bool = False) -> None:
        self.done += 1
        self.failed += failed
        self.draw()

    def line(self) -> str:
        elapsed = time.perf_counter() - self.start
        rate = self.done / elapsed if elapsed > 0 else 0.0
        left = (self.total - self.done) / rate if rate > 0 else float("nan")
        filled = self.width * self.done // max(self.total, 1)
        bar = "#" * filled + "-" * (self.width - filled)
        return (
            f"[{bar}] {self.done}/{self.total} clips  {rate:.2f} clip/s  ETA {_clock(left)}  "
            f"{self.failed} failed"
        )

    def draw(self, *, force: bool = False) -> None:
        if not self.enabled:
            return
        now = time.perf_counter()
        last = self.done >= self.total
        if not (force or last or now - self._drawn >= self.interval):
            return
        self._drawn = now
        end = "\n" if last or not self._tty else ""
        self.stream.write(("\r" if self._tty else "") + self.line() + end)
        self.stream.flush()
