"""Smoothers (and planners' prepare steps) that misbehave on purpose, one way each: the planner's path must survive;
and a smoother that records its warm-up, to show it happens before the first timed smoothing."""
import os
import time
from dataclasses import dataclass, field

import numpy as np

import planbench as pb


class _Fault(pb.Smoother):
    def warm_up(self, problem=None):
        pass  # the fault is the smoothing itself


class Raises(_Fault):
    """Raises on every path."""

    name = "toy-smooth-raise"

    def smooth(self, path, problem):
        raise RuntimeError("toy smoother failure")


class Hangs(_Fault):
    """Never returns."""

    name = "toy-smooth-hang"

    def smooth(self, path, problem):
        time.sleep(10_000)


class Exits(_Fault):
    """Ends its process with exit status 7."""

    name = "toy-smooth-exit"

    def smooth(self, path, problem):
        os._exit(7)


class ReturnsNone(_Fault):
    """Returns None instead of a path."""

    name = "toy-smooth-none"

    def smooth(self, path, problem):
        return None


class ReturnsText(_Fault):
    """Returns a string instead of a path."""

    name = "toy-smooth-text"

    def smooth(self, path, problem):
        return "a smooth path"


class Oversize(_Fault):
    """Returns the planner's polyline resampled to 10**6 points (collision-free, but far more than a run may return)."""

    name = "toy-smooth-huge"

    def smooth(self, path, problem):
        pts = path.points
        t = np.linspace(0.0, len(pts) - 1.0, 1_000_000)
        i = np.minimum(t.astype(int), len(pts) - 2)
        f = (t - i)[:, None]
        return pb.Path(pts[i] * (1 - f) + pts[i + 1] * f)


_warmed: list[str] = []  # what this process's Recorder warm-ups saw


class Recorder(pb.Smoother):
    """Returns the path unchanged; appends what its warm-up saw and, per smoothing, whether it was warmed in this
    process before, to the file TOY_RECORD names."""

    name = "toy-smooth-record"

    def _write(self, line):
        with open(os.environ.get("TOY_RECORD", os.devnull), "a") as f:
            f.write(line + "\n")

    def warm_up(self, problem=None):
        what = (f"warm {problem.map.width}x{problem.map.height} {problem.map.diagonal} r={problem.robot_radius:g} "
                f"start_heading={problem.start_heading is not None} goal_heading={problem.goal_heading is not None}")
        _warmed.append(what)
        self._write(what)

    def smooth(self, path, problem):
        self._write(f"smooth warmed={len(_warmed)} r={problem.robot_radius:g}")
        return path


@dataclass(frozen=True)
class CompileParams:
    seconds: float = field(default=3.0, metadata={"doc": "how long the warm-up takes (as a numba compile would)"})


class SlowCompile(pb.Smoother):
    """Returns the path unchanged at once, after a warm-up of ``seconds`` (a cold compile): off the smoother's clock."""

    name = "toy-smooth-compile"
    Params = CompileParams

    def warm_up(self, problem=None):
        time.sleep(self.params.seconds)

    def smooth(self, path, problem):
        return path


class _Bfs(pb.Planner):
    def warm_up(self, problem=None):
        pass

    def plan(self, problem, *, seed=0, budget=None):
        from planbench_toy import Bfs

        return Bfs().plan(problem, seed=seed)


class PrepareHangs(_Bfs):
    """A breadth-first planner whose prepare(grid) never returns."""

    name = "toy-prepare-hang"

    def prepare(self, grid):
        time.sleep(10_000)


class PlanSlowCompile(_Bfs):
    """Plans at once, after a warm-up of ``seconds`` (a cold compile) that may exceed the run's time limit."""

    name = "toy-compile"
    Params = CompileParams

    def warm_up(self, problem=None):
        time.sleep(self.params.seconds)


class PrepareExits(_Bfs):
    """A breadth-first planner whose prepare(grid) ends its process."""

    name = "toy-prepare-exit"

    def prepare(self, grid):
        os._exit(5)


SMOOTHERS = (Raises, Hangs, Exits, ReturnsNone, ReturnsText, Oversize, Recorder, SlowCompile)


@pb.hookimpl
def register_smoothers(register):
    for cls in SMOOTHERS:
        register(cls)


@pb.hookimpl
def register_planners(register):
    for cls in (PrepareHangs, PrepareExits, PlanSlowCompile):
        register(cls)
