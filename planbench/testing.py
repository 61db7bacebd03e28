"""Conformance checks for planner plugins, in the spirit of scikit-learn's ``check_estimator``.

``check_planner(MyPlanner)`` plans a handful of small problems and checks what the harness relies
on: every returned path passes the referee, ``prepare(grid)`` for several maps before planning (as the harness
calls it) changes no path, the same seed gives the same path, unknown and
ill-typed parameters are refused, an unreachable goal gives ``failed`` (not an exception), and
``budget`` is honoured. It poses the whole task an experiment poses: disc robots where the point path and the disc
path differ (a planner must plan on ``problem.free_map``), start and goal headings for planners that claim headings,
and budgets judged in CPU seconds. It raises PlannerCheckError (an AssertionError, so a pytest test that calls
it fails with the reasons) or returns a CheckReport of what passed::

    from planbench.testing import check_planner
    def test_my_planner():
        check_planner(MyPlanner)

Each check is also a test of its own, for pytest's parametrize (one failing check, one red line)::

    @pytest.mark.parametrize("name, check", planner_checks(MyPlanner))
    def test_conformance(name, check):
        check([])

Planners whose runs are bounded by time rather than by a count (OMPL's) need a count for the
same-seed check: pass ``params={"max_iterations": 500}``, as sklearn's checks shrink ``n_iter``.
"""
from __future__ import annotations

import dataclasses
import math
import random
import time
import typing
from dataclasses import dataclass, field
from typing import Any, Callable, Literal, get_args, get_origin

import numpy as np

from planbench.core.gridmap import GridMap
from planbench.core.interfaces import Planner
from planbench.core.model import STATUSES, PlanResult, Problem
from planbench.errors import ParameterError, PlannerCheckError, PluginError
from planbench.referee import check_path

__all__ = ["CheckReport", "check_planner", "check_problems", "check_smoother", "disc_problems", "field_problem",
           "heading_problem", "planner_checks", "smoother_checks", "unreachable_problem"]

# '#' = obstacle. Small enough that every built-in planner plans them in milliseconds to a second.
_WALL = """\
............
............
.....#......
.....#......
.....#......
.....#......
............
............
.....#......
.....#......
"""
_MAZE = """\
..........#.
.########.#.
.#......#.#.
.#.####.#.#.
.#.#..#.#...
.#.#..#.###.
.#.#........
.#.######.#.
.#........#.
.##########.
............
............
"""
_WALLED_GOAL = """\
..........
..........
..........
..........
..........
.....###..
.....#.#..
.....###..
..........
..........
"""


def _grid(text: str, name: str, diagonal: str) -> GridMap:
    rows = [r for r in text.splitlines() if r]
    occ = np.array([[c == "#" for c in r] for r in rows], dtype=bool)
    return GridMap(occ, name=name, diagonal=diagonal)


def check_problems() -> list[Problem]:
    """The solvable problems every planner is run on: an open room, a wall with two gaps, a small maze."""
    open_room = GridMap(np.zeros((8, 8), dtype=bool), name="check-open", diagonal="no-cut")
    wall = _grid(_WALL, "check-wall", "no-cut")
    maze = _grid(_MAZE, "check-maze", "cut")
    return [
        Problem(open_room, (0, 0), (7, 7), name="check-open"),
        Problem(wall, (1, 4), (10, 4), name="check-wall"),
        Problem(maze, (0, 0), (4, 4), name="check-maze"),
    ]


# The field: one obstacle beside the straight line, so a point goes straight (9) and a disc of radius 0.7
# must step round it (7 + 2 * sqrt(2) = 9.83 on the 8-connected grid).
FIELD_RADIUS = 0.7
# Cut rule, a diagonal wall whose gaps are corner points: a point slips through (4.24), a disc of 0.3 goes round (8.83).
WALL_RADIUS = 0.3


def field_problem(robot_radius: float = FIELD_RADIUS) -> Problem:
    """The 12x9 field with one obstacle at (5,3), start (1,4), goal (10,4), for a disc robot."""
    occ = np.zeros((9, 12), dtype=bool)
    occ[3, 5] = True
    return Problem(GridMap(occ, name="check-field", diagonal="no-cut"), (1, 4), (10, 4), name="check-field",
                   robot_radius=robot_radius)


