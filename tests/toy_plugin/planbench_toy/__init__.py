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


@pb.hookimpl
def register_planners(register):
    register(Bfs)
