"""OMPL's geometric planners as planbench planners; each plan runs in a fresh child (see worker.py)."""
from __future__ import annotations

import math
import pickle
import subprocess
import time
from pathlib import Path as FsPath
from typing import Any, ClassVar

import numpy as np

from planbench import Deadline, child_command, child_env, generator_seed, signal_name
from planbench.core.interfaces import Planner
from planbench.core.model import Path, PlanResult, Problem
from planbench.errors import ParameterError, ProblemError
from planbench_ompl.params import BitParams, FmtParams, KpieceParams, OmplParams, RangeParams, TreeParams

WORKER = FsPath(__file__).with_name("worker.py")
STARTUP_GRACE = 20.0  # seconds a child may take beyond its planning budget (start-up, interpolation)
CPU_SLACK = 4.0  # a CPU-second budget may take this many times longer in wall seconds on a busy machine


class OmplPlanner(Planner):
    """Common driver: builds the request, runs the child, turns its reply into a PlanResult."""

    grid = False
    version = "1"
    ompl_class: ClassVar[str]
    Params = OmplParams
    counter: ClassVar[str] = "checks"  # what max_iterations counts: numIterations, milestoneCount, validity checks or none
    anytime: ClassVar[bool] = False  # exposes bestCost(): a convergence history per iteration
    bidirectional: ClassVar[bool] = False  # joins motions end to end in both directions: wrong on one-way Dubins
    one_goal_state: ClassVar[bool] = False  # a free goal heading becomes the start-to-goal direction
    setters: ClassVar[dict[str, str]] = {}  # parameter field -> the OMPL setter it is handed to in the child

    def __init__(self, params: Any = None) -> None:
        super().__init__(params)
        if self.bidirectional and self.params.space == "dubins":
            raise ParameterError(
                f"planner {self.name!r} connects trees or roadmap edges in both directions, which is wrong on the "
                "forward-only Dubins space; use space=reeds-shepp or se2, or ompl-rrtstar, ompl-bitstar, ompl-fmt, ompl-kpiece1"
            )

    def settings(self) -> dict[str, Any]:
        """OMPL setter name -> value, applied to the planner object in the child."""
        return {setter: getattr(self.params, field) for field, setter in self.setters.items()}

    def warm_up(self) -> None:
        """Nothing to compile: every plan starts a fresh OMPL process."""

    def _headings(self, problem: Problem) -> tuple[float, list[float]]:
        p = self.params
        (sx, sy), (gx, gy) = problem.start, problem.goal
        toward_goal = math.atan2(gy - sy, gx - sx) if (gx, gy) != (sx, sy) else 0.0
        start = p.start_heading if p.start_heading is not None else problem.start_heading
        if start is None:
            start = toward_goal
        goal = p.goal_heading if p.goal_heading is not None else problem.goal_heading
        if goal is None and self.one_goal_state:
            goal = toward_goal
        yaws = [goal] if goal is not None else [-math.pi + 2 * math.pi * k / p.goal_headings for k in range(p.goal_headings)]
        return start, yaws

    def robot(self, problem: Problem) -> tuple[float, float]:
        """(robot radius, collision-check step): the experiment's disc when it sets one, else the parameters'."""
        p = self.params
        if problem.robot_radius > 0:
            r = float(problem.robot_radius)
            return r, p.check_step if p.check_step is not None else r / 2
        return p.robot_radius, p.collision_step

    def request(self, problem: Problem, seed: int, budget: float | None, clock: str = "cpu") -> dict[str, Any]:
        """What the child needs; ``clock`` is the budget's (the child plans until it spends that many CPU seconds of
        its own, or wall seconds)."""
        p = self.params
        m = problem.map
        radius, step = self.robot(problem)
        # For the experiment's robot (refereed as a disc), checked states keep radius + step / 2, so every point of a
        # motion between two of them keeps the radius; for a point problem the disc is the parameters' own safety
        # margin, checked as it always was (every point between checks keeps radius / 2).
        checked = radius + step / 2 if problem.robot_radius > 0 else radius
        for what, pt in (("start", problem.start_point), ("goal", problem.goal_point)):
            clear = float(m.clearance(pt[None, :])[0])
            if clear < checked:
                raise ProblemError(
                    f"{what} {tuple(int(v - 0.5) for v in pt)} is only {clear:.2f} cells from an obstacle; "
                    f"the robot radius is {radius:g} (checked with {checked:g}: half a check step of margin)"
                )
        start_yaw, goal_yaws = self._headings(problem)
        return {
            "occupied": m.occupied.astype(np.uint8).tobytes(), "width": m.width, "height": m.height,
            "space": p.space, "turning_radius": p.radius, "robot_radius": checked,
            "check_step": step, "sample_step": p.sample_step,
            "start": (*problem.start_point.tolist(), start_yaw), "goal": tuple(problem.goal_point.tolist()),
            "goal_yaws": goal_yaws, "ompl_class": self.ompl_class, "settings": self.settings(),
            "counter": self.counter, "anytime": self.anytime, "max_iterations": p.max_iterations,
            "time_limit": float(budget) if budget is not None else p.time_limit, "clock": clock,
            "simplify": p.simplify, "seed": generator_seed(seed, 2**31 - 2) + 1,  # OMPL refuses seed 0
        }

    def plan(self, problem: Problem, *, seed: int = 0, budget: float | None = None) -> PlanResult:
        clock = Deadline(budget).clock  # the run's budget clock: CPU seconds of the child that plans, or wall seconds
        req = self.request(problem, seed, budget, clock)
        t0 = time.perf_counter()
        reply = run_worker(req, req["time_limit"] + max(STARTUP_GRACE, req["time_limit"]) * (CPU_SLACK if clock == "cpu" else 1))
        wall = time.perf_counter() - t0
        info = {k: reply[k] for k in ("reason", "ompl_status", "checks", "cost", "stopped_by", "cpu_s", "clock") if k in reply}
        info["wall_s"] = wall
        info["expanded"] = int(reply.get("iterations") or reply.get("checks") or 0)  # the run's work (PlanResult)
        time_s = reply.get("time_s", wall)
        path = None
        if reply["status"] == "solved":
            kinematic = self.params.space not in ("se2", "r2")
            path = Path(
                np.asarray(reply["points"], dtype=float),
                headings=np.asarray(reply["headings"]) if kinematic else None,
                min_turn_radius=self.params.radius if kinematic else None,
            )
        return PlanResult(path, reply["status"], reply.get("history") or [math.nan], int(reply.get("iterations", 0)), time_s,
                          info, np.asarray(reply.get("history_time") or [time_s], dtype=float))


