"""Child processes that import exactly what this process imports and die with it.

Why: a worker started with ``python -m planbench...`` puts the current folder first on its path, so a
clone's ``planbench/`` folder next to the user shadowed the installed package and every plugin failed
to import in the worker while the parent saw it. Children therefore start isolated (``python -I``:
no current folder, no ``PYTHON*`` variables, no user site) and then take this process's ``sys.path``
verbatim (made absolute), handed over in the environment. They also ask Linux to kill them when their
parent dies (PDEATHSIG) and exit at once when the parent is already gone, so a ``kill -9`` of a
campaign leaves no workers; each child leads its own process group so the harness can kill the child
and everything it started (an OMPL grandchild) in one call.
"""
from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
import threading
from typing import Sequence

SYS_PATH_VAR = "PLANBENCH_SYS_PATH"
PARENT_VAR = "PLANBENCH_PARENT_PID"

# Runs first in every child: restore the parent's import path, then run the module or script.
_BOOT = (
    "import json, os, runpy, sys\n"
    f"sys.path[:] = json.loads(os.environ.get({SYS_PATH_VAR!r}, 'null')) or sys.path\n"
    "kind, target = sys.argv[1], sys.argv[2]\n"
    "sys.argv = sys.argv[2:]\n"
    "if kind == '-m':\n"
    "    runpy.run_module(target, run_name='__main__', alter_sys=True)\n"
    "else:\n"
    "    runpy.run_path(target, run_name='__main__')\n"
)


def _import_path() -> list[str]:
    return [os.path.abspath(p) if p else os.getcwd() for p in sys.path]


def child_command(*, module: str | None = None, script: str | os.PathLike | None = None, args: Sequence[str] = ()) -> list[str]:
    """argv for an isolated child running ``module`` (as ``-m``) or ``script`` with this process's import path."""
    if (module is None) == (script is None):
        raise ValueError("give exactly one of module or script")
    kind, target = ("-m", module) if module is not None else ("-s", os.fspath(script))
    return [sys.executable, "-I", "-c", _BOOT, kind, target, *args]


def child_env(extra: dict[str, str] | None = None) -> dict[str, str]:
    """The environment for a child from ``child_command``: ours, plus the import path and our PID."""
    env = dict(os.environ)
    env[SYS_PATH_VAR] = json.dumps(_import_path())
    env[PARENT_VAR] = str(os.getpid())
    env.update(extra or {})
    return env


def can_fork_here() -> bool:
    """Whether this process may fork a child that goes on running Python: POSIX, and no other thread (a fork
    copies only the calling thread, so a lock another thread held would stay locked in the child)."""
    return (hasattr(os, "fork") and threading.active_count() == 1
            and threading.current_thread() is threading.main_thread())


def flush_std() -> None:
    """Flush stdout and stderr, ignoring a reader that went away: before a fork (nothing buffered may be written
    twice) and before ``os._exit`` (nothing may be lost)."""
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(OSError, ValueError):
            stream.flush()


def die_with_parent() -> None:
    """In a child: be SIGKILLed when the parent dies, and exit now if it already has (the fork race)."""
    try:
        import ctypes

        libc = ctypes.CDLL("libc.so.6", use_errno=True)
        libc.prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass
    want = os.environ.get(PARENT_VAR)
    if want and want.isdigit() and os.getppid() != int(want):
        os._exit(1)


