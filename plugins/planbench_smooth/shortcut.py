"""Line-of-sight shortcutting: the plain baseline any smoother should beat on curvature."""
from __future__ import annotations

import numpy as np

from planbench.core.interfaces import NoParams, Smoother
from planbench.core.model import Path, Problem
from planbench.metrics import CLEARANCE_STEP, sample_polyline
from planbench import fits


def line_of_sight(points: np.ndarray, problem: Problem, clearance: float = 0.0) -> np.ndarray:
    """Greedy pruning: from each kept waypoint jump to the farthest later one the problem's robot can reach in a
    straight line (exactly collision-free; a disc robot keeps its radius), preferring, with ``clearance`` > 0,
    segments that keep that distance from obstacles (sampled every 0.05). The next waypoint is always accepted:
    the path's own legs stay as they are."""
    grid = problem.map

    def ok(p, q) -> bool:
        seg = np.array([p, q])
        if clearance > problem.robot_radius:  # the preferred clearance, on the same samples, implies the robot's
            return grid.segment_free(p, q) and grid.min_clearance(sample_polyline(seg, CLEARANCE_STEP)) >= clearance
        return fits(seg, problem)  # exactly collision-free, and a disc robot keeps its radius

    keep = [0]
    i = 0
    while i < len(points) - 1:
        j = len(points) - 1
        while j > i + 1 and not ok(points[i], points[j]):
            j -= 1
        keep.append(j)
        i = j
    return points[np.array(keep)]


class ShortcutSmoother(Smoother):
    """Greedy line-of-sight pruning: from each kept waypoint jump to the farthest one in sight."""

    name = "shortcut"
    version = "2"  # 2: keeps a disc robot's radius (1 checked its curves for a point only)
    Params = NoParams

    def smooth(self, path: Path, problem: Problem) -> Path:
        return Path(line_of_sight(path.points, problem))
