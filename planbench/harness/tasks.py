"""Runs as self-contained tasks: (problem, planner config, smoother, seed), each with a stable key.

A task carries the map itself (packed occupancy), so a worker on another machine needs no files and
no shared state. The key hashes the map's content, the problem, the planner's name, version and fully
resolved parameters, the smoother, the seed and the budget: rerunning a spec finds its finished runs.
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import threading
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from planbench.core.gridmap import GridMap
from planbench.core.model import Problem
from planbench.errors import PlanbenchError, SpecError
from planbench.formats import format_for, read_map
from planbench.harness.spec import CampaignSpec, Experiment, MapEntry, PlannerEntry
from planbench.visibility import continuous_optimum


@dataclass(frozen=True)
class Task:
    """Everything one run needs, as plain picklable data."""

    key: str
    campaign: str
    experiment: str
    map_name: str
    problem_name: str
    shape: tuple[int, int]
    occupied: bytes
    diagonal: str
    start: tuple[int, int]
    goal: tuple[int, int]
    planner: str
    label: str
    params: dict[str, Any]
    smoother: str | None
    smoother_params: dict[str, Any]
    seed: int
    budget: float | None
    time_limit: float
    optimum: float
    planner_version: str = "1"
    start_heading: float | None = None
    goal_heading: float | None = None
    meta: dict[str, Any] = field(default_factory=dict)
    memory_limit: float | None = None
    grid_name: str = ""  # the stored map's name: the entry's own, or NAME-i for map i of a generated family
    robot_radius: float = 0.0  # the experiment's disc robot (0 = a point)
    budget_clock: str = "cpu"  # what the budget counts: CPU seconds of the run's process, or "wall" seconds
    continuous_optimum: float = math.nan  # the shortest continuous path's bound (planbench.visibility), the gap's reference

    @property
    def grid(self) -> str:
        return self.grid_name or self.map_name

    def problem(self) -> Problem:
        """Rebuild the Problem from the packed map (one GridMap per map content in each process, see ``grid_of``)."""
        grid = grid_of(self.occupied, tuple(self.shape), self.grid, self.diagonal)
        return Problem(grid, self.start, self.goal, self.start_heading, self.goal_heading, name=self.problem_name,
                       optimum=self.optimum, robot_radius=self.robot_radius)


_GRIDS: dict[tuple, GridMap] = {}
_GRIDS_LOCK = threading.Lock()
GRID_CACHE = 4  # maps kept per process: a campaign runs map by map, and a big map's fields take megabytes


def grid_of(packed: bytes, shape: tuple[int, int], name: str, diagonal: str) -> GridMap:
    """The map of a packed occupancy, kept per process by content so its move mask and distance field
    are computed once per map rather than once per run (the worker's and the parent's re-check alike)."""
    key = (packed, shape, name, diagonal)
    with _GRIDS_LOCK:  # Dask runs tasks in threads
        grid = _GRIDS.get(key)
        if grid is None:
            h, w = shape
            occ = np.unpackbits(np.frombuffer(packed, dtype=np.uint8), count=h * w).reshape(h, w).astype(bool)
            grid = GridMap(occ, name=name, diagonal=diagonal)
            while len(_GRIDS) >= GRID_CACHE:
                _GRIDS.pop(next(iter(_GRIDS)))
            _GRIDS[key] = grid
    return grid


def pack(grid: GridMap) -> bytes:
    return np.packbits(grid.occupied.reshape(-1)).tobytes()


def _resolved(cls, overrides: dict) -> dict:
    return dataclasses.asdict(cls.configure(overrides).params)


def run_key(payload: dict) -> str:
    """A stable hash of what determines a run's result."""
    return hashlib.sha256(json.dumps(payload, sort_keys=True, default=str).encode()).hexdigest()[:32]


def problems_of(entry: MapEntry, registry) -> list[tuple[GridMap, str, tuple, tuple, int]]:
    """The (map, problem name, start, goal, scenario line number or 0) of one spec map entry: its one problem, its .scen
    lines filtered by the selection, or every problem of its generated family (map i is NAME-i, its problem j NAME-i#j)."""
    if entry.family is not None:
        from planbench.generate import generate_family

        return [(gm.grid, f"{gm.grid.name}#{j}", start, goal, 0)
                for gm in generate_family(entry.family) for j, (start, goal) in enumerate(gm.problems)]
    grid = read_map(entry.path, registry.formats, diagonal=entry.corner)
    grid = GridMap(grid.occupied, name=entry.name, diagonal=grid.diagonal, resolution=grid.resolution, origin=grid.origin)
    if not entry.scen:
        return [(grid, entry.name, entry.start, entry.goal, 0)]
    lines = format_for(entry.path, registry.formats).scenarios(entry.path)
    chosen = select_lines(entry, lines)
    return [(grid, f"{entry.name}#{s.index}", s.start, s.goal, s.line) for s in chosen]


