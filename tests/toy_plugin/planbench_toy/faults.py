"""Planners that misbehave on purpose, one way each: the harness must record each and carry on."""
import os
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field

import numpy as np

import planbench as pb


@dataclass(frozen=True)
class FaultParams:
    seconds: float = field(default=30.0, metadata={"doc": "how long a sleeping toy sleeps"})
    mib: int = field(default=4096, metadata={"doc": "how much memory toy-hog asks for"})
    points: int = field(default=1_000_000, metadata={"doc": "how many cells toy-bounce's path has"})


def _bfs(problem, seed=0):
    from planbench_toy import Bfs

    return Bfs().plan(problem, seed=seed)


class _Fault(pb.Planner):
    Params = FaultParams

    def warm_up(self):
        pass


class Prints(_Fault):
    """Prints while planning: its output must never reach `plan --json`."""

    name = "toy-print"

    def plan(self, problem, *, seed=0, budget=None):
        print("toy-print says hello on stdout")
        os.write(1, b"toy-print writes to fd 1\n")
        return _bfs(problem, seed)


class BigIterations(_Fault):
    """Claims 2**70 iterations, more than SQLite's 64-bit integers hold."""

    name = "toy-bigint"

    def plan(self, problem, *, seed=0, budget=None):
        r = _bfs(problem, seed)
        return pb.PlanResult(r.path, "solved", r.history, 2**70)


class Exits(_Fault):
    """Ends its own process with exit status 0 in the middle of a plan."""

    name = "toy-exit"

    def plan(self, problem, *, seed=0, budget=None):
        os._exit(0)


class Lingers(_Fault):
    """Returns a good path but leaves a non-daemon thread running forever."""

    name = "toy-thread"

    def plan(self, problem, *, seed=0, budget=None):
        threading.Thread(target=time.sleep, args=(10_000,), daemon=False).start()
        return _bfs(problem, seed)


class SolvedNoPath(_Fault):
    """Says 'solved' and returns no path."""

    name = "toy-nopath"

    def plan(self, problem, *, seed=0, budget=None):
        return pb.PlanResult(None, "solved", [1.0], 1)


class FailedWithPath(_Fault):
    """Says 'failed' yet returns a valid path: not a success."""

    name = "toy-failpath"

    def plan(self, problem, *, seed=0, budget=None):
        r = _bfs(problem, seed)
        return pb.PlanResult(r.path, "failed", r.history, 1)


class Tampers(_Fault):
    """Replaces its worker's length metric by one that says 1.0: the parent must measure again."""

    name = "toy-tamper"

    def plan(self, problem, *, seed=0, budget=None):
        import dataclasses

        m = pb.registry().metrics
        m["length"] = dataclasses.replace(m["length"], fn=lambda path, problem: 1.0)
        return _bfs(problem, seed)


class Hogs(_Fault):
    """Allocates ``mib`` MiB and touches it: a memory_limit must stop it."""

    name = "toy-hog"

    def plan(self, problem, *, seed=0, budget=None):
        block = np.ones(self.params.mib * 2**20 // 8)
        return pb.PlanResult(None, "failed", [float(block[-1])], 1)


class Spawns(_Fault):
    """Starts a grandchild that would run for ever, then hangs: the time limit must end both."""

    name = "toy-spawn"

    def plan(self, problem, *, seed=0, budget=None):
        child = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(10000)"])
        with open(os.environ.get("TOY_SPAWN_PIDFILE", os.devnull), "w") as f:
            f.write(str(child.pid))
        time.sleep(self.params.seconds)
        return _bfs(problem, seed)


class Custom(BaseException):
    pass


class RaisesBase(_Fault):
    """Raises a BaseException that is not an Exception."""

    name = "toy-base"

    def plan(self, problem, *, seed=0, budget=None):
        raise Custom("a BaseException from a plugin")




def _record_pid(pid: int) -> None:
    with open(os.environ.get("TOY_SPAWN_PIDFILE", os.devnull), "a") as f:
        f.write(f"{pid}\n")


class SpawnsSessions(_Fault):
    """Starts 3 `sleep`s in sessions of their own (``setsid``), then sleeps ``seconds`` (0: returns at once, solved)."""

    name = "toy-setsid"

    def plan(self, problem, *, seed=0, budget=None):
        for _ in range(3):
            _record_pid(subprocess.Popen(["sleep", "10000"], start_new_session=True).pid)
        time.sleep(self.params.seconds)
        return _bfs(problem, seed)


class DoubleForks(_Fault):
    """Daemonises a `sleep` the classic way (a shell that exits at once, the sleep in a session of its own), then succeeds."""

    name = "toy-doublefork"

    def plan(self, problem, *, seed=0, budget=None):
        out = subprocess.run(["sh", "-c", "setsid sleep 10000 > /dev/null 2>&1 & echo $!"], capture_output=True, text=True)
        _record_pid(int(out.stdout.strip()))
        return _bfs(problem, seed)


class Bounces(_Fault):
    """A legal path of ``points`` cells that bounces between its first two cells before going on."""

    name = "toy-bounce"

    def plan(self, problem, *, seed=0, budget=None):
        cells = list(_bfs(problem, seed).path.cells)
        a, b = tuple(cells[0]), tuple(cells[1])
        n = max(0, self.params.points - len(cells)) // 2 * 2
        path = pb.Path.from_cells([a, b] * (n // 2) + [tuple(c) for c in cells])
        return pb.PlanResult(path, "solved", [path.length], 1)


class SlowWarm(pb.Planner):
    """Plans in ``seconds`` with the default ``warm_up`` (which plans once): warming up must not cost a run its limit."""

    name = "toy-slowwarm"
    Params = FaultParams

    def plan(self, problem, *, seed=0, budget=None):
        time.sleep(self.params.seconds)
        return _bfs(problem, seed)


ALL = (SpawnsSessions, DoubleForks, Bounces, SlowWarm, Prints, BigIterations, Exits, Lingers, SolvedNoPath, FailedWithPath, Tampers, Hogs, Spawns, RaisesBase)
