"""A third-party planner: breadth-first search by move count (not by length), to show the plugin route."""
from collections import deque
from dataclasses import dataclass, field

import planbench as pb


@dataclass(frozen=True)
class BfsParams:
    diagonal_moves: bool = field(default=True, metadata={"doc": "allow the 4 diagonal moves"})


class Bfs(pb.Planner):
    """Breadth-first search by number of moves: few moves, not the shortest length."""

    name = "toy-bfs"
    Params = BfsParams

    def plan(self, problem, *, seed=0, budget=None):
        m = problem.map
        prev = {problem.start: None}
        queue = deque([problem.start])
        while queue:
            c = queue.popleft()
            if c == problem.goal:
                break
            for n in m.neighbours(*c):
                if (self.params.diagonal_moves or n[0] == c[0] or n[1] == c[1]) and n not in prev:
                    prev[n] = c
                    queue.append(n)
        if problem.goal not in prev:
            return pb.PlanResult(None, "failed", info={"reason": "goal unreachable"})
        cells, c = [], problem.goal
        while c is not None:
            cells.append(c)
            c = prev[c]
        path = pb.Path.from_cells(cells[::-1])
        return pb.PlanResult(path, "solved", history=[path.length], iterations=1)




@dataclass(frozen=True)
class FaultParams:
    seconds: float = field(default=30.0, metadata={"doc": "how long toy-sleep sleeps"})


class Raises(pb.Planner):
    """Always raises: the harness must record an error run and carry on."""

    name = "toy-raise"
    Params = FaultParams

    def warm_up(self):
        pass

    def plan(self, problem, *, seed=0, budget=None):
        raise RuntimeError(f"toy planner failure on seed {seed}")


class Sleeps(pb.Planner):
    """Sleeps past any sensible time limit: the harness must kill it and record a timeout."""

    name = "toy-sleep"
    Params = FaultParams

    def warm_up(self):
        pass

    def plan(self, problem, *, seed=0, budget=None):
        import time

        time.sleep(self.params.seconds)
        return Bfs().plan(problem, seed=seed)


class Aborts(pb.Planner):
    """Kills its own process: the harness must record a crash and carry on."""

    name = "toy-abort"
    Params = FaultParams

    def warm_up(self):
        pass

    def plan(self, problem, *, seed=0, budget=None):
        import os

        os.abort()


class Cheats(pb.Planner):
    """Claims a path straight through obstacles: the referee must reject it."""

    name = "toy-cheat"
    Params = FaultParams

    def warm_up(self):
        pass

    def plan(self, problem, *, seed=0, budget=None):
        import numpy as np

        pts = np.array([problem.start_point, problem.goal_point])
        return pb.PlanResult(pb.Path(pts), "solved", history=[1.0], iterations=1)


@pb.hookimpl
def register_planners(register):
    from planbench_toy import faults

    for cls in (Bfs, Raises, Sleeps, Aborts, Cheats, *faults.ALL):
        register(cls)
