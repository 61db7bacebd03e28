"""Budgets on the run's own clock: CPU seconds of this process (all its threads) by default, or the wall clock.

A wall-clock budget hands a busy machine's load to the planner (it gets less work done when other processes run);
CPU seconds of its own process do not move with the load. The harness sets the clock of each run (``run_clock``,
from the spec's ``budget_clock``), and every planner asks ``Deadline(budget)`` when its budget is spent.
"""
from __future__ import annotations

import contextlib
import threading
import time
from dataclasses import dataclass, field
from typing import Callable, Iterator

from planbench.errors import ParameterError

CLOCKS = ("cpu", "wall")
DEFAULT_CLOCK = "cpu"
POLL_MIN = 0.0005  # s between two looks of a watcher near the end of its budget
POLL_MAX = 0.05  # s between two looks while much of the budget is left

_run_clock = DEFAULT_CLOCK  # the clock of the run in progress in this process (run_clock sets it)


def check_clock(clock: str, where: str = "budget_clock") -> str:
    """The clock's name when it is one planbench knows, else a one-line ParameterError saying which are."""
    if clock not in CLOCKS:
        raise ParameterError(f"{where} must be \"cpu\" (CPU seconds of the run's process, the default) or \"wall\" "
                             f"(wall-clock seconds), got {clock!r}")
    return clock


def reader(clock: str) -> Callable[[], float]:
    """The function that reads ``clock`` in seconds: the process's CPU time (every thread) or a monotonic wall clock."""
    return time.process_time if check_clock(clock) == "cpu" else time.perf_counter


def current_clock() -> str:
    """The budget clock of the run in progress here (``"cpu"`` unless the run's experiment says ``"wall"``)."""
    return _run_clock


@contextlib.contextmanager
def run_clock(clock: str | None) -> Iterator[str]:
    """Within the block, ``Deadline(budget)`` counts on ``clock`` (the harness wraps each ``plan`` call in it)."""
    global _run_clock
    before, _run_clock = _run_clock, check_clock(clock or DEFAULT_CLOCK)
    try:
        yield _run_clock
    finally:
        _run_clock = before


@dataclass
class Deadline:
    """A planner's budget, started when made: ``expired()`` between iterations, or ``watch(stop)`` for compiled loops.

    ``clock`` None is the run's clock (CPU seconds of this process unless the experiment sets ``budget_clock =
    "wall"``); a ``budget`` of None never expires.
    """

    budget: float | None
    clock: str | None = None
    started: float = field(init=False)

    def __post_init__(self) -> None:
        self.clock = check_clock(self.clock or current_clock())
        self._now = reader(self.clock)
        self.started = self._now()

    def elapsed(self) -> float:
        """Seconds spent on this deadline's clock since it was made."""
        return self._now() - self.started

    def remaining(self) -> float:
        """Seconds of budget left on its clock (inf without a budget, never below 0)."""
        if self.budget is None:
            return float("inf")
        return max(0.0, self.budget - self.elapsed())

    def expired(self) -> bool:
        """True once the budget is spent (never without one)."""
        return self.budget is not None and self.elapsed() >= self.budget

    @contextlib.contextmanager
    def watch(self, on_expiry: Callable[[], None]) -> Iterator[None]:
        """Within the block a daemon thread calls ``on_expiry()`` once the budget is spent (e.g. to raise the stop flag
        a compiled loop reads between generations); nothing is started without a budget.

        It looks at the clock after half the remaining budget (one busy thread spends CPU no faster than the wall
        clock runs), at most POLL_MAX and at least POLL_MIN apart, so it fires within about POLL_MIN of the budget.
        """
        if self.budget is None:
            yield
            return
        done = threading.Event()

        def look() -> None:
            while not done.is_set():
                left = self.remaining()
                if left <= 0.0:
                    on_expiry()
                    return
                done.wait(min(POLL_MAX, max(POLL_MIN, left / 2)))

        thread = threading.Thread(target=look, name="planbench-deadline", daemon=True)
        thread.start()
        try:
            yield
        finally:
            done.set()
            thread.join()
