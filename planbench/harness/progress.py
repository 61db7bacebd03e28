"""Campaign progress: a live bar on a terminal, plain lines otherwise (CI logs, pipes)."""
from __future__ import annotations

import sys
import time


class Progress:
    """Counts finished runs and failures and estimates the time left."""

    def __init__(self, total: int, stream=None, label: str = "", quiet: bool = False) -> None:
        self.total = total
        self.done = 0
        self.failed = 0
        self.stream = stream or sys.stderr
        self.tty = hasattr(self.stream, "isatty") and self.stream.isatty()
        self.label = label
        self.quiet = quiet
        self.t0 = time.monotonic()
        self._last_line = 0.0

    def _eta(self) -> str:
        if self.done == 0:
            return "?"
        rest = (time.monotonic() - self.t0) / self.done * (self.total - self.done)
        m, s = divmod(int(rest + 0.5), 60)
        return f"{m}:{s:02d}"

    def update(self, failed: bool) -> None:
        self.done += 1
        self.failed += int(failed)
        if self.quiet:
            return
        if self.tty:
            width = 30
            fill = int(width * self.done / max(self.total, 1))
            self.stream.write(f"\r{self.label} [{'#' * fill}{'.' * (width - fill)}] {self.done}/{self.total}"
                              f"  failures {self.failed}  ETA {self._eta()}  ")
            self.stream.flush()
        elif self.done == self.total or time.monotonic() - self._last_line >= 5.0 or self.done == 1:
            self._last_line = time.monotonic()
            print(f"{self.label} {self.done}/{self.total} done, {self.failed} failed, ETA {self._eta()}", file=self.stream, flush=True)

    def close(self) -> None:
        if self.tty and not self.quiet:
            self.stream.write("\n")
            self.stream.flush()
