"""What one run used: CPU seconds and peak resident memory of the process that ran it (Linux /proc, getrusage).

A sandbox worker runs many runs, so its lifetime peak (VmHWM) says nothing about one of them. Writing ``5`` to
``/proc/self/clear_refs`` resets the kernel's high-water mark to the current resident size (Linux >= 4.0), so a
reset before the run and VmHWM after it give that run's own peak without forking a fresh process per run (which
would lose the warmed, compiled code). A planner's child processes (OMPL plans in one) count through
``getrusage(RUSAGE_CHILDREN)``: their CPU is added, and their peak is taken when it exceeds every earlier child's
(the kernel keeps only the largest). Where ``clear_refs`` cannot be written the peak is the process's high-water
mark since it started: an upper bound, never an underestimate.
"""
from __future__ import annotations

import math
import resource
import time
from dataclasses import dataclass


def cpu_seconds() -> float:
    """CPU seconds (user + system, all threads) of this process plus those of its children that have finished."""
    c = resource.getrusage(resource.RUSAGE_CHILDREN)
    return time.process_time() + c.ru_utime + c.ru_stime


def _status_kib(field: str) -> float:
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith(field + ":"):
                    return float(line.split()[1])
    except OSError:
        pass
    return math.nan


def reset_peak() -> bool:
    """Reset this process's resident high-water mark to its current size; False where the kernel does not allow it."""
    try:
        with open("/proc/self/clear_refs", "w") as f:
            f.write("5")
        return True
    except OSError:
        return False


@dataclass
class Usage:
    """A meter around one piece of work: ``start()`` before, ``stop()`` after; then ``cpu_s`` and ``peak_rss_mb``."""

    cpu_s: float = math.nan
    peak_rss_mb: float = math.nan
    _cpu0: float = 0.0
    _child_peak0: float = 0.0

    def start(self) -> "Usage":
        reset_peak()
        self._child_peak0 = float(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)
        self._cpu0 = cpu_seconds()
        return self

    def stop(self) -> "Usage":
        self.cpu_s = max(0.0, cpu_seconds() - self._cpu0)
        own = _status_kib("VmHWM")
        child = float(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)
        peak = max(own, child if child > self._child_peak0 else 0.0)
        self.peak_rss_mb = peak / 1024.0 if math.isfinite(peak) else math.nan
        return self
