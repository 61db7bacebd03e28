"""A report's figures written by forked children while the report goes on building.

Rasterising is about half of a report's time (a tight bounding box draws every figure twice) and needs
nothing from the rest of the report, so inside ``parallel_figures()`` each figure is handed to a fork of
this process that writes its files and exits, up to one per core (at most 4) at a time; the parent keeps the figure
open until its child is done. A child that fails is followed by the same save in the parent, so the
error a user sees (a full disk, ``ulimit -f``) is the real one, raised where it would have been.
Outside the context, or where forking is unsafe (another thread, no ``os.fork``), saves are inline.
"""
from __future__ import annotations

import contextlib
import os
from collections.abc import Callable, Iterator

from planbench.processes import can_fork_here, flush_std

SERIAL_VAR = "PLANBENCH_SERIAL_FIGURES"  # set to 1: write every figure in this process (debugging, profiling)
MOST_CHILDREN = 4  # figures rasterised at once, at most one per core: each child is a fork of a report-sized process

_writer: "_Writer | None" = None


class _Writer:
    def __init__(self, most: int) -> None:
        self.most = most
        self.pending: dict[int, tuple[object, Callable[[], None]]] = {}  # pid -> (figure, its save)

    def submit(self, fig, save: Callable[[], None], close: Callable[[object], None]) -> None:
        while len(self.pending) >= self.most:
            self._reap_oldest(close)
        flush_std()
        pid = os.fork()
        if pid == 0:  # the child: save, then leave without running anything of the parent's
            code = 1
            try:
                save()
                code = 0
            except BaseException:
                pass
            finally:
                os._exit(code)
        self.pending[pid] = (fig, save)

    def _reap_oldest(self, close: Callable[[object], None]) -> None:
        pid = next(iter(self.pending))  # waits for its own children only, never another part's
        fig, save = self.pending.pop(pid)
        try:
            _, status = os.waitpid(pid, 0)
            if os.waitstatus_to_exitcode(status) != 0:
                save()  # the same save here: raises the real error, or writes the figure after all
        finally:
            close(fig)

    def finish(self, close: Callable[[object], None]) -> None:
        while self.pending:
            self._reap_oldest(close)

    def abandon(self, close: Callable[[object], None]) -> None:
        """After an error: wait for the children and close their figures (the files are the report folder's to
        discard)."""
        for pid, (fig, _) in list(self.pending.items()):
            with contextlib.suppress(ChildProcessError):
                os.waitpid(pid, 0)
            close(fig)
        self.pending.clear()


def _can_fork() -> bool:
    return can_fork_here() and os.environ.get(SERIAL_VAR) != "1"


@contextlib.contextmanager
def parallel_figures(close: Callable[[object], None]) -> Iterator[None]:
    """Figures saved inside are written by forked children; all are on disk when the block ends."""
    global _writer
    if _writer is not None or not _can_fork():
        yield
        return
    _writer = _Writer(max(1, min(MOST_CHILDREN, os.cpu_count() or 1)))
    try:
        yield
        _writer.finish(close)
    except BaseException:
        _writer.abandon(close)
        raise
    finally:
        _writer = None


def save_figure(fig, save: Callable[[], None], close: Callable[[object], None]) -> None:
    """Run ``save`` (which writes ``fig``'s files) in a forked child when parallel_figures is active, else here."""
    if _writer is not None and _can_fork():
        _writer.submit(fig, save, close)
        return
    try:
        save()
    finally:
        close(fig)