def kill_group(proc: subprocess.Popen) -> None:
    """Kill a child started with ``start_new_session=True`` and everything in its process group."""
    if proc.poll() is None:
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            proc.kill()
    else:
        try:  # the leader is gone, but a grandchild may still hold the group
            os.killpg(proc.pid, signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            pass
    proc.wait()


@contextlib.contextmanager
def stdout_to_stderr():
    """While plugin code runs in this process (imports, configuration), whatever it prints goes to stderr.

    Both Python's ``sys.stdout`` and file descriptor 1 are redirected, so ``print`` and C-level writes
    alike cannot corrupt machine-readable output such as ``plan --json``.
    """
    sys.stdout.flush()
    saved_fd = os.dup(1)
    saved = sys.stdout
    try:
        os.dup2(2, 1)
        sys.stdout = sys.stderr
        yield
    finally:
        sys.stdout.flush()
        sys.stdout = saved
        os.dup2(saved_fd, 1)
        os.close(saved_fd)


def signal_name(code: int) -> str:
    """A negative return code as the signal's name ('SIGKILL'), for one-line failure reasons."""
    try:
        return signal.Signals(-code).name
    except ValueError:
        return f"signal {-code}"


# The largest time limit a run may have: select/poll timeouts are milliseconds in a C int (about 24.8 days),
# so a larger one overflowed inside a worker thread and the campaign waited forever. 10**6 s is 11.6 days.
MAX_TIME_LIMIT = 1_000_000.0
# The largest memory limit (MiB): RLIMIT_AS holds bytes in 64 bits; 2**30 MiB is 1 PiB, beyond any machine.
MAX_MEMORY_LIMIT = float(2**30)
# The smallest: a memory limit is the MiB one run may allocate beyond its worker's baseline, and below this a
# planner's own arrays (numpy temporaries, a search's heap) fail at random, which no one means by a limit.
MIN_MEMORY_LIMIT = 16.0


def check_limits(time_limit: float | None, memory_limit: float | None, where: str = "") -> None:
    """Refuse a time or memory limit the operating system cannot hold, in one line (a SpecError)."""
    from planbench.errors import SpecError

    pre = f"{where}: " if where else ""
    if time_limit is not None and not (0 < time_limit <= MAX_TIME_LIMIT):
        raise SpecError(f"{pre}time_limit = {time_limit:g} s is out of range: give 0 < time_limit <= {MAX_TIME_LIMIT:g} s "
                        f"(about {MAX_TIME_LIMIT / 86400:.1f} days)")
    if memory_limit is not None and not (MIN_MEMORY_LIMIT <= memory_limit <= MAX_MEMORY_LIMIT):
        raise SpecError(f"{pre}memory_limit = {memory_limit:g} MiB is out of range: give {MIN_MEMORY_LIMIT:g} <= "
                        f"memory_limit <= {MAX_MEMORY_LIMIT:g} MiB (1 PiB), the MiB one run may allocate beyond its "
                        "worker's baseline, or leave it out for no limit")


def become_subreaper() -> bool:
    """Linux: orphans among this process's descendants (``setsid``, double forks) become its children, not init's.

    That is how a sandbox finds and kills every process a run started, whatever session it moved to."""
    try:
        import ctypes

        libc = ctypes.CDLL("libc.so.6", use_errno=True)
        return libc.prctl(36, 1, 0, 0, 0) == 0  # PR_SET_CHILD_SUBREAPER
    except (OSError, AttributeError):
        return False


def children_of(pid: int) -> list[int]:
    """PIDs whose parent is ``pid`` (a scan of /proc: the kernel's per-task children lists are optional)."""
    out = []
    try:
        names = os.listdir("/proc")
    except OSError:
        return out
    for name in names:
        if not name.isdigit():
            continue
        try:
            with open(f"/proc/{name}/stat", "rb") as f:
                stat = f.read()
        except OSError:
            continue
        fields = stat[stat.rfind(b")") + 2:].split()
        if len(fields) > 1 and int(fields[1]) == pid:
            out.append(int(name))
    return out


def kill_children(keep: tuple[int, ...] = (), rounds: int = 200) -> int:
    """SIGKILL and reap every child of this process but ``keep``, again until none is left; returns how many.

    With ``become_subreaper`` the grandchildren of a killed child are re-parented here, so the loop
    ends the whole tree below this process, ``setsid`` and double-forked processes included."""
    me, killed = os.getpid(), 0
    for _ in range(rounds):
        victims = [p for p in children_of(me) if p not in keep]
        if not victims:
            break
        for p in victims:
            try:
                os.kill(p, signal.SIGKILL)
            except ProcessLookupError:
                pass
        for p in victims:
            try:
                os.waitpid(p, 0)
                killed += 1
            except ChildProcessError:
                pass
    return killed
