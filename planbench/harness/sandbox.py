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

The process the parent starts is a *keeper* that forks the worker and then only waits; both are Linux child
subreapers, so every process a run starts stays below them, even one that calls ``setsid`` or forks twice.
After each request (a successful run too) the worker kills every child it has left, and a discarded or
orphaned sandbox (timeout, parent gone) has its keeper kill the worker and all of them. When the parent has
one thread only (``plan``, a pool being set up), the keeper is forked from it instead of started afresh, so
the worker reuses every module the parent imported (the registry and the planner's compiled code) instead of
importing them again; from a threaded process (pool restarts, Dask workers) it starts as a fresh interpreter.
A run is up to four requests, each under a limit of its own: the planner's and the smoother's ``warm_up`` (JIT and
cache loading, on a tiny problem of the run's kind: planbench.warmup; at least WARM_TIME_LIMIT, and one that timed
out or crashed is not tried again), the planner's ``prepare(grid)`` for the map (``time_limit``; one that hung or
crashed fails that map's later runs at once, naming it), the plan itself (``time_limit``) and the smoothing
(``smoother_time_limit``), which starts only once the planner's result is back here, so nothing a smoother does can
cost the run its planner's path. A reply is bounded (``MAX_REPLY_BYTES``), so a
planner cannot make the parent hold what its own memory limit would refuse.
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
from planbench.evaluate import MAX_PATH_POINTS
from planbench.harness.execute import failure_record
from planbench.harness.tasks import Task
from planbench.processes import (MAX_TIME_LIMIT, PARENT_VAR, become_subreaper, can_fork_here, child_command, child_env,
                                  die_with_parent, flush_std, kill_children, kill_group, signal_name)

_HEADER = struct.Struct("!Q")
WATCH_VAR = "PLANBENCH_WATCH_FD"
FORKED_VAR = "PLANBENCH_FORKED"
SPAWN_VAR = "PLANBENCH_SANDBOX_SPAWN"  # set to 1: always start workers as fresh interpreters (no fork)
STARTUP_LIMIT = 180.0
MAX_REPLY_BYTES = 64 * 2**20  # one reply (a run's record) may not exceed this; the run is then invalid
WARM_TIME_LIMIT = 600.0  # s a warm-up may take at least (compiling every kernel from a cold cache on a busy machine)
SMOOTHER_TIME_SHARE = 0.5  # a smoother's own time limit, as a share of the run's time_limit (after the planner's)


def smoother_time_limit(task: Task) -> float:
    """Seconds the task's smoother may take, on a clock of its own: SMOOTHER_TIME_SHARE of the run's time limit."""
    return min(SMOOTHER_TIME_SHARE * float(task.time_limit), MAX_TIME_LIMIT)


class _Timeout(Exception):
    pass


class _Closed(Exception):
    pass


class _TooBig(Exception):
    def __init__(self, size: int) -> None:
        super().__init__(size)
        self.size = size


def _read_exact(fd: int, n: int, deadline: float | None) -> bytes:
    buf = bytearray()
    sel = selectors.DefaultSelector()
    sel.register(fd, selectors.EVENT_READ)
    try:
        while len(buf) < n:
            wait = None if deadline is None else min(deadline - time.monotonic(), MAX_TIME_LIMIT)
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


def read_frame(fd: int, deadline: float | None = None, most: int | None = None) -> Any:
    """One length-prefixed pickle; a frame longer than ``most`` bytes is refused unread (``_TooBig``)."""
    (n,) = _HEADER.unpack(_read_exact(fd, _HEADER.size, deadline))
    if most is not None and n > most:
        raise _TooBig(n)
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


class _Forked:
    """The parent's handle on a keeper forked from this process: the part of ``subprocess.Popen`` the sandbox uses."""

    def __init__(self, pid: int, stdin, stdout) -> None:
        self.pid, self.stdin, self.stdout = pid, stdin, stdout
        self.returncode: int | None = None

    def poll(self) -> int | None:
        if self.returncode is None:
            try:
                pid, status = os.waitpid(self.pid, os.WNOHANG)
            except ChildProcessError:
                self.returncode = -signal.SIGKILL
                return self.returncode
            if pid:
                self.returncode = os.waitstatus_to_exitcode(status)
        return self.returncode

    def wait(self, timeout: float | None = None) -> int:
        deadline = None if timeout is None else time.monotonic() + timeout
        while self.returncode is None:
            if deadline is None:
                try:
                    _, status = os.waitpid(self.pid, 0)
                    self.returncode = os.waitstatus_to_exitcode(status)
                except ChildProcessError:
                    self.returncode = -signal.SIGKILL
            elif self.poll() is None:
                if time.monotonic() > deadline:
                    raise subprocess.TimeoutExpired(f"pid {self.pid}", timeout)
                time.sleep(0.005)
        return self.returncode

    def kill(self) -> None:
        try:
            os.kill(self.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass


def can_fork() -> bool:
    """Whether a sandbox may be forked from this process (processes.can_fork_here, and not switched off)."""
    return can_fork_here() and os.environ.get(SPAWN_VAR) != "1"


def _fork_keeper(errlog_fd: int, watch_r: int) -> _Forked:
    """Fork the sandbox's keeper from this (single-threaded) process; its worker inherits every imported module."""
    to_r, to_w = os.pipe()
    from_r, from_w = os.pipe()
    flush_std()
    parent = os.getpid()
    pid = os.fork()
    if pid == 0:  # the keeper: nothing of the parent's may run here (no atexit, no finally), only os._exit
        code = 1
        try:
            os.dup2(to_r, 0)
            os.dup2(from_w, 1)
            os.dup2(errlog_fd, 2)
            os.dup2(watch_r, 3)
            os.closerange(4, _max_fd())  # the other sandboxes' pipes must not be held open by this one
            os.setsid()
            os.environ.update({"PLANBENCH_SANDBOX": "1", WATCH_VAR: "3", FORKED_VAR: "1", PARENT_VAR: str(parent)})
            sys.stdin = open(0, "rb", buffering=0, closefd=False)
            main()
            code = 0
        except BaseException:
            try:
                import traceback

                traceback.print_exc()
            except BaseException:
                pass
        finally:
            os._exit(code)
    for fd in (to_r, from_w):
        os.close(fd)
    return _Forked(pid, os.fdopen(to_w, "wb"), os.fdopen(from_r, "rb"))


def _max_fd() -> int:
    try:
        import resource

        soft = resource.getrlimit(resource.RLIMIT_NOFILE)[0]
        return soft if 0 < soft < 1 << 20 else 1 << 16
    except (ImportError, ValueError, OSError):
        return 1 << 16


class Sandbox:
    """One worker child process; ``execute`` never raises for what the task does.

    ``expect`` is the parent's plugin fingerprint: a child that loaded other plugins raises
    HarnessError from ``start``/``execute`` (the harness's fault, not the run's). ``fork`` (default: when
    this process has one thread) starts the child as a fork of this process rather than a fresh interpreter.
    """

    def __init__(self, expect: dict[str, Any] | None = None, fork: bool | None = None) -> None:
        self.watch: int | None = None
        self.proc: subprocess.Popen | _Forked | None = None
        self.errlog = None
        self.started = 0
        self.expect = expect
        self.fork = fork
        self.hello: dict[str, Any] = {}
        self.last_output = ""
        self.warmed: set[tuple] = set()  # planner configurations warmed up in the current child
        self.cold: set[tuple] = set()  # whose warm-up timed out or crashed: not tried again
        self.prepared: set[tuple] = set()  # (planner configuration, map) pairs prepared in the current child
        self.unprepared: dict[tuple, tuple[str, str]] = {}  # whose prepare hung or crashed: (status, reason), kept

    def start(self) -> None:
        """Start the child (if it is not running) and check what it loaded."""
        if self.proc is not None and self.proc.poll() is None:
            return
        self._discard()
        self.errlog = tempfile.TemporaryFile()
        watch_r, self.watch = os.pipe()  # only this process holds the write end: its death is the keeper's EOF
        forked = self.fork if self.fork is not None else can_fork()
        if forked:
            _warm_referee()  # here, once: every forked child then holds the referee's compiled code already
        try:
            if forked:
                self.proc = _fork_keeper(self.errlog.fileno(), watch_r)
            else:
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
            os.close(self.watch)  # the keeper wakes and kills the worker and everything it started
            self.watch = None
            if self.proc is not None and self.proc.poll() is None:
                try:
                    self.proc.wait(timeout=5)  # let it finish the sweep before its group is killed
                except subprocess.TimeoutExpired:
                    pass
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
        self.warmed.clear()
        self.prepared.clear()

    def request(self, message: Any, limit: float) -> tuple[str, Any]:
        """Send one message and wait up to ``limit`` s: ("ok", reply), ("timeout", None), ("crashed", reason)
        or ("too-big", bytes). The child is discarded after anything but "ok"."""
        self.start()
        self.errlog.seek(0, os.SEEK_END)
        since = self.errlog.tell()
        try:
            write_frame(self.proc.stdin, message)
            reply = read_frame(self.proc.stdout.fileno(), time.monotonic() + min(limit, MAX_TIME_LIMIT), MAX_REPLY_BYTES)
        except _Timeout:
            self._discard()
            return "timeout", None
        except _TooBig as exc:
            self._discard()
            return "too-big", exc.size
        except (_Closed, BrokenPipeError, EOFError, pickle.UnpicklingError):
            code = self.proc.wait() if self.proc is not None else None
            tail = self._stderr_tail(since)
            self._discard()
            how = signal_name(code) if code is not None and code < 0 else f"exit status {code}"
            return "crashed", f"worker process died ({how})" + (f": {tail}" if tail else "")
        self.last_output = self._output_since(since)
        if not self.reusable():
            self._discard()
        return "ok", reply

    def warm(self, task: Task, limit: float) -> None:
        """Warm the task's planner and smoother (each in a request of its own, so one that hangs leaves the other warm)
        and the referee up in the child before its run's clock starts, once per child, configuration and kind of
        problem (planbench.warmup), under ``max(limit, WARM_TIME_LIMIT)``."""
        from planbench.harness.execute import warm_key

        for part in ("planner", "smoother") if task.smoother else ("planner",):
            key = warm_key(task, part)
            if key in self.warmed or key in self.cold:
                continue
            kind, _ = self.request(("warm", task, part), max(limit, WARM_TIME_LIMIT))
            if kind == "ok":
                self.warmed.add(key)
            else:  # a warm-up that hangs or crashes would do so again: the runs themselves will show it
                self.cold.add(key)

    def prepare(self, task: Task, limit: float) -> dict[str, Any] | None:
        """The planner's ``prepare(grid)`` for the task's map as a request of its own, under its own ``limit``: None
        when done, else the run's failure record naming ``prepare``. One that hung or crashed is not tried again."""
        key = (task.planner, repr(sorted(task.params.items())), task.occupied, task.shape, task.diagonal, task.robot_radius)
        if key in self.prepared:
            return None
        if key in self.unprepared:
            return failure_record(task, *self.unprepared[key], 0.0)
        t0 = time.monotonic()
        kind, reply = self.request(("prepare", task), limit)
        wall = time.monotonic() - t0
        where = f"planner {task.planner!r}: prepare(grid) for map {task.grid!r}"
        if kind == "ok" and not (isinstance(reply, dict) and reply.get("error")):
            self.prepared.add(key)
            return None
        if kind == "ok":
            return failure_record(task, "error", str(reply["error"]), wall)  # raised: tried again on the next run
        if kind == "timeout":
            self.unprepared[key] = ("timeout", f"{where} did not return within its {limit:g} s limit (killed)")
        elif kind == "crashed":
            self.unprepared[key] = ("crashed", f"{where} crashed: {reply}")
        else:
            self.unprepared[key] = ("error", f"{where}: reply of {reply / 2**20:.0f} MiB")
        return failure_record(task, *self.unprepared[key], wall)

    def smooth(self, task: Task, outcome, limit: float) -> float:
        """Smooth the planner's refereed path in a request of its own, under the smoother's own ``limit``: whatever the
        smoother does (raise, hang, exit, return garbage or too many points), ``outcome`` keeps the planner's path and
        status, and ``outcome.smoothed`` says what happened. Returns the wall seconds it took."""
        from planbench.evaluate import smoothing_failed

        t0 = time.monotonic()
        kind, reply = self.request(("smooth", task, outcome), limit)
        wall = time.monotonic() - t0
        name = task.smoother
        if kind == "ok" and isinstance(reply, dict):
            outcome.smoothed = reply
        elif kind == "ok":
            outcome.smoothed = smoothing_failed(name, f"gave the harness {type(reply).__name__}", time_s=wall)
        elif kind == "timeout":
            outcome.smoothed = smoothing_failed(name, f"did not return within its own {limit:g} s limit "
                                                f"({SMOOTHER_TIME_SHARE:g} x time_limit) and was killed", time_s=wall)
        elif kind == "crashed":
            outcome.smoothed = smoothing_failed(name, f"crashed: {reply}", time_s=wall)
        else:
            outcome.smoothed = smoothing_failed(name, f"returned {reply / 2**20:.0f} MiB, more than the "
                                                f"{MAX_REPLY_BYTES // 2**20} MiB a run may return", time_s=wall)
        peak = outcome.smoothed.get("peak_rss_mb")
        if isinstance(peak, float) and peak == peak:
            outcome.peak_rss_mb = max(outcome.peak_rss_mb, peak) if outcome.peak_rss_mb == outcome.peak_rss_mb else peak
        return wall

    def execute(self, task: Task, time_limit: float | None = None) -> dict[str, Any]:
        """Run one task in the child; a timeout or a dead child is a failure record, a broken child a HarnessError.

        Warm-up, ``prepare`` and smoothing are requests of their own with limits of their own, so the planner's
        result is in this process before any smoother runs (see ``smooth``)."""
        limit = min(task.time_limit if time_limit is None else time_limit, MAX_TIME_LIMIT)
        self.warm(task, limit)
        failed = self.prepare(task, limit)
        if failed is not None:
            return failed
        t0 = time.monotonic()
        kind, reply = self.request(("plan", task), limit)
        wall = time.monotonic() - t0
        if kind == "timeout":
            return failure_record(task, "timeout", f"killed after the {limit:g} s time limit", wall)
        if kind == "crashed":
            return failure_record(task, "crashed", reply, wall)
        if kind == "too-big":
            return failure_record(task, "invalid", f"harness: the worker's reply is {reply / 2**20:.0f} MiB, more than the "
                                  f"{MAX_REPLY_BYTES // 2**20} MiB a run may return", wall)
        out = reply.get("outcome") if isinstance(reply, dict) else None
        if task.smoother and out is not None and out.valid and out.path is not None:
            output, self.last_output = self.last_output, ""
            reply["wall_s"] = float(reply.get("wall_s") or 0.0) + self.smooth(task, out, smoother_time_limit(task))
            self.last_output = output + self.last_output
            cpu = out.smoothed.get("cpu_s")  # the session's CPU per wall (provenance.Load) counts the smoothing too
            if isinstance(reply.get("task_cpu_s"), float) and isinstance(cpu, float) and cpu == cpu:
                reply["task_cpu_s"] += cpu
        return reply

    def _output_since(self, since: int, limit: int = 65536) -> str:
        self.errlog.seek(0, os.SEEK_END)
        size = self.errlog.tell()
        self.errlog.seek(max(since, size - limit))
        return self.errlog.read().decode("utf-8", "replace")

    def reusable(self) -> bool:
        """Whether the child may run another task (it is alive)."""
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
    want = _address_space() + int(min(mib, 2.0**44) * 2**20)
    if hard != resource.RLIM_INFINITY:
        want = min(want, hard)
    if want >= 2**63:  # more than the kernel can represent: no limit at all
        want = hard
    resource.setrlimit(resource.RLIMIT_AS, (want, hard))


_referee_warm = False


def _warm_referee() -> None:
    """Load the referee's compiled code before the first run, so no run's time limit pays for it (once per process)."""
    global _referee_warm
    if _referee_warm:
        return
    _referee_warm = True
    import numpy as np

    from planbench.core.gridmap import GridMap
    from planbench.core.model import Path, Problem
    from planbench.referee import check_path

    problem = Problem(GridMap(np.zeros((3, 3), bool)), (0, 0), (2, 2))
    check_path(Path.from_cells([(0, 0), (1, 1), (2, 2)]), problem)
    check_path(Path(np.array([[0.5, 0.5], [2.5, 2.5]])), problem)


def _become_keeper() -> None:
    """Fork the worker and stay behind as its keeper; returns only in the worker.

    Keeper and worker are both child subreapers, so an orphan of the run (``setsid`` or double-forked)
    becomes the worker's child, or the keeper's once the worker is gone. The keeper blocks on the watch
    pipe, whose only writer is the parent (EOF: the parent died, even by SIGKILL, or discarded the sandbox
    after a timeout), and on the worker's exit; it then kills what is left below it and exits with the
    worker's status, so the parent reads the worker's signal or exit code as before. Forked first thing,
    before any thread or plugin exists."""
    import selectors as sels

    fd = os.environ.get(WATCH_VAR, "")
    watch = int(fd) if fd.isdigit() else None
    become_subreaper()
    os.environ[PARENT_VAR] = str(os.getpid())  # the worker's parent is this keeper (die_with_parent)
    worker = os.fork()
    if worker == 0:
        if watch is not None:
            os.close(watch)
        become_subreaper()
        return
    for std in (0, 1):  # the parent must see EOF on the protocol pipes when the worker dies
        os.close(std)
    sel = sels.DefaultSelector()
    pidfd = os.pidfd_open(worker) if hasattr(os, "pidfd_open") else None
    if pidfd is not None:
        sel.register(pidfd, sels.EVENT_READ, "worker")
    if watch is not None:
        sel.register(watch, sels.EVENT_READ, "watch")
    status = None
    while status is None:
        for key, _ in sel.select(None if pidfd is not None else 0.2):
            if key.data == "watch" and not os.read(watch, 1):
                kill_children()  # the worker first among them, then what it left to us
                os._exit(0)
        got, st = os.waitpid(worker, os.WNOHANG)
        if got:
            status = st
    kill_children()
    code = os.waitstatus_to_exitcode(status)
    if code < 0:
        try:
            signal.signal(-code, signal.SIG_DFL)
        except (OSError, ValueError):
            pass
        os.kill(os.getpid(), -code)
    os._exit(code if code >= 0 else 128 - code)


def _sweep() -> None:
    """In the worker, after each request: kill every process the request left (all are our children: subreaper)."""
    try:
        os.waitid(os.P_ALL, 0, os.WEXITED | os.WNOHANG | os.WNOWAIT)
    except ChildProcessError:
        return  # no child at all, so no descendant either: the cheap common case
    kill_children()


def bound_outcome(record: dict[str, Any]) -> dict[str, Any]:
    """A record whose path exceeds ``MAX_PATH_POINTS`` becomes an invalid run without it; an oversize smoothed path is
    only a failed smoothing (the planner's path stays)."""
    from planbench.evaluate import smoothing_failed

    out = record.get("outcome")
    if out is None:
        return record
    n = len(out.path) if isinstance(out.path, (list, tuple)) else 0
    if n > MAX_PATH_POINTS:
        return {"key": record.get("key"), "worker": record.get("worker"), "wall_s": record.get("wall_s"),
                "status": "invalid", "reason": f"harness: the returned path has {n} points, more than the "
                f"{MAX_PATH_POINTS} a run may return"}
    sm = out.smoothed.get("path") if isinstance(out.smoothed, dict) else None
    n = len(sm) if isinstance(sm, (list, tuple)) else 0
    if n > MAX_PATH_POINTS:
        out.smoothed = smoothing_failed(out.smoothed.get("smoother"), f"returned a path of {n} points, more than the "
                                        f"{MAX_PATH_POINTS} a run may return", time_s=out.smoothed.get("time_s"))
    return record


def _reply(proto, record: Any) -> None:
    """Write one reply; one that would exceed MAX_REPLY_BYTES is replaced by a short invalid record."""
    data = pickle.dumps(record, protocol=pickle.HIGHEST_PROTOCOL)
    if len(data) > MAX_REPLY_BYTES and isinstance(record, dict):
        small = {"key": record.get("key"), "worker": record.get("worker"), "wall_s": record.get("wall_s"), "status": "invalid",
                 "reason": f"harness: the worker's reply is {len(data) / 2**20:.0f} MiB, more than the "
                           f"{MAX_REPLY_BYTES // 2**20} MiB a run may return"}
        data = pickle.dumps(small, protocol=pickle.HIGHEST_PROTOCOL)
    proto.write(_HEADER.pack(len(data)) + data)
    proto.flush()


def _handle(message: Any) -> Any:
    """One request in the worker: a task to run (whole, or ``plan`` only), a planner to warm up or prepare, a path to
    smooth, or a plugin metric to warm up or compute."""
    from planbench.harness.execute import execute_task, plugin_metric, prepare_task, smooth_task, warm_metric_task, warm_task

    if isinstance(message, Task):
        return bound_outcome(execute_task(message, warm=False))
    op = message[0]
    if op == "plan":
        return bound_outcome(execute_task(message[1], warm=False, smooth=False))
    if op == "smooth":
        return smooth_task(message[1], message[2])
    if op == "prepare":
        return prepare_task(message[1])
    if op == "warm":
        return {"warmed": True, "error": warm_task(*message[1:])}
    if op == "warm-metric":
        return warm_metric_task(*message[1:])
    if op == "metric":
        return plugin_metric(*message[1:])
    return {"error": f"unknown request {op!r}"}


def main() -> None:
    _become_keeper()
    die_with_parent()
    proto = os.fdopen(os.dup(1), "wb")
    os.dup2(2, 1)  # whatever a plugin prints goes to stderr, not into the protocol
    sys.stdout = sys.stderr
    from planbench.registry import registry

    _warm_referee()
    hello = {"ready": True, "pid": os.getpid(), "plugins": plugin_fingerprint(registry()),
             "forked": os.environ.get(FORKED_VAR) == "1"}
    write_frame(proto, hello)
    fd = sys.stdin.fileno()
    while True:
        try:
            message = read_frame(fd)
        except (_Closed, EOFError):
            sys.stderr.flush()
            os._exit(0)  # a plugin's leftover non-daemon thread must not keep the child alive
        task = message if isinstance(message, Task) else next((m for m in message[1:] if isinstance(m, Task)), None)
        limit_memory(getattr(task, "memory_limit", None))
        try:
            record = _handle(message)
        finally:
            limit_memory(None)
            _sweep()
        _reply(proto, record)


if __name__ == "__main__":
    main()
