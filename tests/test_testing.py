"""planbench.testing.check_planner: the built-in planners pass it; broken planners fail with the reason."""
from __future__ import annotations

import random
import time
from dataclasses import dataclass, field

import numpy as np
import pytest

import planbench as pb
from planbench.testing import check_planner, check_problems, planner_checks, unreachable_problem


def _bfs(problem):
    """Shortest-by-moves grid path on the robot's map, or None (a tiny correct planner to break in the tests below)."""
    from collections import deque

    prev = {problem.start: None}
    queue = deque([problem.start])
    while queue:
        c = queue.popleft()
        for n in problem.free_map.neighbours(*c):
            if n not in prev:
                prev[n] = c
                queue.append(n)
    if problem.goal not in prev:
        return None
    cells, c = [], problem.goal
    while c is not None:
        cells.append(c)
        c = prev[c]
    return pb.Path.from_cells(cells[::-1])


@dataclass(frozen=True)
class P:
    steps: int = field(default=3, metadata={"doc": "a typed parameter for the ill-typed check"})


class Good(pb.Planner):
    """Correct: BFS, failed when unreachable."""

    name = "good"
    Params = P

    def warm_up(self):
        pass

    def plan(self, problem, *, seed=0, budget=None):
        path = _bfs(problem)
        return pb.PlanResult(path, "solved" if path else "failed", history=[path.length if path else np.nan], iterations=1)


class ThroughWalls(Good):
    """Returns the straight line from start to goal, obstacles or not."""

    name = "through-walls"

    def plan(self, problem, *, seed=0, budget=None):
        path = pb.Path(np.array([problem.start_point, problem.goal_point]))
        return pb.PlanResult(path, "solved", history=[path.length], iterations=1)


class IgnoresSeed(Good):
    """A random walk drawn from Python's global generator instead of from ``seed``."""

    name = "ignores-seed"

    def plan(self, problem, *, seed=0, budget=None):
        cells, c = [problem.start], problem.start
        for _ in range(20000):
            if c == problem.goal:
                return pb.PlanResult(pb.Path.from_cells(cells), "solved", history=[1.0], iterations=1)
            c = random.choice(problem.free_map.neighbours(*c))
            cells.append(c)
        return pb.PlanResult(None, "failed")


class RaisesWhenUnreachable(Good):
    name = "raises-when-unreachable"

    def plan(self, problem, *, seed=0, budget=None):
        res = super().plan(problem)
        if res.path is None:
            raise RuntimeError("no path")
        return res


class IgnoresBudget(Good):
    name = "ignores-budget"

    def plan(self, problem, *, seed=0, budget=None):
        if budget is not None and budget < 1:
            t0 = time.process_time()
            while time.process_time() - t0 < budget + 1.5:  # CPU well past budget + the test's 0.5 s slack
                pass
        return super().plan(problem)


class AcceptsAnything(Good):
    """Overrides configure and swallows every parameter."""

    name = "accepts-anything"

    @classmethod
    def configure(cls, overrides=None):
        return cls()


def test_a_correct_planner_passes_every_check():
    report = check_planner(Good)
    assert report and report.failures == {}
    assert report.passed == ["interface", "unknown-parameter-refused", "ill-typed-parameters-refused", "paths-pass-referee",
                             "prepare-as-the-harness", "same-seed-same-path", "unreachable-goal-fails", "budget-honoured",
                             "robot-radius-kept", "headings-kept"]


def test_a_path_through_an_obstacle_fails_with_the_referees_reason():
    with pytest.raises(pb.PlannerCheckError) as exc:
        check_planner(ThroughWalls)
    msg = str(exc.value)
    assert "FAILED paths-pass-referee" in msg and "the referee rejected the path on check-wall" in msg
    assert "hits an obstacle" in msg
    assert isinstance(exc.value, AssertionError)  # pytest reports it as a failed assertion


def test_a_planner_ignoring_its_seed_fails_with_the_reason():
    report = check_planner(IgnoresSeed, raise_on_failure=False)
    assert list(report.failures) == ["same-seed-same-path"]
    assert "seed 7 gave two different paths on check-wall" in report.failures["same-seed-same-path"]
    assert "paths-pass-referee" in report.passed  # its paths are legal, just not reproducible


