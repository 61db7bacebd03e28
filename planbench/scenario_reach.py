"""Which problems of a scenario file a robot can do: per line, whether the disc fits at start and goal and reaches it."""
from __future__ import annotations

import math
from dataclasses import dataclass

from planbench.core.gridmap import GridMap
from planbench.core.model import Problem
from planbench.errors import ProblemError
from planbench.formats import ScenarioLine

SHOWN = 5  # unreachable lines named by `check-map`


@dataclass(frozen=True)
class Reach:
    """One scenario line for one robot: ``why`` is empty when the robot can do it, else what stops it."""

    line: ScenarioLine
    optimum: float
    why: str = ""

    @property
    def reachable(self) -> bool:
        return not self.why


def scenario_reach(grid: GridMap, lines: list[ScenarioLine], robot_radius: float) -> list[Reach]:
    """Each line's verdict on ``grid`` (its corner rule) for a disc of ``robot_radius`` (0: a point): the optimum on
    the robot's map (``Problem.free_map``) or why there is none."""
    from planbench.oracle import optimum

    out = []
    for s in lines:
        try:
            prob = Problem(grid, s.start, s.goal, robot_radius=robot_radius)
        except ProblemError as exc:
            out.append(Reach(s, math.inf, str(exc)))
            continue
        blocked = [w for w, (x, y) in (("start", s.start), ("goal", s.goal)) if prob.free_map.occupied[y, x]]
        if blocked:
            out.append(Reach(s, math.inf, f"the robot does not fit at the {' and the '.join(blocked)}"))
            continue
        best = optimum(prob)
        out.append(Reach(s, best, "" if math.isfinite(best) else "the goal is cut off from the start"))
    return out


def reach_lines(name: str, grid: GridMap, reach: list[Reach], robot_radius: float) -> list[str]:
    """`check-map`'s report: counts, then the first unreachable lines with their file line numbers."""
    robot = f"a robot of radius {robot_radius:g}" if robot_radius > 0 else "a point robot"
    bad = [r for r in reach if not r.reachable]
    out = [f"scenario {name}: {len(reach)} problems; {robot} can do {len(reach) - len(bad)} and cannot do {len(bad)} "
           f"under the {grid.diagonal} rule"]
    for r in bad[:SHOWN]:
        s = r.line
        out.append(f"  line {s.line} (problem {s.index}) {s.start} -> {s.goal}: {r.why}")
    if len(bad) > SHOWN:
        out.append(f"  ... and {len(bad) - SHOWN} more; a campaign's map entry with skip_unreachable = true leaves them out")
    return out
