"""The paper's global smoothing (Eq. 15), made safe: cubic Bezier pieces that are collision-checked.

The path is cut into consecutive groups of ``points_per_curve`` waypoints that share their end
points (0-3, 3-6, ...), so every curve starts and ends on the original path and the pieces join
continuously; the waypoints of a group are the Bezier control points (Eq. 15 for four of them). The
paper neither says how groups join nor checks the curves, so each piece is sampled and checked
exactly against the map (for a disc robot, its radius too, as the referee checks it); a piece that
collides falls back to shorter groups (3 points, then 2, i.e. the original segment), so the result
is always collision-free.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from math import comb

import numpy as np

from planbench import fits
from planbench.core.interfaces import Smoother
from planbench.core.model import Path, Problem


@dataclass(frozen=True)
class BezierParams:
    points_per_curve: int = field(default=4, metadata={"doc": "control points per piece (4 = cubic, Eq. 15)"})
    samples: int = field(default=24, metadata={"doc": "points sampled on each piece"})

    def __post_init__(self) -> None:
        if not 2 <= self.points_per_curve <= 8:
            raise ValueError("points_per_curve must lie in 2..8")
        if self.samples < 2:
            raise ValueError("samples must be >= 2")


def bezier_curve(ctrl: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Points of the Bezier curve with control points ``ctrl`` [k, 2] at parameters ``t`` (Eq. 15 for k = 4)."""
    n = len(ctrl) - 1
    t = np.asarray(t, dtype=np.float64)[:, None]
    out = np.zeros((t.shape[0], 2))
    for i, c in enumerate(ctrl):
        out += comb(n, i) * (1 - t) ** (n - i) * t**i * c
    return out


class BezierSmoother(Smoother):
    """Piecewise Bezier over every group of 4 waypoints (Eq. 15), with collision fallback per piece."""

    name = "bezier"
    version = "2"  # 2: keeps a disc robot's radius (1 checked its curves for a point only)
    Params = BezierParams

    def smooth(self, path: Path, problem: Problem) -> Path:
        pts = path.points
        t = np.linspace(0.0, 1.0, self.params.samples)
        out = [pts[:1]]
        fallbacks = 0
        a = 0
        while a < len(pts) - 1:
            k = min(self.params.points_per_curve, len(pts) - a)
            while True:
                ctrl = pts[a : a + k]
                piece = bezier_curve(ctrl, t) if k > 2 else ctrl.copy()
                piece[0], piece[-1] = ctrl[0], ctrl[-1]  # exact joins
                if k == 2 or fits(piece, problem):  # the robot's own terms: a disc keeps its radius
                    break
                k -= 1
                fallbacks += 1
            out.append(piece[1:])
            a += k - 1
        smoothed = np.vstack(out)
        self.last_fallbacks = fallbacks
        return Path(smoothed)
