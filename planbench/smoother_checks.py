"""Conformance checks for smoother plugins (``planbench.testing.check_smoother``), the twin of ``check_planner``.

A smoother is handed the planner's refereed path; the harness keeps its result only when the referee accepts it.
``check_smoother(MySmoother)`` smooths exact A* paths of small problems, point and disc robots alike, and checks
what the harness relies on: the result is a ``planbench.Path`` that starts and ends where the input does, is
refereed collision-free for the problem's robot, is the same for the same input (a run's seed fixes the planner's
path, so a smoother must not draw from global generators), leaves its input unchanged and keeps to its budget
(CPU seconds per call).
"""
from __future__ import annotations

import random
import time
from typing import Any, Callable

import numpy as np

from planbench.core.interfaces import Smoother
from planbench.core.model import Path, Problem
from planbench.errors import ParameterError, PluginError
from planbench.referee import ENDPOINT_TOL, check_path
from planbench.testing import (WALL_FACTOR, CheckReport, _Failed, check_class, check_problems, cpu_seconds, disc_problems,
                               refuses_unknown_parameter, run_checks)

__all__ = ["check_smoother", "smoother_inputs", "smoother_checks"]


def smoother_inputs() -> list[tuple[Problem, Path]]:
    """(problem, exact A* path on its ``free_map``) for the planner checks' problems and the disc-robot ones."""
    from planbench.oracle import ORACLE
    from planbench.registry import registry

    astar = registry().planner(ORACLE)()
    out = []
    for prob in [*check_problems(), *disc_problems()]:
        res = astar.plan(prob)
        if res.path is not None:
            out.append((prob, res.path))
    return out


def _smooth(smoother: Smoother, path: Path, problem: Problem, notes: list[str]) -> Path | None:
    """One smooth call on a copy of ``path``; None when the smoother declines with a PluginError (as the interface
    allows: the harness then keeps the planner's path). Any other exception or a result that is not a Path is the
    check's failure."""
    given = Path(path.points.copy(), None if path.cells is None else path.cells.copy())
    try:
        out = smoother.smooth(given, problem)
    except PluginError as exc:
        note = f"{problem.label} declined: {exc}"
        if note not in notes:
            notes.append(note)
        return None
    except Exception as exc:
        raise _Failed(f"smooth() raised {type(exc).__name__}: {exc} on {problem.label}") from None
    if not isinstance(out, Path):
        raise _Failed(f"smooth() returned {type(out).__name__}, not a planbench.Path, on {problem.label}: return "
                      "pb.Path(points) (or raise planbench.PluginError saying why it cannot smooth)")
    if not np.array_equal(given.points, path.points):
        raise _Failed(f"smooth() changed its input path's points on {problem.label}: copy before editing")
    return out


def smoother_checks(smoother_cls: type, *, params: dict[str, Any] | None = None, budget: float = 1.0,
                    budget_slack: float = 1.0) -> list[tuple[str, Callable[[list[str]], None]]]:
    """The individual checks as (name, function(notes)) pairs, e.g. for ``pytest.mark.parametrize``."""
    params = dict(params or {})
    inputs: list[tuple[Problem, Path]] = []

    def configure() -> Smoother:
        try:
            return smoother_cls.configure(params)
        except ParameterError as exc:
            raise _Failed(f"configure({params}) refused the check's own parameters: {exc}") from None

    def cases() -> list[tuple[Problem, Path]]:
        if not inputs:
            inputs.extend(smoother_inputs())
        return inputs

    def smoothed(smoother: Smoother, notes: list[str]) -> list[tuple[Problem, Path, Path]]:
        """(problem, input, result) for every input the smoother did not decline; at least one must remain."""
        out = [(prob, path, got) for prob, path in cases() if (got := _smooth(smoother, path, prob, notes)) is not None]
        if not out:
            raise _Failed("smooth() declined every check input (PluginError): it must smooth the plain point problems")
        return out

    def interface(notes: list[str]) -> None:
        check_class(smoother_cls, Smoother)
        configure()

    def unknown_parameter(notes: list[str]) -> None:
        refuses_unknown_parameter(smoother_cls)

    def endpoints_kept(notes: list[str]) -> None:
        for prob, path, out in smoothed(configure(), notes):
            if len(out.points) == 0:
                raise _Failed(f"smooth() returned an empty path on {prob.label}")
            for what, got, want in (("starts", out.points[0], path.points[0]), ("ends", out.points[-1], path.points[-1])):
                if np.abs(got - want).max() > ENDPOINT_TOL:
                    raise _Failed(f"the smoothed path {what} at {np.round(got - 0.5, 6).tolist()} on {prob.label}, the "
                                  f"input at {np.round(want - 0.5, 6).tolist()}: keep the first and last points")

    def refereed_for_the_robot(notes: list[str]) -> None:
        for prob, path, out in smoothed(configure(), notes):
            verdict = check_path(out, prob)
            if not verdict.valid:
                robot = f"a robot of radius {prob.robot_radius:g}" if prob.robot_radius > 0 else "a point robot"
                raise _Failed(f"the referee rejected the smoothed path on {prob.label} for {robot}: {verdict.reason}. "
                              "Check every new piece with planbench.fits(points, problem) (the referee's own rule, "
                              "robot radius included) and keep the input's piece where it fails")

    def deterministic(notes: list[str]) -> None:
        prob, path, _ = max(smoothed(configure(), notes), key=lambda c: len(c[1]))
        runs = []
        for i, s in enumerate((configure(), configure())):
            random.seed(2000 + i)  # a smoother drawing from the global generators gives two answers here
            np.random.seed(2000 + i)
            got = _smooth(s, path, prob, notes)
            runs.append(np.zeros((0, 2)) if got is None else got.points)
        if runs[0].shape != runs[1].shape or not np.array_equal(runs[0], runs[1]):
            raise _Failed(f"the same input gave two different smoothed paths on {prob.label}: a run's seed fixes the "
                          "planner's path, so the smoother must be a function of it (no global random generators)")

    def budget_kept(notes: list[str]) -> None:
        smoother = configure()
        for prob, path in cases():
            cpu0, t0 = cpu_seconds(), time.perf_counter()
            _smooth(smoother, path, prob, notes)
            took, wall = cpu_seconds() - cpu0, time.perf_counter() - t0
            if took > budget + budget_slack or wall > WALL_FACTOR * (budget + budget_slack):
                raise _Failed(f"smooth() spent {took:.2f} CPU s ({wall:.2f} s wall) on {prob.label} ({len(path)} points), "
                              f"more than the budget {budget:g} s plus {budget_slack:g} s of slack: bound the work per "
                              "input point")

    return [
        ("interface", interface),
        ("unknown-parameter-refused", unknown_parameter),
        ("endpoints-kept", endpoints_kept),
        ("refereed-for-the-robot", refereed_for_the_robot),
        ("deterministic", deterministic),
        ("budget-kept", budget_kept),
    ]


def check_smoother(smoother_cls: type, *, params: dict[str, Any] | None = None, budget: float = 1.0,
                   budget_slack: float = 1.0, raise_on_failure: bool = True) -> CheckReport:
    """Run every check on ``smoother_cls`` (configured with ``params``); raise PlannerCheckError listing the failures.

    ``budget`` is the CPU seconds one smooth call of a check input may take, ``budget_slack`` what it may overrun."""
    checks = smoother_checks(smoother_cls, params=params, budget=budget, budget_slack=budget_slack)
    return run_checks(CheckReport(getattr(smoother_cls, "name", repr(smoother_cls)), kind="smoother"), checks,
                      raise_on_failure)
