"""``rs-shortcut``: a curvature-bounded smoother that turns a grid (or any-angle) path into a drivable one."""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Literal

import numba as nb
import numpy as np

from planbench import Path, PluginError, Problem, Smoother

from planbench_kinematic.planners import checked_radius, warm_size
from planbench_kinematic.curves import MAX_SEG, word_count, word_free, word_samples, words


def _p(default, doc):
    return field(default=default, metadata={"doc": doc})


@dataclass(frozen=True)
class RsShortcutParams:
    """Radius, curve family and the greedy's limits."""

    turning_radius: float = _p(1.5, "minimum turning radius in cells")
    space: Literal["reeds-shepp", "dubins"] = _p("reeds-shepp", "curve family: reeds-shepp (may reverse) or dubins (forward only)")
    max_stretch: float = _p(1.5, "a curve may be at most this times the path length it replaces (no loops around the map)")
    headings: int = _p(16, "evenly spaced headings tried at a waypoint when the path's own heading gives no curve")
    robot_radius: float = _p(0.1, "disc robot radius in cells, in (0, 0.5) (the OMPL plugin's default)")
    sample_step: float = _p(0.05, "collision-check and output spacing along curves, cells (<= robot_radius)")
    max_joins: int = _p(400, "attempted joins, backtracking included, before the smoother gives up")

    def __post_init__(self) -> None:
        checks = [
            (self.turning_radius > 0, "turning_radius must be > 0"),
            (self.max_stretch >= 1, "max_stretch must be >= 1"),
            (self.headings >= 1 and self.max_joins >= 1, "headings and max_joins must be >= 1"),
            (0 < self.robot_radius < 0.5, "robot_radius must lie in (0, 0.5)"),
            (0 < self.sample_step <= self.robot_radius, "sample_step must lie in (0, robot_radius]"),
        ]
        for ok, msg in checks:
            if not ok:
                raise ValueError(msg)


@nb.njit(cache=True)
def _first_join(occ, rr, sample, pts, along, heads, goal_fixed, x, y, th, i, jmax, r, reverse, max_stretch, n_alt,
                kinds, lens, nseg, total, fk, fl):
    """The farthest waypoint j in (i, jmax] that a collision-free curve from pose (x, y, th) at waypoint i reaches.

    Pass 0 arrives with the path's own heading and a curve at most ``max_stretch`` times the path it
    replaces; pass 1 (only when pass 0 finds nothing) also tries ``n_alt`` headings and allows one extra
    loop (2 pi r). Returns (j, arrival heading, segments of the word in fk/fl), j = -1 when none.
    """
    n = len(pts)
    for pas in range(2):
        for j in range(jmax, i, -1):
            cap = max_stretch * (along[j] - along[i]) + 1e-9
            if pas == 1:
                cap += 2.0 * math.pi * r
            fixed = j == n - 1 and goal_fixed
            tries = 1 if (pas == 0 or fixed) else n_alt + 1
            for a in range(tries):
                hj = heads[j] if a == 0 else heads[j] + 2.0 * math.pi * a / n_alt
                c = words(x, y, th, pts[j, 0], pts[j, 1], hj, r, reverse, kinds, lens, nseg, total)
                for q in range(c):
                    if total[q] > cap:
                        break
                    if word_free(occ, rr, sample, x, y, th, kinds[q], lens[q], nseg[q], r):
                        fk[:] = kinds[q]
                        fl[:] = lens[q]
                        return j, hj, nseg[q]
    return -1, 0.0, 0


@nb.njit(cache=True)
def _sample_word(x, y, th, fk, fl, n, r, sample):
    out = np.zeros((word_count(fl, n, r, sample), 3))
    word_samples(x, y, th, fk, fl, n, r, sample, out, 0)
    return out


