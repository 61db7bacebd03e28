"""The ``hybrid-astar`` planner: a car with a minimum turning radius, searched on a grid of poses."""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from planbench import Deadline, Path, Planner, PlanResult, PluginError, Problem

from planbench_kinematic import search


def _p(default, doc):
    return field(default=default, metadata={"doc": doc})


@dataclass(frozen=True)
class HybridParams:
    """Car model, motion primitives, costs and the search grid (defaults measured on Map-1/2/3, no-cut)."""

    turning_radius: float = _p(1.5, "minimum turning radius in cells (the OMPL plugin's Ackermann default)")
    reverse: bool = _p(True, "allow reversing (Reeds-Shepp analytic expansion); false = forward only (Dubins)")
    step: float = _p(1.0, "arc length of one motion primitive, cells")
    steer_levels: int = _p(5, "curvature levels per direction, odd: 3 = hard left/straight/hard right, 5 adds half steering")
    heading_bins: int = _p(72, "heading bins of the closed set (72 = 5 degrees)")
    xy_resolution: float = _p(0.5, "position bins of the closed set, cells")
    reverse_cost: float = _p(1.5, "cost factor on reversing arc length")
    switch_cost: float = _p(2.0, "added cost (cells) for each change of driving direction")
    steer_cost: float = _p(1.05, "cost factor on turning arc length (prefers straight driving)")
    goal_headings: int = _p(8, "evenly spaced goal yaws accepted when the problem leaves the goal heading free")
    start_heading: float | None = _p(None, "start yaw in radians; None = the problem's, else facing the goal (as the OMPL plugin)")
    robot_radius: float = _p(0.1, "disc robot radius in cells, in (0, 0.5) (the OMPL plugin's default)")
    sample_step: float = _p(0.05, "collision-check and output spacing along motions, cells (<= robot_radius)")
    shot_every: int = _p(5, "try the analytic Reeds-Shepp/Dubins expansion every this many expansions (always near the goal)")
    max_nodes: int = _p(600_000, "node limit; the plan fails when it is reached")

    def __post_init__(self) -> None:
        checks = [
            (self.turning_radius > 0, "turning_radius must be > 0"),
            (self.step > 0, "step must be > 0"),
            (self.steer_levels >= 3 and self.steer_levels % 2 == 1, "steer_levels must be odd and >= 3"),
            (self.heading_bins >= 8, "heading_bins must be >= 8"),
            (self.xy_resolution > 0, "xy_resolution must be > 0"),
            (self.reverse_cost >= 1 and self.steer_cost >= 1 and self.switch_cost >= 0, "costs must not reward a move"),
            (self.goal_headings >= 1, "goal_headings must be >= 1"),
            (0 < self.robot_radius < 0.5, "robot_radius must lie in (0, 0.5)"),
            (0 < self.sample_step <= self.robot_radius, "sample_step must lie in (0, robot_radius]: corners could be clipped"),
            (self.shot_every >= 1 and self.max_nodes >= 1, "shot_every and max_nodes must be >= 1"),
        ]
        for ok, msg in checks:
            if not ok:
                raise ValueError(msg)


def robot_radius(params, problem: Problem) -> float:
    """The disc the motions are checked for: the experiment's robot when it has one, else the parameter."""
    r = float(problem.robot_radius) if problem.robot_radius > 0 else float(params.robot_radius)
    if disc_margin(r, params.sample_step) >= 0.5:
        raise PluginError(f"the kinematic plugin checks discs narrower than a cell: robot radius {r:g} plus half the "
                          f"sample_step {params.sample_step:g} must stay below 0.5 (a smaller robot or sample_step)")
    return r


def checked_radius(params, problem: Problem) -> float:
    """The disc checked at each sample: the experiment's robot with half a sample of margin (the referee holds every
    point to it), else the parameters' radius as it always was (a point problem needs only collision freedom)."""
    r = robot_radius(params, problem)
    return disc_margin(r, params.sample_step) if problem.robot_radius > 0 else r


def disc_margin(radius: float, sample_step: float) -> float:
    """The radius checked at each sample so that every point between two samples, not only the samples, keeps
    ``radius``: a point between samples is at most half a step from one of them (the referee samples chords too)."""
    return radius + sample_step / 2


