"""Per-edge geometry for variant heuristics: each (cell, direction) edge's target cell and angles.

Arrays are flat over edges (index cell * 8 + d); edges that leave the map or are not legal moves are
marked invalid so a variant can give them -inf in log space.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from planbench.core.model import Problem
from planbench_search.kernels import COST, DX, DY


@dataclass(frozen=True)
class Edges:
    """Geometry of every directed edge of a problem's map."""

    valid: np.ndarray      # bool [N*8]: a legal move
    target: np.ndarray     # int [N*8]: the cell it enters (clipped where invalid)
    step: np.ndarray       # float [N*8]: d_ij, 1 or sqrt 2
    goal_cos: np.ndarray   # float [N*8]: cos of the angle between the move and the direction to the goal
    d_start: np.ndarray    # float [N]: straight-line distance from the start to each cell
    d_goal: np.ndarray     # float [N]: straight-line distance from each cell to the goal

    @classmethod
    def of(cls, problem: Problem) -> "Edges":
        m = problem.map
        h, w = m.height, m.width
        n = h * w
        ys, xs = np.divmod(np.arange(n), w)
        bits = m.move_mask.astype(np.int64)
        d = np.arange(8)
        valid = ((bits[:, None] >> d[None, :]) & 1).astype(bool).reshape(-1)
        tx = np.clip(xs[:, None] + DX[None, :], 0, w - 1)
        ty = np.clip(ys[:, None] + DY[None, :], 0, h - 1)
        target = (ty * w + tx).reshape(-1)
        gx, gy = problem.goal
        sx, sy = problem.start
        to_goal = np.stack([gx - xs, gy - ys], axis=1).astype(float)
        norm = np.hypot(to_goal[:, 0], to_goal[:, 1])
        norm[norm == 0] = 1.0
        move = np.stack([DX, DY], axis=1) / COST[:, None]
        goal_cos = ((to_goal / norm[:, None]) @ move.T).reshape(-1)
        return cls(
            valid=valid,
            target=target,
            step=np.tile(COST, n),
            goal_cos=goal_cos,
            d_start=np.hypot(xs - sx, ys - sy).astype(float),
            d_goal=np.hypot(xs - gx, ys - gy).astype(float),
        )


def octile(problem: Problem) -> float:
    """Octile distance from start to goal: the obstacle-free lower bound of any grid path."""
    dx = abs(problem.goal[0] - problem.start[0])
    dy = abs(problem.goal[1] - problem.start[1])
    return dx + dy + (math.sqrt(2) - 2) * min(dx, dy)


def log_or_inf(x: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """log(x) on valid edges, -inf elsewhere (and where x <= 0)."""
    out = np.full(x.shape, -np.inf)
    ok = valid & (x > 0)
    out[ok] = np.log(x[ok])
    return out


def mean_branching(problem: Problem) -> float:
    """Average number of legal moves per free cell: MMAS's 'avg' in its tau_min formula."""
    m = problem.map
    bits = m.move_mask[~m.occupied.reshape(-1)].astype(np.int64)
    counts = sum((bits >> d) & 1 for d in range(8))
    return float(np.mean(counts)) if counts.size else 2.0
