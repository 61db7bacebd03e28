"""Problems, paths and plan results: the plain data passed between planners, referee and harness."""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from planbench.core.gridmap import GridMap
from planbench.errors import ProblemError

Status = Literal["solved", "failed", "timeout", "error"]
STATUSES: tuple[str, ...] = ("solved", "failed", "timeout", "error")
MAX_HEADING = 1e4  # radians; a larger heading has lost its angle to rounding (1e16 rad is 2 rad from its neighbours)


def usable_heading(value: float, what: str = "heading") -> float:
    """A heading within +-MAX_HEADING radians, wrapped to [-pi, pi] (kept as given within one turn), so the planner
    and the referee see the same angle; anything else is a ProblemError."""
    v = float(value)
    if not (math.isfinite(v) and abs(v) <= MAX_HEADING):
        raise ProblemError(f"{what} = {value!r} is not a usable angle; headings are radians within +-{MAX_HEADING:g} "
                           "(e.g. between -3.1416 and 3.1416)")
    return math.remainder(v, 2 * math.pi) if abs(v) > math.pi else v


@dataclass(frozen=True, eq=False)
class Problem:
    """A start and goal cell on a map, with optional headings (radians, screen axes: y down)."""

    map: GridMap
    start: tuple[int, int]
    goal: tuple[int, int]
    start_heading: float | None = None
    goal_heading: float | None = None
    name: str = ""
    optimum: float | None = None  # a known optimal length (e.g. from a .scen line), if any
    robot_radius: float = 0.0  # a disc robot of this radius (cells): every path must keep this clearance; 0 = a point

    def __post_init__(self) -> None:
        object.__setattr__(self, "start", (int(self.start[0]), int(self.start[1])))
        object.__setattr__(self, "goal", (int(self.goal[0]), int(self.goal[1])))
        self.map.require_free(self.start, "start")
        self.map.require_free(self.goal, "goal")
        for key in ("start_heading", "goal_heading"):
            if getattr(self, key) is not None:
                object.__setattr__(self, key, usable_heading(getattr(self, key), key))
        if not (math.isfinite(self.robot_radius) and self.robot_radius >= 0):
            raise ProblemError(f"robot_radius must be a finite number >= 0, got {self.robot_radius!r}")
        widest = min(self.map.width, self.map.height) / 2  # no point of the map is farther from its edge
        if self.robot_radius > widest:
            raise ProblemError(f"a robot of radius {self.robot_radius:g} cannot fit on the {self.map.width}x{self.map.height} "
                               f"map {self.map.name!r}: no point is more than {widest:g} cells from its edge")

    @property
    def free_map(self) -> GridMap:
        """The map this problem's robot plans on: free space shrunk by ``robot_radius`` under the map's corner rule
        (``GridMap.inflated``, computed once per map and radius); the map itself for a point robot. The harness
        hands this grid to ``Planner.prepare``, so a grid planner searches ``free_map`` and never inflates on the clock."""
        return self.map.inflated(self.robot_radius)

    @property
    def start_point(self) -> np.ndarray:
        return np.array([self.start[0] + 0.5, self.start[1] + 0.5])

    @property
    def goal_point(self) -> np.ndarray:
        return np.array([self.goal[0] + 0.5, self.goal[1] + 0.5])

    @property
    def label(self) -> str:
        return self.name or f"{self.map.name}:{self.start[0]},{self.start[1]}->{self.goal[0]},{self.goal[1]}"


@dataclass(frozen=True, eq=False)
class Path:
    """Waypoints [N, 2] in map coordinates (a cell centre is x + 0.5, y + 0.5).

    ``cells`` is set for grid paths (each step must be a legal 8-connected move); ``headings``
    and ``min_turn_radius`` are claims a kinematic planner makes and the referee checks.
    """

    points: np.ndarray
    cells: np.ndarray | None = None
    headings: np.ndarray | None = None
    min_turn_radius: float | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "points", np.asarray(self.points, dtype=np.float64).reshape(-1, 2))
        if self.cells is not None:
            object.__setattr__(self, "cells", np.asarray(self.cells, dtype=np.int64).reshape(-1, 2))
        if self.headings is not None:
            object.__setattr__(self, "headings", np.asarray(self.headings, dtype=np.float64).reshape(-1))

    @classmethod
    def from_cells(cls, cells) -> "Path":
        """A grid path through the centres of the given (x, y) cells."""
        c = np.asarray(cells, dtype=np.int64).reshape(-1, 2)
        return cls(points=c.astype(np.float64) + 0.5, cells=c)

    @property
    def length(self) -> float:
        if len(self.points) < 2:
            return 0.0
        return float(np.sqrt((np.diff(self.points, axis=0) ** 2).sum(axis=1)).sum())

    def __len__(self) -> int:
        return len(self.points)

    def as_cell_coords(self) -> list[list[float]]:
        """Waypoints in cell coordinates (a cell centre is the integer pair x, y), as the CLI prints."""
        if self.cells is not None:
            return self.cells.tolist()
        return (self.points - 0.5).round(9).tolist()


@dataclass
class PlanResult:
    """What a planner returns. The harness, not the planner, computes the report's metrics.

    ``info["expanded"]`` is the planner's work as one whole number, stored as the run's ``expanded``: node
    expansions of a search (A*, Theta*, hybrid A*), ant steps of ACO, OMPL's iterations (or graph states)."""

    path: Path | None
    status: Status
    history: np.ndarray = field(default_factory=lambda: np.zeros(0))
    iterations: int = 0
    time_s: float = 0.0
    info: dict[str, Any] = field(default_factory=dict)
    history_time: np.ndarray | None = None  # seconds at each history sample, for anytime planners

    def __post_init__(self) -> None:
        self.history = np.asarray(self.history, dtype=np.float64).reshape(-1)
        if self.status not in STATUSES:
            raise ValueError(f"status {self.status!r} is not one of {STATUSES}")

    @property
    def solved(self) -> bool:
        return self.status == "solved" and self.path is not None


def heading_between(p, q) -> float:
    """Heading of the move p -> q in radians, in [-pi, pi)."""
    a = math.atan2(q[1] - p[1], q[0] - p[0])
    return a - 2 * math.pi if a >= math.pi else a
