"""Line-of-sight shortcutting: the plain baseline any smoother should beat on curvature."""
from __future__ import annotations

import numpy as np

from planbench.core.interfaces import NoParams, Smoother
from planbench.core.model import Path, Problem


class ShortcutSmoother(Smoother):
    """Greedy line-of-sight pruning: from each kept waypoint jump to the farthest one in sight."""

    name = "shortcut"
    Params = NoParams

    def smooth(self, path: Path, problem: Problem) -> Path:
        pts = path.points
        m = problem.map
        keep = [0]
        i = 0
        while i < len(pts) - 1:
            j = len(pts) - 1
            while j > i + 1 and not m.segment_free(pts[i], pts[j]):
                j -= 1
            keep.append(j)
            i = j
        return Path(pts[np.array(keep)])
