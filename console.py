"""Console output shared by the command line and Blender's background mode (no bpy): a progress bar."""

from __future__ import annotations

import sys
import time


def clock(seconds: float) -> str:
    """``mm:ss`` (``h:mm:ss`` past an hour); ``--:--`` when unknown."""
    if seconds != seconds or seconds == float("inf"):
        return "--:--"
    seconds = int(round(seconds))
    h, rest = divmod(seconds, 3600)
    return f"{h}:{rest // 60:02d}:{rest % 60:02d}" if h else f"{rest // 60:02d}:{rest % 60:02d}"


class ProgressBar:
    """``label [####----] done/total unit  rate unit/s  ETA mm:ss  n failed  detail`` on stderr.

    Call :meth:`step` once per unit of work (or the instance itself, as a
    Blender handler).  On a terminal the line is redrawn in place (at most
    every ``interval`` seconds) and ends with a newline when ``total`` is
    reached; on a pipe or a log file it is written at most every 5 s, and at
    the end, so a log is not flooded.  ``unit`` (e.g. ``"clip"``, ``"frame"``)
    adds the rate and the time left; ``failures`` counts failed steps.
    Silent when not ``enabled``.
    """

    def __init__(
        self,
        total: int,
        label: str = "",
        *,
        enabled: bool = True,
        width: int = 30,
        unit: str = "",
        failures: bool = False,
        stream=None,
        interval: float = 0.0,
    ):
        self.total, self.done, self.failed, self.width = max(int(total), 1), 0, 0, width
        self.label, self.enabled, self.unit, self.failures = label, enabled, unit, failures
        self.stream = stream or sys.stderr
        self.tty = getattr(self.stream, "isatty", lambda: False)()
        self.interval = interval if self.tty else max(interval, 5.0)
        self.start = time.perf_counter()
        self._drawn = -float("inf") if self.tty else self.start

    def line(self, detail: str = "") -> str:
        elapsed = time.perf_counter() - self.start
        filled = int(self.width * min(self.done, self.total) / self.total)
        parts = [f"{self.label} " if self.label else "", f"[{'#' * filled}{'-' * (self.width - filled)}]"]
        parts.append(f" {self.done}/{self.total}")
        if self.unit:
            rate = self.done / elapsed if elapsed > 0 else 0.0
            left = (self.total - self.done) / rate if rate > 0 else float("nan")
            parts.append(f" {self.unit}s  {rate:.2f} {self.unit}/s  ETA {clock(left)}")
        else:
            parts.append(f" {elapsed:5.1f}s")
        if self.failures:
            parts.append(f"  {self.failed} failed")
        if detail:
            parts.append(f" {detail:<40.40}")
        return "".join(parts).rstrip()

    def step(self, detail: str = "", *, failed: bool = False) -> None:
        self.done += 1
        self.failed += bool(failed)
        if self.done >= self.total or time.perf_counter() - self._drawn >= self.interval:
            self.draw(detail)

    def draw(self, detail: str = "") -> None:
        """Write the line now (e.g. before the first step)."""
        if not self.enabled:
            return
        now = time.perf_counter()
        last = self.done >= self.total
        self._drawn = now
        end = "\n" if last or not self.tty else ""
        self.stream.write(("\r" if self.tty else "") + self.line(detail) + end)
        self.stream.flush()

    def __call__(self, *_args) -> None:
        self.step()