def run_worker(request: dict[str, Any], timeout: float) -> dict[str, Any]:
    """Run one request in a fresh child; a hang or crash comes back as a failed reply with its reason."""
    try:
        proc = subprocess.run(
            child_command(script=WORKER), input=pickle.dumps(request, protocol=pickle.HIGHEST_PROTOCOL),
            capture_output=True, timeout=timeout, close_fds=True, env=child_env(),
        )
    except subprocess.TimeoutExpired:
        return {"status": "timeout", "reason": f"OMPL child killed after {timeout:g} s"}
    if proc.returncode == 0 and proc.stdout:
        try:
            return pickle.loads(proc.stdout)
        except Exception as exc:  # a garbled reply is a failed run, not a dead campaign
            return {"status": "error", "reason": f"unreadable reply from the OMPL child: {exc}"}
    how = signal_name(proc.returncode) if proc.returncode < 0 else f"exit status {proc.returncode}"
    tail = proc.stderr.decode("utf-8", "replace").strip().splitlines()
    return {"status": "error", "reason": f"OMPL child died ({how})" + (f": {tail[-1][:200]}" if tail else "")}


class _Tree(OmplPlanner):
    Params = TreeParams
    counter = "numIterations"
    anytime = True
    setters = {"range": "setRange", "goal_bias": "setGoalBias", "k_nearest": "setKNearest", "rewire_factor": "setRewireFactor"}


class RRTStar(_Tree):
    """OMPL RRT* (Karaman & Frazzoli 2011): asymptotically optimal, anytime; history per iteration."""

    name = "ompl-rrtstar"
    ompl_class = "RRTstar"


class InformedRRTStar(_Tree):
    """OMPL Informed RRT* (Gammell et al. 2014): RRT* sampling only where a shorter path can lie."""

    name = "ompl-informed-rrtstar"
    ompl_class = "InformedRRTstar"


class SORRTStar(_Tree):
    """OMPL SORRT* (Gammell et al. 2018): Informed RRT* with sorted, ordered sampling."""

    name = "ompl-sorrtstar"
    ompl_class = "SORRTstar"


class BITStar(OmplPlanner):
    """OMPL BIT* (Gammell et al. 2015): batch-informed trees, anytime; history per iteration."""

    name = "ompl-bitstar"
    ompl_class = "BITstar"
    Params = BitParams
    counter = "numIterations"
    anytime = True
    setters = {"samples_per_batch": "setSamplesPerBatch", "rewire_factor": "setRewireFactor", "k_nearest": "setUseKNearest"}


class PRMStar(OmplPlanner):
    """OMPL PRM* (Karaman & Frazzoli 2011): an optimal roadmap; max_iterations caps its milestones.

    PRM* samples further goal states from a second thread, which calls the Python validity checker
    while ``solve`` holds the GIL: with several goal states the 2.0.1 bindings deadlock (seen: killed
    at the time limit every time, fine with one). A free goal heading is therefore the direction
    from start to goal.
    """

    name = "ompl-prmstar"
    ompl_class = "PRMstar"
    counter = "milestoneCount"
    bidirectional = True
    one_goal_state = True


class FMTStar(OmplPlanner):
    """OMPL FMT* (Janson et al. 2015): one batch of samples, marched once; stops by itself."""

    name = "ompl-fmt"
    ompl_class = "FMT"
    Params = FmtParams
    counter = "none"  # the sample count is its cap

    def settings(self) -> dict[str, Any]:
        p = self.params
        return {"setNumSamples": p.max_iterations or p.num_samples}


class RRTConnect(OmplPlanner):
    """OMPL RRTConnect (Kuffner & LaValle 2000): two trees, first solution only; fast feasibility baseline."""

    name = "ompl-rrtconnect"
    ompl_class = "RRTConnect"
    Params = RangeParams
    bidirectional = True
    setters = {"range": "setRange"}


class KPIECE1(OmplPlanner):
    """OMPL KPIECE1 (Sucan & Kavraki 2009): projection-grid exploration, first solution only."""

    name = "ompl-kpiece1"
    ompl_class = "KPIECE1"
    Params = KpieceParams
    setters = {"range": "setRange", "goal_bias": "setGoalBias"}


PLANNERS: tuple[type[OmplPlanner], ...] = (RRTStar, InformedRRTStar, SORRTStar, BITStar, PRMStar, FMTStar, RRTConnect, KPIECE1)