def test_exceptions_budget_and_parameter_checks_name_what_went_wrong():
    r = check_planner(RaisesWhenUnreachable, raise_on_failure=False)
    assert set(r.failures) == {"unreachable-goal-fails", "budget-honoured"}  # both plan the unreachable goal
    assert "raised RuntimeError: no path on check-unreachable" in r.failures["unreachable-goal-fails"]
    r = check_planner(IgnoresBudget, budget_slack=0.5, raise_on_failure=False)
    assert list(r.failures) == ["budget-honoured"] and "plan(budget=0.5)" in r.failures["budget-honoured"]
    r = check_planner(AcceptsAnything, raise_on_failure=False)
    assert set(r.failures) == {"unknown-parameter-refused", "ill-typed-parameters-refused"}
    assert "'no_such_parameter_xyz'" in r.failures["unknown-parameter-refused"]
    assert "'steps'" in r.failures["ill-typed-parameters-refused"]
    r = check_planner(int, raise_on_failure=False)
    assert list(r.failures) == ["interface"] and r.passed == []


def test_check_problems_are_solvable_and_the_unreachable_one_is_not():
    from planbench.oracle import optimum

    opts = [optimum(p) for p in check_problems()]
    assert all(np.isfinite(o) for o in opts) and opts[0] == pytest.approx(7 * np.sqrt(2))
    assert not np.isfinite(optimum(unreachable_problem()))


GRID_PLANNERS = ["aco", "aco1", "aco2", "aco3", "aco4", "nms-eaco", "nf-aco", "acs", "mmas", "iaaco", "maaco", "iqaco",
                 "astar", "dijkstra", "thetastar", "hybrid-astar"]
# OMPL planners stop on time, not on a count, unless max_iterations caps them: the same-seed check needs a cap
# (KPIECE1 and RRTConnect count state validity checks, so theirs is larger).
OMPL_PARAMS = {"ompl-rrtstar": 500, "ompl-informed-rrtstar": 500, "ompl-sorrtstar": 500, "ompl-bitstar": 500,
               "ompl-fmt": 500, "ompl-rrtconnect": 20000, "ompl-kpiece1": 20000, "ompl-prmstar": 500}


def test_every_built_in_planner_is_covered(reg):
    assert set(reg.planners) == set(GRID_PLANNERS) | set(OMPL_PARAMS)


@pytest.mark.parametrize("name", GRID_PLANNERS)
def test_built_in_grid_planners_pass(reg, name):
    report = check_planner(reg.planners[name], budget_slack=60.0)  # slack: only a hang fails, never a slow machine
    assert len(report.passed) == 10


OMPL_CASES = [pytest.param(n, marks=pytest.mark.slow) if n not in ("ompl-rrtstar", "ompl-rrtconnect") else n
              for n in OMPL_PARAMS if n != "ompl-prmstar"]


@pytest.mark.parametrize("name", OMPL_CASES)
def test_built_in_ompl_planners_pass(reg, name):
    # budget 10 s: the iteration cap, not the clock, ends these plans (so a loaded machine gives the same answers)
    report = check_planner(reg.planners[name], params={"max_iterations": OMPL_PARAMS[name]}, budget=10.0, budget_slack=60.0)
    assert len(report.passed) == 10


@pytest.mark.slow
@pytest.mark.xfail(strict=False, raises=pb.PlannerCheckError,
                   reason="OMPL PRM* grows its roadmap in a second thread: under the milestone cap a seed gave two "
                          "different paths in some runs, and an unreachable goal ran into the child's kill timer")
def test_ompl_prmstar(reg):
    check_planner(reg.planners["ompl-prmstar"], params={"max_iterations": 500}, budget=10.0, budget_slack=60.0)


@pytest.mark.parametrize("name, check", planner_checks(ThroughWalls))
def test_planner_checks_parametrize_one_test_per_check(name, check):
    """As documented: each check alone; a planner that cuts through walls fails the referee and the unreachable goal."""
    failing = {"paths-pass-referee": "referee rejected", "unreachable-goal-fails": "status 'solved' on an unreachable goal",
               "robot-radius-kept": "referee rejected the path on check-field"}
    if name in failing:
        with pytest.raises(pb.PlannerCheckError, match=failing[name]):
            check([])
    else:
        check([])
