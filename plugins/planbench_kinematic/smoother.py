"""``rs-shortcut``: a curvature-bounded smoother that turns a grid (or any-angle) path into a drivable one."""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numba as nb
import numpy as np

from planbench import Path, PluginError, Problem, Smoother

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

    def __post_init__(self) -> None:
        checks = [
            (self.turning_radius > 0, "turning_radius must be > 0"),
            (self.max_stretch >= 1, "max_stretch must be >= 1"),
            (self.headings >= 1, "headings must be >= 1"),
            (0 < self.robot_radius < 0.5, "robot_radius must lie in (0, 0.5)"),
            (0 < self.sample_step <= self.robot_radius, "sample_step must lie in (0, robot_radius]"),
        ]
        for ok, msg in checks:
            if not ok:
                raise ValueError(msg)


@nb.njit(cache=True)
def _greedy(occ, rr, sample, pts, heads, goal_fixed, r, reverse, max_stretch, n_alt):
    """From each reached waypoint join the farthest later one that a collision-free curve reaches.

    Pass 0 arrives with the path's own heading and a curve at most ``max_stretch`` times the path it
    replaces; pass 1 (only when pass 0 finds nothing) also tries ``n_alt`` headings and allows one
    extra loop (2 pi r). Returns (samples, count, failed waypoint or -1).
    """
    n = len(pts)
    along = np.zeros(n)
    for i in range(1, n):
        along[i] = along[i - 1] + math.hypot(pts[i, 0] - pts[i - 1, 0], pts[i, 1] - pts[i - 1, 1])
    kinds, lens = np.zeros((80, MAX_SEG), np.int64), np.zeros((80, MAX_SEG))
    nseg, total = np.zeros(80, np.int64), np.zeros(80)
    cap_out = 1024
    out = np.zeros((cap_out, 3))
    out[0, 0], out[0, 1], out[0, 2] = pts[0, 0], pts[0, 1], heads[0]
    m = 1
    i = 0
    x, y, th = pts[0, 0], pts[0, 1], heads[0]
    while i < n - 1:
        found = -1
        fh = 0.0
        fk = np.zeros(MAX_SEG, np.int64)
        fl = np.zeros(MAX_SEG)
        fn = 0
        for pas in range(2):
            j = n - 1
            while j > i and found < 0:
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
                            found, fh, fn = j, hj, nseg[q]
                            fk[:] = kinds[q]
                            fl[:] = lens[q]
                            break
                    if found >= 0:
                        break
                j -= 1
            if found >= 0:
                break
        if found < 0:
            return out, m, i
        need = m + word_count(fl, fn, r, sample) + 1
        if need > len(out):
            bigger = np.zeros((max(need, 2 * len(out)), 3))
            bigger[:m] = out[:m]
            out = bigger
        m = word_samples(x, y, th, fk, fl, fn, r, sample, out, m)
        out[m - 1, 0], out[m - 1, 1] = pts[found, 0], pts[found, 1]  # exact waypoint (the word ends within 1e-6 r)
        i = found
        x, y, th = pts[i, 0], pts[i, 1], out[m - 1, 2]
    return out, m, -1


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
    """Greedy farthest-reachable shortcutting with Reeds-Shepp (or Dubins) curves of the turning radius:
    drivable by construction, collision-checked every sample_step for the disc robot; fails honestly."""

    name = "rs-shortcut"
    Params = RsShortcutParams
    version = "1"

    def smooth(self, path: Path, problem: Problem) -> Path:
        p = self.params
        pts = np.ascontiguousarray(path.points, dtype=float)
        keep = np.ones(len(pts), dtype=bool)
        keep[1:] = np.hypot(*np.diff(pts, axis=0).T) > 1e-9
        pts = pts[keep]
        if len(pts) < 2:
            return Path(pts)
        heads = path_headings(pts, problem.start_heading, problem.goal_heading)
        occ = np.ascontiguousarray(problem.map.occupied)
        out, m, failed = _greedy(occ, p.robot_radius, p.sample_step, pts, heads, problem.goal_heading is not None,
                                 float(p.turning_radius), p.space == "reeds-shepp", p.max_stretch, p.headings)
        if failed >= 0:
            x, y = pts[failed] - 0.5
            raise PluginError(
                f"rs-shortcut: no collision-free {p.space} curve of radius {p.turning_radius:g} leaves waypoint {failed} "
                f"({x:.2f},{y:.2f}) towards any later waypoint: the path has no drivable shortcut here"
            )
        s = out[:m]
        return Path(s[:, :2], headings=s[:, 2], min_turn_radius=float(p.turning_radius))