def _shortcut(occ, p: "RsShortcutParams", pts: np.ndarray, heads: np.ndarray, goal_fixed: bool) -> tuple[np.ndarray | None, int]:
    """Depth-first greedy: join the farthest reachable waypoint; when a reached pose is a dead end, go back and
    join a nearer waypoint instead (at most ``max_joins`` attempts). Returns (samples, -1) or (None, stuck waypoint)."""
    along = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(pts, axis=0).T))])
    kinds, lens = np.zeros((80, MAX_SEG), np.int64), np.zeros((80, MAX_SEG))
    nseg, total = np.zeros(80, np.int64), np.zeros(80)
    fk, fl = np.zeros(MAX_SEG, np.int64), np.zeros(MAX_SEG)
    r, reverse, last = float(p.turning_radius), p.space == "reeds-shepp", len(pts) - 1
    stack: list[list] = [[0, (float(pts[0, 0]), float(pts[0, 1]), float(heads[0])), last]]  # waypoint, pose, farthest target left
    pieces: list[np.ndarray] = []
    worst = 0
    for _ in range(p.max_joins):
        i, pose, jmax = stack[-1]
        if i == last:
            return np.vstack([np.array([stack[0][1]]), *pieces]), -1
        j, hj, nw = _first_join(occ, p.robot_radius, p.sample_step, pts, along, heads, goal_fixed, *pose, i, jmax, r, reverse,
                                p.max_stretch, p.headings, kinds, lens, nseg, total, fk, fl)
        if j < 0:
            worst = max(worst, i)
            stack.pop()
            if not stack:
                return None, worst
            pieces.pop()
            continue
        stack[-1][2] = j - 1
        piece = _sample_word(*pose, fk, fl, nw, r, p.sample_step)
        piece[-1, :2] = pts[j]  # exact waypoint (the word ends within 1e-6 r)
        pieces.append(piece)
        stack.append([j, (float(pts[j, 0]), float(pts[j, 1]), float(piece[-1, 2])), last])
    return None, worst


def start_pose(problem: Problem) -> float:
    """The heading every kinematic entry starts at: the problem's, else facing the goal (as hybrid A* and OMPL)."""
    if problem.start_heading is not None:
        return float(problem.start_heading)
    (sx, sy), (gx, gy) = problem.start, problem.goal
    return math.atan2(gy - sy, gx - sx) if (gx, gy) != (sx, sy) else 0.0


def path_headings(points: np.ndarray, start: float | None, goal: float | None) -> np.ndarray:
    """Heading at each waypoint: the problem's at the ends when given, else along the path (central difference)."""
    d = np.zeros(len(points))
    seg = np.diff(points, axis=0)
    if len(seg) == 0:
        return d
    ang = np.arctan2(seg[:, 1], seg[:, 0])
    d[0], d[-1] = ang[0], ang[-1]
    if len(points) > 2:
        c = points[2:] - points[:-2]
        d[1:-1] = np.arctan2(c[:, 1], c[:, 0])
    if start is not None:
        d[0] = start
    if goal is not None:
        d[-1] = goal
    return d


class RsShortcut(Smoother):
    """Farthest-reachable shortcutting with Reeds-Shepp (or Dubins) curves of the turning radius, backtracking
    from dead ends: drivable by construction, collision-checked every sample_step for the disc robot; fails honestly."""

    name = "rs-shortcut"
    Params = RsShortcutParams
    version = "2"  # 2: starts at the problem's start heading, else facing the goal (was: the path's first segment)

    def warm_up(self, problem: Problem | None = None) -> None:
        """Smooth a one-turn path on a tiny problem with room for the turning radius, so the join search and the
        sampling of a found curve are both compiled before the first timed run."""
        from planbench import tiny_path, tiny_problem

        tiny = tiny_problem(problem, warm_size(self.params.turning_radius))
        self.smooth(tiny_path(tiny), tiny)

    def smooth(self, path: Path, problem: Problem) -> Path:
        p = self.params
        pts = np.ascontiguousarray(path.points, dtype=float)
        keep = np.ones(len(pts), dtype=bool)
        keep[1:] = np.hypot(*np.diff(pts, axis=0).T) > 1e-9
        pts = pts[keep]
        if len(pts) < 2:
            return Path(pts)
        heads = path_headings(pts, start_pose(problem), problem.goal_heading)
        occ = np.ascontiguousarray(problem.map.occupied)
        rr = checked_radius(p, problem)
        out, failed = _shortcut(occ, replace(p, robot_radius=rr, sample_step=min(p.sample_step, rr)), pts, heads,
                                problem.goal_heading is not None)
        if out is None:
            x, y = pts[failed] - 0.5
            raise PluginError(
                f"rs-shortcut: no collision-free {p.space} curve of radius {p.turning_radius:g} continues from waypoint "
                f"{failed} ({x:.2f},{y:.2f}) towards the goal (after backtracking): the path has no drivable shortcut here"
            )
        return Path(out[:, :2], headings=out[:, 2], min_turn_radius=float(p.turning_radius))