def disc_problems() -> list[Problem]:
    """Problems whose disc-robot optimum differs from the point's: a planner ignoring the radius is refereed invalid."""
    occ = np.zeros((8, 8), dtype=bool)
    occ[7 - np.arange(6), np.arange(6)] = True  # (x, 7 - x) for x = 0..5: the gap is at the top right
    wall = GridMap(occ, name="check-diagonal-wall", diagonal="cut")
    return [field_problem(), Problem(wall, (2, 2), (5, 5), name="check-diagonal-wall", robot_radius=WALL_RADIUS)]


def heading_problem() -> Problem:
    """An open room whose start pose faces east and whose goal pose faces south (y down), not each other."""
    return Problem(GridMap(np.zeros((8, 8), dtype=bool), name="check-headings"), (1, 1), (6, 6),
                   start_heading=0.0, goal_heading=math.pi / 2, name="check-headings")


def unreachable_problem() -> Problem:
    """A goal cell walled in on every side (8-connected moves cannot reach it under either corner rule)."""
    return Problem(_grid(_WALLED_GOAL, "check-walled-goal", "no-cut"), (0, 0), (6, 6), name="check-unreachable")


@dataclass
class CheckReport:
    """What check_planner found: the checks that passed, and a reason for each that did not."""

    planner: str
    passed: list[str] = field(default_factory=list)
    failures: dict[str, str] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    kind: str = "planner"  # or "smoother" (check_smoother)

    def __bool__(self) -> bool:
        return not self.failures

    def summary(self) -> str:
        lines = [f"{self.kind} {self.planner!r}: {len(self.passed)} checks passed, {len(self.failures)} failed"]
        lines += [f"  FAILED {name}: {why}" for name, why in self.failures.items()]
        lines += [f"  note: {n}" for n in self.notes]
        return "\n".join(lines)


class _Failed(PlannerCheckError):
    """One check's failure reason: collected into the report, or raised as is by a check run alone (planner_checks)."""


def _plan(planner: Planner, problem: Problem, seed: int, budget: float | None, declines: tuple = ()) -> PlanResult:
    """One plan call; an exception (other than one of ``declines``) or a non-PlanResult becomes a check failure
    naming the problem."""
    try:
        res = planner.plan(problem, seed=seed, budget=budget)
    except declines:
        raise
    except Exception as exc:  # the point of the check: say which problem made the planner raise
        raise _Failed(f"plan() raised {type(exc).__name__}: {exc} on {problem.label} (seed {seed})") from None
    if not isinstance(res, PlanResult):
        raise _Failed(f"plan() returned {type(res).__name__}, not a PlanResult, on {problem.label}")
    if res.status not in STATUSES:
        raise _Failed(f"status {res.status!r} on {problem.label} is not one of {STATUSES}")
    return res


WALL_FACTOR = 10.0  # a plan may take this many times its budget plus slack of wall clock (a loaded machine) before failing


def cpu_seconds() -> float:
    """CPU seconds of this process and its finished children (a planner's own child processes count to its budget)."""
    import resource

    me, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime


def _bad_value(tp: Any) -> Any | None:
    """A value the parameter's declared type must refuse, or None when no value is clearly wrong (str, Any)."""
    origin = get_origin(tp)
    if origin is Literal:
        return "__not-one-of-the-choices__"
    if origin in (typing.Union, getattr(__import__("types"), "UnionType", None)):
        args = [a for a in get_args(tp) if a is not type(None)]
        if all(a in (int, float, bool) for a in args):
            return "not-a-number"
        return None
    if tp in (int, float):
        return "not-a-number"
    if tp is bool:
        return "maybe"
    return None


def _same_path(a: PlanResult, b: PlanResult) -> bool:
    if (a.path is None) != (b.path is None):
        return False
    if a.path is None:
        return a.status == b.status
    return a.path.points.shape == b.path.points.shape and bool(np.array_equal(a.path.points, b.path.points))


