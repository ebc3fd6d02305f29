"""Console output shared by the command line and Blender's background mode (no bpy): a progress bar."""

from __future__ import annotations

import sys
import time


class ProgressBar:
    """A one-line progress bar on stderr: ``label [####----] done/total elapsed rate`` (silent when disabled).

    Call :meth:`step` once per unit of work (or the instance itself, as a
    Blender handler); the line ends with a newline when ``total`` is reached.
    """

    def __init__(self, total: int, label: str = "", *, enabled: bool = True, width: int = 30, rate: str = ""):
        self.total, self.done, self.width = max(int(total), 1), 0, width
        self.label, self.enabled, self.rate = label, enabled, rate
        self.start = time.perf_counter()

    def step(self, detail: str = "") -> None:
        self.done += 1
        if not self.enabled:
            return
        done = min(self.done, self.total)
        filled = int(self.width * done / self.total)
        elapsed = time.perf_counter() - self.start
        bar = "#" * filled + "-" * (self.width - filled)
        head = f"{self.label} " if self.label else ""
        tail = (
            f" {self.done / elapsed:4.1f} {self.rate}" if self.rate and elapsed > 0 else f" {elapsed:5.1f}s"
        )
        sys.stderr.write(f"\r{head}[{bar}] {self.done}/{self.total}{tail} {detail:<40.40}".rstrip())
        if self.done >= self.total:
            sys.stderr.write("\n")
        sys.stderr.flush()

    def __call__(self, *_args) -> None:
        self.step()
