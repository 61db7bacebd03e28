"""A persistent child process that runs tasks, so a planner that hangs or crashes costs one run, not the campaign.

The parent talks to the child over its stdin/stdout with length-prefixed pickles; the child moves
anything a plugin prints to its stderr (kept in a temporary file whose tail, from the current run
only, explains a crash). A run that exceeds its time limit has its child's whole process group killed
(OMPL grandchildren included) and the child restarted; a child that dies mid-run (abort, segfault,
``os._exit``) becomes a ``crashed`` run with the signal or exit code. ``subprocess`` rather than
``multiprocessing`` is used so that Dask worker processes, which are daemonic, can own one too.

The child starts isolated from the current folder with this process's import path
(``planbench.processes``) and first reports which plugins it loaded; a child whose plugins differ
from the parent's (a plugin that fails to import there) is a ``HarnessError`` before any run, never a
stored result. A run with a ``memory_limit`` gets it as RLIMIT_AS headroom over the child's current
address space, so running out is a recorded ``memory`` run instead of a machine brought to its knees.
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

from planbench.errors import HarnessError
from planbench.harness.execute import failure_record
from planbench.harness.tasks import Task
from planbench.processes import child_command, child_env, die_with_parent, kill_group, signal_name

_HEADER = struct.Struct("!Q")
WATCH_VAR = "PLANBENCH_WATCH_FD"
STARTUP_LIMIT = 180.0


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


def plugin_fingerprint(reg) -> dict[str, Any]:
    """What a process loaded: planner and smoother names with versions, and the plugins that failed."""
    return reg.fingerprint()  # a declared (lazy) plugin is identified without importing it


def compare_fingerprints(parent: dict[str, Any], child: dict[str, Any]) -> str | None:
    """One line saying how a worker's plugins differ from this process's, or None when they agree."""
    for ep, err in child.get("broken", {}).items():
        if ep not in parent.get("broken", {}):
            return f"plugin {ep!r} fails to import in a worker process: {err}"
    for kind in ("planners", "smoothers"):
        mine, theirs = parent.get(kind, {}), child.get(kind, {})
        missing = sorted(set(mine) - set(theirs))
        if missing:
            return f"a worker process does not see {kind[:-1]} {missing[0]!r} (its plugins differ from this process's)"
        for name in sorted(set(mine) & set(theirs)):
            if mine[name] != theirs[name]:
                return f"a worker process has {kind[:-1]} {name!r} version {theirs[name]}, this process {mine[name]}"
    return None


class Sandbox:
    """One worker child process; ``execute`` never raises for what the task does.

    ``expect`` is the parent's plugin fingerprint: a child that loaded other plugins raises
    HarnessError from ``start``/``execute`` (the harness's fault, not the run's).
    """

    def __init__(self, expect: dict[str, Any] | None = None) -> None:
        self.watch: int | None = None
        self.proc: subprocess.Popen | None = None
        self.errlog = None
        self.started = 0
        self.expect = expect
        self.hello: dict[str, Any] = {}
        self.last_output = ""

    def start(self) -> None:
        """Start the child (if it is not running) and check what it loaded."""
        if self.proc is not None and self.proc.poll() is None:
            return
        self._discard()
        self.errlog = tempfile.TemporaryFile()
        watch_r, self.watch = os.pipe()  # only this process holds the write end: its death is the reaper's EOF
        try:
            self.proc = subprocess.Popen(
                child_command(module="planbench.harness.sandbox"),
                stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=self.errlog,
                env=child_env({"PLANBENCH_SANDBOX": "1", WATCH_VAR: str(watch_r)}),
                close_fds=True, pass_fds=(watch_r,), start_new_session=True,
            )
        finally:
            os.close(watch_r)
        self.started += 1
        try:
            msg = read_frame(self.proc.stdout.fileno(), time.monotonic() + STARTUP_LIMIT)
        except (_Timeout, _Closed, EOFError, pickle.UnpicklingError) as exc:
            tail = self._stderr_tail(0)
            self._discard()
            why = "did not answer in time" if isinstance(exc, _Timeout) else "exited while starting"
            raise HarnessError(f"a worker process {why}" + (f": {tail}" if tail else "")) from None
        if not (isinstance(msg, dict) and msg.get("ready")):
            self._discard()
            raise HarnessError(f"a worker process did not start properly: {msg!r}")
        self.hello = msg
        if self.expect is not None:
            diff = compare_fingerprints(self.expect, msg.get("plugins", {}))
            if diff:
                self._discard()
                raise HarnessError(diff)

    def _stderr_tail(self, since: int) -> str:
        """The last line the child wrote to stderr after byte ``since`` (this run's output only)."""
        text = self._output_since(since, 300).strip().splitlines() if self.errlog is not None else []
        return text[-1][:200] if text else ""

    def _discard(self) -> None:
        if self.watch is not None:
            os.close(self.watch)  # the reaper wakes and ends whatever is left of the child's process group
            self.watch = None
        if self.proc is not None:
            kill_group(self.proc)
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
        """Run one task in the child; a timeout or a dead child is a failure record, a broken child a HarnessError."""
        limit = task.time_limit if time_limit is None else time_limit
        self.start()
        self.errlog.seek(0, os.SEEK_END)
        since = self.errlog.tell()
        t0 = time.monotonic()
        try:
            write_frame(self.proc.stdin, task)
            record = read_frame(self.proc.stdout.fileno(), t0 + limit)
        except _Timeout:
            self._discard()
            return failure_record(task, "timeout", f"killed after the {limit:g} s time limit", time.monotonic() - t0)
        except (_Closed, BrokenPipeError, EOFError, pickle.UnpicklingError):
            code = self.proc.wait() if self.proc is not None else None
            tail = self._stderr_tail(since)
            self._discard()
            how = signal_name(code) if code is not None and code < 0 else f"exit status {code}"
            reason = f"worker process died ({how})" + (f": {tail}" if tail else "")
            return failure_record(task, "crashed", reason, time.monotonic() - t0)
        self.last_output = self._output_since(since)
        if not self.reusable():
            self._discard()
        return record

    def _output_since(self, since: int, limit: int = 65536) -> str:
        self.errlog.seek(0, os.SEEK_END)
        size = self.errlog.tell()
        self.errlog.seek(max(since, size - limit))
        return self.errlog.read().decode("utf-8", "replace")

    def reusable(self) -> bool:
        """Whether the child may run another task (it is alive and left no extra threads or children behind)."""
        return self.proc is not None and self.proc.poll() is None

    def close(self) -> None:
        if self.proc is not None and self.proc.poll() is None:
            try:
                self.proc.stdin.close()
                self.proc.wait(timeout=5)
            except (OSError, subprocess.TimeoutExpired):
                pass
        self._discard()


def _address_space() -> int:
    """Bytes of virtual memory this process maps now (Linux /proc)."""
    with open("/proc/self/statm") as f:
        return int(f.read().split()[0]) * os.sysconf("SC_PAGE_SIZE")


def limit_memory(mib: float | None) -> None:
    """Allow ``mib`` MiB of address space beyond what this process maps now (None: no limit)."""
    import resource

    soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    if mib is None:
        resource.setrlimit(resource.RLIMIT_AS, (hard, hard))
        return
    want = _address_space() + int(mib * 2**20)
    if hard != resource.RLIM_INFINITY:
        want = min(want, hard)
    resource.setrlimit(resource.RLIMIT_AS, (want, hard))


def _warm_referee() -> None:
    """Load the referee's compiled code before the first run, so no run's time limit pays for it."""
    import numpy as np

    from planbench.core.gridmap import GridMap
    from planbench.core.model import Path, Problem
    from planbench.referee import check_path

    problem = Problem(GridMap(np.zeros((3, 3), bool)), (0, 0), (2, 2))
    check_path(Path.from_cells([(0, 0), (1, 1), (2, 2)]), problem)
    check_path(Path(np.array([[0.5, 0.5], [2.5, 2.5]])), problem)


def _start_reaper() -> None:
    """Fork a tiny process that kills this child's whole process group once the parent is gone.

    PDEATHSIG ends the child itself, but not what a plugin started (a grandchild of the campaign);
    the reaper blocks on a pipe whose only writer is the parent, so the kernel wakes it when the
    parent dies (even by SIGKILL) or discards the child, and it then kills the group, itself included.
    Forked first thing, before any thread or plugin exists."""
    fd = os.environ.get(WATCH_VAR, "")
    if not fd.isdigit():
        return
    fd = int(fd)
    if os.fork() == 0:
        try:
            for std in (0, 1):  # the parent must still see EOF on the protocol pipes when the child dies
                os.close(std)
            while os.read(fd, 1):
                pass
        finally:
            os.killpg(os.getpgrp(), signal.SIGKILL)
            os._exit(0)
    os.close(fd)


def main() -> None:
    _start_reaper()
    die_with_parent()
    proto = os.fdopen(os.dup(1), "wb")
    os.dup2(2, 1)  # whatever a plugin prints goes to stderr, not into the protocol
    sys.stdout = sys.stderr
    from planbench.harness.execute import execute_task
    from planbench.registry import registry

    _warm_referee()
    write_frame(proto, {"ready": True, "pid": os.getpid(), "plugins": plugin_fingerprint(registry())})
    fd = sys.stdin.fileno()
    while True:
        try:
            task = read_frame(fd)
        except (_Closed, EOFError):
            sys.stderr.flush()
            os._exit(0)  # a plugin's leftover non-daemon thread must not keep the child alive
        limit_memory(task.memory_limit)
        try:
            record = execute_task(task)
        finally:
            limit_memory(None)
        write_frame(proto, record)


if __name__ == "__main__":
    main()
