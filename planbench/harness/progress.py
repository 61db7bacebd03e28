"""Campaign progress: a live bar on a terminal, plain lines otherwise (CI logs, pipes)."""
from __future__ import annotations

import sys
import time
from collections import deque

ETA_WINDOW = 20  # finished runs the rate is averaged over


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
        self._finished: deque[float] = deque(maxlen=ETA_WINDOW)

    def eta_seconds(self, now: float | None = None) -> float | None:
        """Seconds left from a moving average of the gaps between the last finished runs, None until three finished.

        The time before the first run finished (worker start-up, compiling the kernels) says nothing
        about the rate, so it is left out: an average over the whole campaign read "190:59" at first.
        Three, not two: two workers often finish together, and one tiny gap would promise a rate no one keeps.
        """
        if len(self._finished) < 3:
            return None
        times = list(self._finished)
        rate = (len(times) - 1) / max(times[-1] - times[0], 1e-9)  # runs per second over the window
        now = times[-1] if now is None else now
        return max((self.total - self.done) / rate - (now - times[-1]), 0.0)

    def _eta(self) -> str:
        rest = self.eta_seconds(time.monotonic())
        if rest is None:
            return "?" if self.done < self.total else "0:00"
        h, rem = divmod(int(rest + 0.5), 3600)
        m, s = divmod(rem, 60)
        return f"{h}:{m:02d}:{s:02d}" if h else f"{m}:{s:02d}"

    def update(self, failed: bool) -> None:
        self.done += 1
        self.failed += int(failed)
        self._finished.append(time.monotonic())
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