def warm_size(turning_radius: float) -> int:
    """The side of a warm-up map on which a car of this turning radius reaches the opposite corner (four radii)."""
    return max(10, math.ceil(4 * turning_radius) + 2)


class HybridAStar(Planner):
    """Hybrid A* (Dolgov et al. 2008): forward/reverse arcs at the turning radius plus straight moves on
    continuous poses, closed per (cell, heading) bin, heuristic max(non-holonomic without obstacles,
    holonomic with obstacles), analytic Reeds-Shepp (Dubins without reversing) expansion to the goal."""

    name = "hybrid-astar"
    Params = HybridParams
    version = "2"  # 2: honours the budget
    grid = False

    def warm_up(self, problem: Problem | None = None) -> None:
        """Plan a tiny problem of the run's kind that the car can solve (room for its turns), so the search, the
        analytic expansion and the trace of the path are all compiled before the first timed run."""
        from planbench import tiny_problem

        self.plan(tiny_problem(problem, warm_size(self.params.turning_radius)), seed=0)

    def plan(self, problem: Problem, *, seed: int = 0, budget: float | None = None) -> PlanResult:
        """Deterministic (seed unused); ``max_nodes`` bounds the work and ``budget`` (seconds) the time: a search the
        budget stops fails with that reason (``info['stopped_by']`` says which ended it)."""
        p = self.params
        t0, deadline = time.perf_counter(), Deadline(budget)  # the budget counts from the call, on the run's clock
        m = problem.map
        occ = np.ascontiguousarray(m.occupied)
        (sx, sy), (gx, gy) = problem.start_point, problem.goal_point
        start = p.start_heading if p.start_heading is not None else problem.start_heading
        if start is None:
            start = math.atan2(gy - sy, gx - sx) if (gx, gy) != (sx, sy) else 0.0
        if problem.goal_heading is not None:
            yaws = np.array([problem.goal_heading], dtype=float)
        else:
            yaws = np.array([-math.pi + 2 * math.pi * k / p.goal_headings for k in range(p.goal_headings)])
        hol = search.holonomic_distances(occ, int(problem.goal[0]), int(problem.goal[1]))
        k = (p.steer_levels - 1) // 2
        steer = np.array([i / k for i in range(-k, k + 1)], dtype=float)
        r = float(p.turning_radius)
        stop = np.zeros(1, dtype=np.int64)
        with deadline.watch(lambda: stop.__setitem__(0, 1)):  # the budget ends the search: the compiled loop reads the flag
            status, X, Y, TH, PAR, PSTEER, PDIR, node, kinds, lens, nseg, expansions = search.hybrid_astar(
                occ, hol, checked_radius(p, problem), p.sample_step, float(sx), float(sy),
                float(start), float(gx), float(gy), yaws, r, p.reverse, p.step, steer, p.heading_bins, p.xy_resolution,
                p.reverse_cost, p.switch_cost, p.steer_cost, p.shot_every, 2.0 * r, p.max_nodes, stop,
            )
        info = {"expanded": int(expansions), "nodes": int(len(X)),
                "stopped_by": {1: "done", 0: "done", -1: "cap", -2: "budget"}[int(status)]}
        if status != 1:
            info["reason"] = {-1: "node limit reached", -2: f"budget of {budget:g} s ({deadline.clock} clock) spent before the goal was reached"
                              if budget is not None else "stopped"}.get(int(status), "no collision-free motion reaches the goal")
            return PlanResult(None, "failed", np.array([np.nan]), int(expansions), time.perf_counter() - t0, info)
        s = search.trace(X, Y, TH, PAR, PSTEER, PDIR, node, steer, r, p.step, p.sample_step, kinds, lens, nseg)
        s[-1, 0], s[-1, 1] = gx, gy  # the analytic word ends on the goal within 1e-6 * r: make it exact
        path = Path(s[:, :2], headings=s[:, 2], min_turn_radius=r)
        info["cost"] = float(path.length)
        return PlanResult(path, "solved", np.array([path.length]), int(expansions), time.perf_counter() - t0, info)
