"""A persistent child process that runs tasks, so a planner that hangs or crashes costs one run, not the campaign.

The parent talks to the child over its stdin/stdout with length-prefixed pickles; the child moves
anything a plugin prints to its stderr (kept in a temporary file whose tail explains a crash). A run
that exceeds its time limit has its child killed and restarted; a child that dies mid-run (abort,
segfault, ``os._exit``) becomes a ``crashed`` run with the signal or exit code. ``subprocess`` rather
than ``multiprocessing`` is used so that Dask worker processes, which are daemonic, can own one too.
"""
from __future__ import annotations

import os
import pickle
import selectors
import signal
import struct
import subprocess
import sys
import tempfile
import time
from typing import Any

from planbench.harness.execute import failure_record
from planbench.harness.tasks import Task

_HEADER = struct.Struct("!Q")
STARTUP_LIMIT = 180.0
READY = "ready"


class _Timeout(Exception):
    pass


class _Closed(Exception):
    pass


def _read_exact(fd: int, n: int, deadline: float | None) -> bytes:
    buf = bytearray()
    sel = selectors.DefaultSelector()
    sel.register(fd, selectors.EVENT_READ)
    try:
        while len(buf) < n:
            wait = None if deadline is None else deadline - time.monotonic()
            if wait is not None and wait <= 0:
                raise _Timeout
            if not sel.select(wait):
                raise _Timeout
            chunk = os.read(fd, n - len(buf))
            if not chunk:
                raise _Closed
            buf += chunk
    finally:
        sel.close()
    return bytes(buf)


def read_frame(fd: int, deadline: float | None = None) -> Any:
    (n,) = _HEADER.unpack(_read_exact(fd, _HEADER.size, deadline))
    return pickle.loads(_read_exact(fd, n, deadline))


def write_frame(stream, obj: Any) -> None:
    data = pickle.dumps(obj, protocol=pickle.HIGHEST_PROTOCOL)
    stream.write(_HEADER.pack(len(data)) + data)
    stream.flush()


def signal_name(code: int) -> str:
    try:
        return signal.Signals(-code).name
    except ValueError:
        return f"signal {-code}"


class Sandbox:
    """One worker child process; ``execute`` never raises for what the task does."""

    def __init__(self) -> None:
        self.proc: subprocess.Popen | None = None
        self.errlog = None
        self.started = 0

    def _start(self) -> None:
        self.errlog = tempfile.TemporaryFile()
        env = dict(os.environ, PLANBENCH_SANDBOX="1")
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "planbench.harness.sandbox"],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=self.errlog, env=env, close_fds=True,
        )
        self.started += 1
        msg = read_frame(self.proc.stdout.fileno(), time.monotonic() + STARTUP_LIMIT)
        if msg != READY:
            raise RuntimeError(f"sandbox did not start: {msg!r}")

    def _stderr_tail(self, limit: int = 300) -> str:
        if self.errlog is None:
            return ""
        self.errlog.seek(0, os.SEEK_END)
        size = self.errlog.tell()
        self.errlog.seek(max(0, size - limit))
        text = self.errlog.read().decode("utf-8", "replace").strip().splitlines()
        return text[-1] if text else ""

    def _discard(self) -> None:
        if self.proc is not None:
            if self.proc.poll() is None:
                self.proc.kill()
            self.proc.wait()
            for s in (self.proc.stdin, self.proc.stdout):
                try:
                    s.close()
                except OSError:
                    pass
        if self.errlog is not None:
            self.errlog.close()
        self.proc = None
        self.errlog = None

    def execute(self, task: Task, time_limit: float | None = None) -> dict[str, Any]:
        limit = task.time_limit if time_limit is None else time_limit
        t0 = time.monotonic()
        try:
            if self.proc is None or self.proc.poll() is not None:
                self._discard()
                self._start()
            t0 = time.monotonic()
            write_frame(self.proc.stdin, task)
            return read_frame(self.proc.stdout.fileno(), t0 + limit)
        except _Timeout:
            self._discard()
            return failure_record(task, "timeout", f"killed after the {limit:g} s time limit", time.monotonic() - t0)
        except (_Closed, BrokenPipeError, EOFError):
            code = self.proc.wait() if self.proc is not None else None
            tail = self._stderr_tail()
            self._discard()
            how = signal_name(code) if code is not None and code < 0 else f"exit status {code}"
            reason = f"worker process died ({how})" + (f": {tail}" if tail else "")
            return failure_record(task, "crashed", reason, time.monotonic() - t0)

    def close(self) -> None:
        if self.proc is not None and self.proc.poll() is None:
            try:
                self.proc.stdin.close()
                self.proc.wait(timeout=5)
            except (OSError, subprocess.TimeoutExpired):
                pass
        self._discard()


def _die_with_parent() -> None:
    """Ask Linux to end this child when its parent dies (so a SIGKILLed runner leaves no workers)."""
    try:
        import ctypes

        libc = ctypes.CDLL("libc.so.6", use_errno=True)
        libc.prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


def main() -> None:
    _die_with_parent()
    proto = os.fdopen(os.dup(1), "wb")
    os.dup2(2, 1)  # whatever a plugin prints goes to stderr, not into the protocol
    sys.stdout = sys.stderr
    from planbench.harness.execute import execute_task
    from planbench.registry import registry

    registry()
    write_frame(proto, READY)
    fd = sys.stdin.fileno()
    while True:
        try:
            task = read_frame(fd)
        except (_Closed, EOFError):
            return
        write_frame(proto, execute_task(task))


if __name__ == "__main__":
    main()