@dataclass(frozen=True)
class Skipped:
    """A scenario problem a ``skip_unreachable`` map entry dropped: the experiment's robot cannot reach its goal."""

    experiment: str
    map: str
    problem: str
    line: int
    reason: str


def select_lines(entry: MapEntry, lines: list) -> list:
    """The scenario lines a map entry's selection (buckets, lines, every, limit) picks; a selection that names what the
    file does not hold, or picks nothing, is a SpecError (a campaign of 0 runs is a mistake, not a result)."""
    where = f"map entry {entry.name!r} ({entry.path.name})"
    if not lines:
        raise SpecError(f"{where}: 'scen' needs a scenario file (Moving AI .scen); this file holds no problems, "
                        "use 'file' with start and goal")
    have = sorted({s.bucket for s in lines})
    missing = [b for b in entry.buckets or () if b not in have]
    if missing:
        raise SpecError(f"{where}: no line is in bucket {missing[0]}; the file's buckets are {have[0]}..{have[-1]}")
    bad = [i for i in entry.lines or () if not 0 <= i < len(lines)]
    if bad:
        raise SpecError(f"{where}: line {bad[0]} does not exist; lines are numbered 0..{len(lines) - 1}")
    chosen = [s for s in lines if entry.buckets is None or s.bucket in entry.buckets]
    if entry.lines is not None:
        wanted = set(entry.lines)
        chosen = [s for s in chosen if s.index in wanted]
    chosen = chosen[:: entry.every]
    if entry.limit is not None:
        chosen = chosen[: entry.limit]
    if not chosen:
        raise SpecError(f"{where}: the selection (buckets, lines, every, limit) picks no problem; widen it")
    return chosen


def start_heading_of(entry: MapEntry, ex: Experiment, start: tuple, goal: tuple) -> float | None:
    """The experiment's one start pose for a problem: the map entry's heading, else the experiment's, else (in a
    kinematic experiment, one with a ``turning_radius``) facing the goal, what OMPL and hybrid A* assume without one.
    Every path that claims headings, a smoother's included, must start at it (the referee checks). A geometric
    experiment without a heading leaves the start pose free (None)."""
    given = entry.start_heading if entry.start_heading is not None else ex.start_heading
    if given is not None:
        return float(given)
    if ex.turning_radius is None:
        return None
    return math.atan2(goal[1] - start[1], goal[0] - start[0]) if tuple(goal) != tuple(start) else 0.0


