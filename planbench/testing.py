"""Conformance checks for planner plugins, in the spirit of scikit-learn's ``check_estimator``.

``check_planner(MyPlanner)`` plans a handful of small problems and checks what the harness relies
on: every returned path passes the referee, ``prepare(grid)`` for several maps before planning (as the harness
calls it) changes no path, the same seed gives the same path, unknown and
ill-typed parameters are refused, an unreachable goal gives ``failed`` (not an exception), and
``budget`` is honoured. It raises PlannerCheckError (an AssertionError, so a pytest test that calls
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
import random
import time
import typing
from dataclasses import dataclass, field
from typing import Any, Callable, Literal, get_args, get_origin

import numpy as np

from planbench.core.gridmap import GridMap
from planbench.core.interfaces import Planner
from planbench.core.model import STATUSES, PlanResult, Problem
from planbench.errors import ParameterError, PlannerCheckError
from planbench.referee import check_path

__all__ = ["CheckReport", "check_planner", "check_problems", "planner_checks", "unreachable_problem"]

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

    def __bool__(self) -> bool:
        return not self.failures

    def summary(self) -> str:
        lines = [f"planner {self.planner!r}: {len(self.passed)} checks passed, {len(self.failures)} failed"]
        lines += [f"  FAILED {name}: {why}" for name, why in self.failures.items()]
        lines += [f"  note: {n}" for n in self.notes]
        return "\n".join(lines)


class _Failed(PlannerCheckError):
    """One check's failure reason: collected into the report, or raised as is by a check run alone (planner_checks)."""


def _plan(planner: Planner, problem: Problem, seed: int, budget: float | None) -> PlanResult:
    """One plan call; an exception or a non-PlanResult becomes a check failure naming the problem."""
    try:
        res = planner.plan(problem, seed=seed, budget=budget)
    except Exception as exc:  # the point of the check: say which problem made the planner raise
        raise _Failed(f"plan() raised {type(exc).__name__}: {exc} on {problem.label} (seed {seed})") from None
    if not isinstance(res, PlanResult):
        raise _Failed(f"plan() returned {type(res).__name__}, not a PlanResult, on {problem.label}")
    if res.status not in STATUSES:
        raise _Failed(f"status {res.status!r} on {problem.label} is not one of {STATUSES}")
    return res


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
        if not (isinstance(planner_cls, type) and issubclass(planner_cls, Planner)):
            raise _Failed(f"{planner_cls!r} is not a subclass of planbench.Planner")
        name = getattr(planner_cls, "name", None)
        if not isinstance(name, str) or not name:
            raise _Failed("the class has no `name` (a non-empty string the registry lists it by)")
        p = planner_cls.Params
        if not dataclasses.is_dataclass(p) or not p.__dataclass_params__.frozen:
            raise _Failed("`Params` must be a frozen dataclass (@dataclass(frozen=True)) whose defaults are the source's")
        try:
            planner_cls.configure({})
        except Exception as exc:
            raise _Failed(f"configure({{}}) with every default raised {type(exc).__name__}: {exc}") from None
        try:
            configure().warm_up()
        except _Failed:
            raise
        except Exception as exc:
            raise _Failed(f"warm_up() raised {type(exc).__name__}: {exc}") from None

    def unknown_parameter(notes: list[str]) -> None:
        try:
            planner_cls.configure({"no_such_parameter_xyz": 1})
        except ParameterError:
            return
        except Exception as exc:
            raise _Failed(f"an unknown parameter raised {type(exc).__name__} instead of ParameterError: {exc}") from None
        raise _Failed("configure() accepted the unknown parameter 'no_such_parameter_xyz'")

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
        planner = configure()
        small = min(budget, 0.5)
        for prob in (check_problems()[2], unreachable_problem()):
            t0 = time.perf_counter()
            _plan(planner, prob, seed, small)
            took = time.perf_counter() - t0
            if took > small + budget_slack:
                raise _Failed(f"plan(budget={small:g}) took {took:.1f} s on {prob.label}, more than the budget plus "
                              f"{budget_slack:g} s of slack: check the clock between iterations and stop when it is spent")

    return [
        ("interface", interface),
        ("unknown-parameter-refused", unknown_parameter),
        ("ill-typed-parameters-refused", ill_typed_parameters),
        ("paths-pass-referee", paths_pass_referee),
        ("prepare-as-the-harness", prepare_as_the_harness),
        ("same-seed-same-path", same_seed_same_path),
        ("unreachable-goal-fails", unreachable_goal),
        ("budget-honoured", budget_honoured),
    ]


def check_planner(planner_cls: type, *, params: dict[str, Any] | None = None, budget: float = 1.0,
                  budget_slack: float = 5.0, seed: int = 7, raise_on_failure: bool = True) -> CheckReport:
    """Run every check on ``planner_cls`` (configured with ``params``); raise PlannerCheckError listing the failures.

    ``budget`` is handed to every plan call (seconds); a plan with a budget may overrun it by at most
    ``budget_slack`` seconds (start-up of a child process, one last iteration).
    """
    report = CheckReport(getattr(planner_cls, "name", repr(planner_cls)))
    for name, check in planner_checks(planner_cls, params=params, budget=budget, budget_slack=budget_slack, seed=seed):
        try:
            check(report.notes)
        except Exception as exc:  # _Failed carries its reason; anything else is a surprise worth naming
            report.failures[name] = str(exc) if isinstance(exc, _Failed) else f"{type(exc).__name__}: {exc}"
            if name == "interface":  # nothing else can run on a class that is not a planner
                break
        else:
            report.passed.append(name)
    if report.failures and raise_on_failure:
        raise PlannerCheckError(report.summary())
    return report