def planner_checks(planner_cls: type, *, params: dict[str, Any] | None = None, budget: float = 1.0,
                   budget_slack: float = 5.0, seed: int = 7) -> list[tuple[str, Callable[[list[str]], None]]]:
    """The individual checks as (name, function(notes)) pairs, e.g. for ``pytest.mark.parametrize``."""
    params = dict(params or {})

    def configure() -> Planner:
        try:
            return planner_cls.configure(params)
        except ParameterError as exc:
            raise _Failed(f"configure({params}) refused the check's own parameters: {exc}") from None

    def interface(notes: list[str]) -> None:
        check_class(planner_cls, Planner)
        try:
            configure().warm_up()
        except _Failed:
            raise
        except Exception as exc:
            raise _Failed(f"warm_up() raised {type(exc).__name__}: {exc}") from None

    def unknown_parameter(notes: list[str]) -> None:
        refuses_unknown_parameter(planner_cls)

    def ill_typed_parameters(notes: list[str]) -> None:
        hints = typing.get_type_hints(planner_cls.Params)
        tried = 0
        for f in dataclasses.fields(planner_cls.Params):
            bad = _bad_value(hints.get(f.name))
            if bad is None:
                continue
            tried += 1
            try:
                planner_cls.configure({f.name: bad})
            except ParameterError:
                continue
            except Exception as exc:
                raise _Failed(f"parameter {f.name!r} = {bad!r} raised {type(exc).__name__} instead of ParameterError") from None
            raise _Failed(f"parameter {f.name!r} ({hints.get(f.name)}) accepted the ill-typed value {bad!r}")
        if not tried:
            notes.append("no typed parameter to feed a wrong value (no parameters, or only str ones)")

    def paths_pass_referee(notes: list[str]) -> None:
        planner = configure()
        solved = []
        for prob in check_problems():
            res = _plan(planner, prob, seed, budget)
            if res.status == "solved" and res.path is None:
                raise _Failed(f"status 'solved' without a path on {prob.label}")
            if res.path is not None:
                verdict = check_path(res.path, prob)
                if not verdict.valid:
                    raise _Failed(f"the referee rejected the path on {prob.label} (seed {seed}): {verdict.reason}")
            if res.status == "solved":
                solved.append(prob.name)
            else:
                notes.append(f"{prob.label}: status {res.status} ({res.info.get('reason', 'no reason given')})")
        if "check-open" not in solved:
            raise _Failed("no path on the open 8x8 room (check-open): a planner must solve the trivial problem")

    def prepare_as_the_harness(notes: list[str]) -> None:
        # The harness calls prepare(grid) once per map before that map's runs start their clock, and one planner
        # object may be prepared for several maps first: each plan must then give the path an unprepared plan gives.
        probs = check_problems()
        prepared, plain = configure(), configure()
        for prob in probs:
            try:
                prepared.prepare(prob.map)
            except Exception as exc:
                raise _Failed(f"prepare(grid) raised {type(exc).__name__}: {exc} on {prob.map.name}") from None
        for prob in probs:
            a, b = _plan(prepared, prob, seed, budget), _plan(plain, prob, seed, budget)
            if not _same_path(b, _plan(configure(), prob, seed, budget)):
                notes.append(f"prepare: {prob.label} gives different paths for one seed, so prepare() is checked for "
                             "raising only there (same-seed-same-path says more)")
                continue
            if not _same_path(a, b):
                raise _Failed(f"after prepare() the path on {prob.label} (seed {seed}) differs from an unprepared plan's: "
                              "keep what prepare builds keyed by the map it was given (maps are prepared before planning)")

    def same_seed_same_path(notes: list[str]) -> None:
        prob = check_problems()[1]
        planner = configure()
        runs = []
        for i, p in enumerate((planner, planner, configure())):
            # Reseed the global generators differently before each call: a planner drawing from them
            # (instead of from its seed) gives different paths here.
            random.seed(1000 + i)
            np.random.seed(1000 + i)
            runs.append(_plan(p, prob, seed, budget))
        for i, label in ((1, "the same planner object"), (2, "a fresh planner object")):
            if not _same_path(runs[0], runs[i]):
                raise _Failed(f"seed {seed} gave two different paths on {prob.label} ({label}): a planner must draw every "
                              "random number from a generator seeded by `seed` (e.g. numpy.random.default_rng(seed))")

    def unreachable_goal(notes: list[str]) -> None:
        prob = unreachable_problem()
        res = _plan(configure(), prob, seed, budget)
        if res.status not in ("failed", "timeout"):
            raise _Failed(f"status {res.status!r} on an unreachable goal ({prob.label}); expected 'failed'")
        if res.status == "timeout":
            notes.append("unreachable goal gave 'timeout' (accepted; 'failed' says more when the planner knows)")

    def budget_honoured(notes: list[str]) -> None:
        # Budgets are CPU seconds: judged by the CPU the plan spent (this process and its waited-for children) or the
        # planner's own `cpu_s`, whichever is larger; a wall clock far beyond it (a sleep, a wait) fails too.
        planner = configure()
        small = min(budget, 0.5)
        for prob in (check_problems()[2], unreachable_problem()):
            cpu0, t0 = cpu_seconds(), time.perf_counter()
            res = _plan(planner, prob, seed, small)
            took, wall = cpu_seconds() - cpu0, time.perf_counter() - t0
            claimed = res.info.get("cpu_s")
            if isinstance(claimed, (int, float)) and not isinstance(claimed, bool) and claimed > took:
                took = float(claimed)
            if took > small + budget_slack:
                raise _Failed(f"plan(budget={small:g}) spent {took:.1f} CPU s on {prob.label}, more than the budget plus "
                              f"{budget_slack:g} s of slack: the budget is CPU seconds; check planbench.Deadline(budget).expired() "
                              "between iterations and stop when it is spent")
            if wall > WALL_FACTOR * (small + budget_slack):
                raise _Failed(f"plan(budget={small:g}) took {wall:.1f} s of wall clock on {prob.label} (more than "
                              f"{WALL_FACTOR:g}x the budget plus slack): do not sleep or wait past the budget")

    def robot_radius_kept(notes: list[str]) -> None:
        planner = configure()
        solved = 0
        for prob in disc_problems():
            try:
                res = _plan(planner, prob, seed, budget, declines=(PluginError,))
            except PluginError as exc:  # a planner may decline a robot it cannot check, saying why
                notes.append(f"{prob.label} (robot radius {prob.robot_radius:g}) declined: {exc}")
                continue
            if res.path is not None:
                verdict = check_path(res.path, prob)
                if not verdict.valid:
                    raise _Failed(f"the referee rejected the path on {prob.label} for a robot of radius "
                                  f"{prob.robot_radius:g}: {verdict.reason}. Plan on problem.free_map (the map shrunk by "
                                  "problem.robot_radius, the grid prepare(grid) is given), not on the bare problem.map")
            if res.status == "solved" and res.path is not None:
                solved += 1
            else:
                notes.append(f"{prob.label} (robot radius {prob.robot_radius:g}): status {res.status} "
                             f"({res.info.get('reason', 'no reason given')})")
        if not solved:
            raise _Failed("no disc-robot problem solved (check-field at radius 0.7, check-diagonal-wall at 0.3, both "
                          "solvable): search problem.free_map, whose cells and moves keep the robot's radius")

    def headings_kept(notes: list[str]) -> None:
        # Only planners that claim headings are held to a pose; a geometric planner's path has none to check.
        planner = configure()
        free = Problem(GridMap(np.zeros((8, 8), dtype=bool), name="check-headings"), (1, 1), (6, 6), name="check-headings")
        probe = _plan(planner, free, seed, budget)
        if probe.path is None or probe.path.headings is None:
            notes.append("no headings claimed (a geometric planner): start and goal headings not checked")
            return
        prob = heading_problem()
        res = _plan(planner, prob, seed, budget)
        if res.path is None:
            raise _Failed(f"no path on {prob.label} (start heading 0, goal heading pi/2 in an open room): a kinematic "
                          f"planner must plan from problem.start_heading to problem.goal_heading "
                          f"({res.status}: {res.info.get('reason', 'no reason given')})")
        if res.path.headings is None:
            raise _Failed(f"the path on {prob.label} claims no headings although the planner claims them without a pose: "
                          "return the headings from problem.start_heading to problem.goal_heading")
        verdict = check_path(res.path, prob)
        if not verdict.valid:
            raise _Failed(f"the referee rejected the path on {prob.label}: {verdict.reason}. Start at "
                          "problem.start_heading and end at problem.goal_heading when they are set")

    return [
        ("interface", interface),
        ("unknown-parameter-refused", unknown_parameter),
        ("ill-typed-parameters-refused", ill_typed_parameters),
        ("paths-pass-referee", paths_pass_referee),
        ("prepare-as-the-harness", prepare_as_the_harness),
        ("same-seed-same-path", same_seed_same_path),
        ("unreachable-goal-fails", unreachable_goal),
        ("budget-honoured", budget_honoured),
        ("robot-radius-kept", robot_radius_kept),
        ("headings-kept", headings_kept),
    ]