def expand(spec: CampaignSpec, registry, optimum_of, skipped: list[Skipped] | None = None) -> list[Task]:
    """All tasks of a campaign, in a stable order (map, problem, planner, seed).

    ``optimum_of(problem)`` gives the exact optimum recorded with each run (the oracle's job), and beside it each
    run records the problem's continuous optimum (planbench.visibility, pruned by the grid optimum). A problem the
    robot cannot reach is refused, naming its scenario line, unless its entry says ``skip_unreachable``: then it is
    left out and appended to ``skipped``.
    """
    tasks: list[Task] = []
    optima: dict[tuple, float] = {}
    continuous: dict[tuple, float] = {}
    stored: dict[str, tuple[str, str, str]] = {}  # stored map name -> (content hash, experiment, entry)
    for ex in spec.experiments:
        held: dict[tuple, str] = {}  # problem -> the problem name that holds it first in this experiment
        for entry in ex.maps:
            try:
                held_problems = problems_of(entry, registry)
            except SpecError as exc:  # a family that cannot be drawn: say which spec and experiment asked for it
                raise SpecError(f"{spec.path}: experiment {ex.name!r}: {exc}") from None
            packs: dict[int, tuple[GridMap, bytes, str]] = {}  # the grid is kept too, so its id stays its own
            for grid, pname, start, goal, lineno in held_problems:
                at = f" (scenario line {lineno}, problem {pname})" if lineno else ""
                try:
                    problem = Problem(grid, start, goal, start_heading_of(entry, ex, start, goal), entry.goal_heading,
                                      name=pname, robot_radius=ex.robot_radius)
                except PlanbenchError as exc:
                    raise SpecError(f"{spec.path}: experiment {ex.name!r}, map {entry.name!r}{at}: {exc}") from None
                if id(grid) not in packs:  # an entry's problems share their map object: pack and hash it once
                    packed = pack(grid)
                    packs[id(grid)] = (grid, packed, hashlib.sha256(packed + str(grid.occupied.shape).encode()).hexdigest()[:16])
                _, packed, map_hash = packs[id(grid)]
                first = stored.setdefault(grid.name, (map_hash, ex.name, entry.name))
                if first[0] != map_hash:
                    raise SpecError(f"{spec.path}: map name {grid.name!r} names two different maps (experiment {first[1]!r} "
                                    f"entry {first[2]!r}, experiment {ex.name!r} entry {entry.name!r}); the store keeps maps "
                                    "by name, so rename one of the entries")
                identity = (map_hash, grid.diagonal, problem.start, problem.goal, entry.start_heading, entry.goal_heading)
                if identity in held:  # one run key for both: the second would never run and its entry's rows be empty
                    raise SpecError(f"{spec.path}: experiment {ex.name!r}: {pname} and {held[identity]} are the same problem "
                                    f"(same map, corner rule, start {problem.start} and goal {problem.goal}); list each "
                                    "problem once per experiment (another seed or selection for a family or .scen)")
                held[identity] = pname
                where = (map_hash, grid.diagonal, problem.start, problem.goal, ex.robot_radius)
                if where not in optima:
                    optima[where] = float(optimum_of(problem))
                if not math.isfinite(optima[where]):
                    robot = f" for a robot of radius {ex.robot_radius:g}" if ex.robot_radius > 0 else ""
                    why = (f"goal {problem.goal} is unreachable from start {problem.start}{robot} under the {grid.diagonal} "
                           "corner rule")
                    if entry.skip_unreachable and lineno:
                        if skipped is not None:
                            skipped.append(Skipped(ex.name, entry.name, pname, lineno, why))
                        continue
                    fix = ("; pick other cells, the other corner rule or a smaller robot_radius" if not lineno else
                           "; set skip_unreachable = true on the map entry to leave such problems out, or narrow the "
                           "selection (lines, buckets)")
                    raise SpecError(f"{spec.path}: experiment {ex.name!r}, map {entry.name!r}{at}: {why}{fix}")
                if where not in continuous:
                    continuous[where] = continuous_optimum(problem, optima[where])
                for pe in ex.planners:
                    tasks.extend(_planner_tasks(spec, ex, registry, pe, entry, grid, pname, problem, optima[where],
                                                packed, map_hash, continuous[where]))
    return tasks


def _planner_tasks(spec: CampaignSpec, ex: Experiment, registry, pe: PlannerEntry, entry: MapEntry, grid, pname, problem,
                   best, packed, map_hash, shortest: float = math.nan):
    entry_name = entry.name
    cls = registry.planner(pe.name)
    planner = cls.configure(pe.params)
    smoother = pe.smoother if pe.smoother is not None else planner.default_smoother()
    if smoother == "none":
        smoother = None
    sm_params = _resolved(registry.smoother(smoother), pe.smoother_params) if smoother else {}
    sm_version = registry.smoother(smoother).version if smoother else None
    params = dataclasses.asdict(planner.params)
    # The start pose as resolved (a kinematic experiment's facing-the-goal default included: its paths are held to
    # it); a geometric experiment without one keeps None, so its keys are the ones it always had. A robot joins
    # the key only when there is one, for the same reason.
    for i in range(pe.runs or ex.runs):
        seed = ex.seed + i
        payload = {
            "map": map_hash, "diagonal": grid.diagonal, "start": problem.start, "goal": problem.goal,
            "headings": [problem.start_heading, problem.goal_heading], "planner": pe.name, "version": cls.version,
            "params": params, "smoother": [smoother, sm_version, sm_params], "seed": seed, "budget": ex.budget,
        }
        if ex.robot_radius > 0:
            payload["robot_radius"] = ex.robot_radius
        if ex.budget is not None and ex.budget_clock != "wall":  # a wall-clock budget keeps the keys it always had
            payload["budget_clock"] = ex.budget_clock
        yield Task(
            key=run_key(payload), campaign=spec.name, experiment=ex.name, map_name=entry_name, problem_name=pname,
            shape=grid.occupied.shape, occupied=packed, diagonal=grid.diagonal, start=problem.start, goal=problem.goal,
            planner=pe.name, label=pe.label, params=dict(pe.params), smoother=smoother, smoother_params=dict(pe.smoother_params),
            seed=seed, budget=ex.budget, time_limit=spec.time_limit, optimum=best if math.isfinite(best) else math.inf,
            planner_version=cls.version, start_heading=problem.start_heading, goal_heading=problem.goal_heading,
            memory_limit=spec.memory_limit, grid_name=grid.name, robot_radius=ex.robot_radius, budget_clock=ex.budget_clock,
            continuous_optimum=shortest,
        )
