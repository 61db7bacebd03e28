"""Parameters of the OMPL planners: the car model, the state space, budgets, collision checking.

Defaults that differ from OMPL's own were measured on ``map_base_30`` (no-cut, corner to corner,
Reeds-Shepp r = 1.5, 40 seeds, 2 s): RRT* with OMPL's defaults (k-nearest rewiring, goal bias
0.05, range 0.2 x extent) found a path in 50-80 % of runs; with radius rewiring, goal bias 0.2
and range 15 in 95 %, and with range 5 in all 20 (slowest first path 1.33 s for RRT*, 1.49 s for
Informed RRT*, against 1.6-1.75 s with range 15: the rewiring radius is capped by the range, so a
short range keeps the early neighbourhoods, and their Reeds-Shepp distance computations, small;
two thirds of a solve is Reeds-Shepp distances inside nearest-neighbour queries, seen with py-spy).
A free goal heading is a set of goal states; each one costs a distance in every cost-to-go
estimate, so BIT*'s first solution came about twice as fast with 8 than with 16 (19 of 20
seeds within 2 s with 8 goal yaws and OMPL's 100 samples per batch, 18 of 20 with 16). Under the
test's load (two plans at once on two cores) BIT*'s slowest success took 1.94 s with 8 goal yaws and
1.36 s with 4, so BIT* defaults to 4 (axis-aligned arrivals); the RRT* family keeps 8.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

Space = Literal["reeds-shepp", "dubins", "se2", "r2"]


def _p(default, doc):
    return field(default=default, metadata={"doc": doc})


def ackermann_radius(wheelbase: float, max_steering_deg: float) -> float:
    """Minimum turning radius of a kinematic car (paper Fig. 2): R = L / tan(delta_max)."""
    return wheelbase / math.tan(math.radians(max_steering_deg))


@dataclass(frozen=True)
class OmplParams:
    """What every OMPL planner takes: car model, space, headings, budget and collision checking."""

    space: Space = _p("reeds-shepp", "state space: reeds-shepp (forward and reverse), dubins (forward only), se2 (no kinematics) or "
                                   "r2 (RealVectorStateSpace(2): the plane, lengths comparable with grid and any-angle paths)")
    turning_radius: float | None = _p(None, "minimum turning radius in cells; None = wheelbase / tan(max_steering)")
    wheelbase: float = _p(1.0, "Ackermann wheelbase L in cells (paper Fig. 2)")
    max_steering_deg: float = _p(33.69, "Ackermann maximum steering angle in degrees (33.69 = atan(2/3): R = 1.5 L)")
    start_heading: float | None = _p(None, "start yaw in radians (screen axes); None = the problem's, else facing the goal")
    goal_heading: float | None = _p(None, "goal yaw in radians; None = the problem's, else free (any of goal_headings)")
    goal_headings: int = _p(8, "evenly spaced goal yaws accepted when the goal heading is free (each costs a goal distance per heuristic call)")
    time_limit: float = _p(2.0, "seconds of planning (a campaign's budget overrides it)")
    max_iterations: int = _p(
        0, "iteration cap (0 = none; RRT* family and BIT*: loop iterations, PRM*: milestones, FMT*: samples, RRTConnect "
        "and KPIECE1: state validity checks); with a cap, a seed gives the same path in any process"
    )
    robot_radius: float = _p(0.1, "disc robot radius in cells (0 = point robot)")
    check_step: float | None = _p(
        None, "collision-check spacing along motions in cells; None = the robot radius (0.01 for a point), which keeps "
        "every chord between checks at least radius/2 from obstacles (an experiment's robot_radius R: R/2, checked "
        "with R + R/4 so that every point keeps R)"
    )
    sample_step: float = _p(0.05, "spacing of the returned, densely interpolated path in cells")
    simplify: bool = _p(False, "run OMPL's simplifyMax on the solution (off: judge the planner's own path)")

    def __post_init__(self) -> None:
        checks = [
            (self.wheelbase > 0, "wheelbase must be > 0"),
            (0 < self.max_steering_deg < 90, "max_steering_deg must lie in (0, 90)"),
            (self.turning_radius is None or self.turning_radius > 0, "turning_radius must be > 0"),
            (self.goal_headings >= 1, "goal_headings must be >= 1"),
            (self.time_limit > 0, "time_limit must be > 0"),
            (self.max_iterations >= 0, "max_iterations must be >= 0"),
            (self.robot_radius >= 0, "robot_radius must be >= 0"),
            (self.check_step is None or self.check_step > 0, "check_step must be > 0"),
            (self.sample_step > 0, "sample_step must be > 0"),
        ]
        for ok, msg in checks:
            if not ok:
                raise ValueError(msg)
        step = self.collision_step
        if self.robot_radius > 0 and step > self.robot_radius:
            raise ValueError(
                f"check_step {step:g} exceeds robot_radius {self.robot_radius:g}: corners could be clipped between checks"
            )

    @property
    def radius(self) -> float:
        """The turning radius actually used."""
        return self.turning_radius if self.turning_radius is not None else ackermann_radius(self.wheelbase, self.max_steering_deg)

    @property
    def collision_step(self) -> float:
        if self.check_step is not None:
            return self.check_step
        return self.robot_radius if self.robot_radius > 0 else 0.01


@dataclass(frozen=True)
class TreeParams(OmplParams):
    """RRT*-family options (OMPL setters setRange, setGoalBias, setKNearest, setRewireFactor)."""

    range: float = _p(5.0, "longest extension in cells (OMPL default: 0.2 x the space's extent)")
    goal_bias: float = _p(0.2, "probability of sampling the goal (OMPL default 0.05)")
    k_nearest: bool = _p(False, "rewire the k nearest (OMPL default) instead of all within the RRT* radius")
    rewire_factor: float = _p(1.1, "scales the rewiring radius or k (OMPL default 1.1)")


@dataclass(frozen=True)
class BitParams(OmplParams):
    """BIT* options (setSamplesPerBatch, setRewireFactor, setUseKNearest)."""

    goal_headings: int = _p(4, "evenly spaced goal yaws when the goal heading is free (BIT* estimates the cost to every "
                               "goal state for each sample and edge: 4 keep its first solution quick)")
    samples_per_batch: int = _p(100, "samples per batch (OMPL default)")
    rewire_factor: float = _p(1.1, "scales the connection radius or k (OMPL default 1.1)")
    k_nearest: bool = _p(True, "connect the k nearest (OMPL default) instead of a radius")


@dataclass(frozen=True)
class FmtParams(OmplParams):
    """FMT* options: it draws one batch of samples and stops."""

    num_samples: int = _p(1000, "samples drawn (OMPL default 1000); max_iterations, when set, overrides it")


@dataclass(frozen=True)
class RangeParams(OmplParams):
    """RRTConnect and KPIECE1 options."""

    range: float = _p(15.0, "longest extension in cells (OMPL default: 0.2 x the space's extent)")


@dataclass(frozen=True)
class KpieceParams(RangeParams):
    goal_bias: float = _p(0.05, "probability of sampling the goal (OMPL default 0.05)")
