"""ACO planners: basic ACO (Alg. 1), the ablation variants ACO1-ACO4 (Table 2) and NMS-EACO (Alg. 5).

All are configurations of the one engine: they differ only in their parameter defaults.
"""
from __future__ import annotations

import time

from planbench import Deadline
from planbench.core.interfaces import Planner
from planbench.core.model import Path, PlanResult, Problem
from planbench_aco import colony
from planbench_aco.params import AcoParams, with_defaults
from planbench_aco.readings import ALL as READINGS


class EnginePlanner(Planner):
    """Shared plumbing: run one seeded colony with this planner's parameters."""

    Params = AcoParams
    version = "1"
    readings = READINGS  # the paper's readings; each applies where its parameter and switch are (Reading.applies)

    def prepare(self, grid) -> None:
        """The move mask the ants walk, built once per map outside the runs' clocks."""
        grid.move_mask

    def setup(self, problem: Problem) -> colony.EngineSetup:
        """Compile this planner's parameters into engine inputs for ``problem``."""
        return colony.aco_setup(problem, self.params)

    def plan(self, problem: Problem, *, seed: int = 0, budget: float | None = None) -> PlanResult:
        if problem.start == problem.goal:  # nothing to search: the one-cell path (the engine divides by distances)
            return PlanResult(Path.from_cells([problem.start]), "solved", [0.0], 0, 0.0, {"ant_steps": 0, "deadlocks": 0})
        t0, deadline = time.perf_counter(), Deadline(budget)  # the budget counts from the call, on the run's clock
        return colony.run(problem, self.setup(problem), seed, deadline, t0)

    def default_smoother(self) -> str | None:
        return "bezier" if getattr(self.params, "bezier", False) else None


class Aco(EnginePlanner):
    """Basic Ant System on the grid (Alg. 1; Eqs. 1-4), Dorigo et al. 1996."""

    name = "aco"


class Aco1(EnginePlanner):
    """ACO1 (Table 2): basic ACO plus the A*-guided heuristic (Eqs. 5-6)."""

    name = "aco1"
    Params = with_defaults(AcoParams, "Aco1Params", "ACO + A*-guided heuristic.", astar_heuristic=True)


class Aco2(EnginePlanner):
    """ACO2 (Table 2): basic ACO plus the adaptive enhanced elite pheromone update (Eqs. 7-10)."""

    name = "aco2"
    Params = with_defaults(AcoParams, "Aco2Params", "ACO + enhanced update.", enhanced_update=True)


class Aco3(EnginePlanner):
    """ACO3 (Table 2): basic ACO plus the nonholonomic transition factor (Eqs. 11-12)."""

    name = "aco3"
    Params = with_defaults(AcoParams, "Aco3Params", "ACO + nonholonomic factor.", nonholonomic=True)


class Aco4(EnginePlanner):
    """ACO4 (Table 2): basic ACO plus the smoothing factor (Eqs. 13-14)."""

    name = "aco4"
    Params = with_defaults(AcoParams, "Aco4Params", "ACO + smoothing factor.", smoothing_factor=True)


class NmsEaco(EnginePlanner):
    """NMS-EACO (Alg. 5): all five strategies, Eqs. 5-15; the best path is Bezier-smoothed (Eq. 15)."""

    name = "nms-eaco"
    Params = with_defaults(
        AcoParams,
        "NmsEacoParams",
        "NMS-EACO: every strategy on.",
        astar_heuristic=True,
        enhanced_update=True,
        nonholonomic=True,
        smoothing_factor=True,
        bezier=True,
    )


PLANNERS = (Aco, Aco1, Aco2, Aco3, Aco4, NmsEaco)