def check_planner(planner_cls: type, *, params: dict[str, Any] | None = None, budget: float = 1.0,
                  budget_slack: float = 5.0, seed: int = 7, raise_on_failure: bool = True) -> CheckReport:
    """Run every check on ``planner_cls`` (configured with ``params``); raise PlannerCheckError listing the failures.

    ``budget`` is handed to every plan call (CPU seconds); a plan with a budget may overrun it by at most
    ``budget_slack`` CPU seconds (start-up of a child process, one last iteration), and by at most ``WALL_FACTOR``
    times budget plus slack of wall clock. A radius the planner cannot handle may be declined with a PluginError
    (noted), but at least one disc-robot problem must be solved with a path the referee accepts.
    """
    checks = planner_checks(planner_cls, params=params, budget=budget, budget_slack=budget_slack, seed=seed)
    return run_checks(CheckReport(getattr(planner_cls, "name", repr(planner_cls))), checks, raise_on_failure)


def run_checks(report: CheckReport, checks: list[tuple[str, Callable[[list[str]], None]]],
               raise_on_failure: bool) -> CheckReport:
    """Run each check into ``report`` (a failure does not stop the others, except the interface's); raise
    PlannerCheckError listing the failures when asked."""
    for name, check in checks:
        try:
            check(report.notes)
        except Exception as exc:  # _Failed carries its reason; anything else is a surprise worth naming
            report.failures[name] = str(exc) if isinstance(exc, _Failed) else f"{type(exc).__name__}: {exc}"
            if name == "interface":  # nothing else can run on a class that is not a plugin of its kind
                break
        else:
            report.passed.append(name)
    if report.failures and raise_on_failure:
        raise PlannerCheckError(report.summary())
    return report


