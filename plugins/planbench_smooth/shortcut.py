"""Line-of-sight shortcutting: the plain baseline any smoother should beat on curvature."""
from __future__ import annotations

import numpy as np

from planbench.core.gridmap import GridMap
from planbench.core.interfaces import NoParams, Smoother
from planbench.core.model import Path, Problem
from planbench.metrics import CLEARANCE_STEP, sample_polyline


def line_of_sight(points: np.ndarray, grid: GridMap, clearance: float = 0.0) -> np.ndarray:
    """Greedy pruning: from each kept waypoint jump to the farthest later one in exact line of sight
    (and, with ``clearance`` > 0, whose segment keeps that distance from obstacles, sampled every 0.05)."""

    def ok(p, q) -> bool:
        if not grid.segment_free(p, q):
            return False
        return clearance <= 0 or grid.min_clearance(sample_polyline(np.array([p, q]), CLEARANCE_STEP)) >= clearance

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
    Params = NoParams

    def smooth(self, path: Path, problem: Problem) -> Path:
        return Path(line_of_sight(path.points, problem.map))