def check_class(cls: Any, base: type) -> None:
    """What the registry needs of a planner or smoother class: a subclass of ``base`` with a name, a frozen
    ``Params`` dataclass, configurable with every default."""
    if not (isinstance(cls, type) and issubclass(cls, base)):
        raise _Failed(f"{cls!r} is not a subclass of planbench.{base.__name__}")
    name = getattr(cls, "name", None)
    if not isinstance(name, str) or not name:
        raise _Failed("the class has no `name` (a non-empty string the registry lists it by)")
    p = cls.Params
    if not dataclasses.is_dataclass(p) or not p.__dataclass_params__.frozen:
        raise _Failed("`Params` must be a frozen dataclass (@dataclass(frozen=True)) whose defaults are the source's")
    try:
        cls.configure({})
    except Exception as exc:
        raise _Failed(f"configure({{}}) with every default raised {type(exc).__name__}: {exc}") from None


def refuses_unknown_parameter(cls: Any) -> None:
    """``configure`` must refuse a parameter the dataclass does not have with a ParameterError."""
    try:
        cls.configure({"no_such_parameter_xyz": 1})
    except ParameterError:
        return
    except Exception as exc:
        raise _Failed(f"an unknown parameter raised {type(exc).__name__} instead of ParameterError: {exc}") from None
    raise _Failed("configure() accepted the unknown parameter 'no_such_parameter_xyz'")


def __getattr__(name: str) -> Any:
    """``check_smoother`` and ``smoother_checks`` live in planbench.smoother_checks (loaded on first use)."""
    if name in ("check_smoother", "smoother_checks", "smoother_inputs"):
        from planbench import smoother_checks

        return getattr(smoother_checks, name)
    raise AttributeError(f"module 'planbench.testing' has no attribute {name!r}")
