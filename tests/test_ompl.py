"""OMPL baselines: success on a cluttered map, refereed kinematics, no corner squeezes, repeatability, isolation."""
from __future__ import annotations

import json
import math
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

from planbench import GridMap, ParameterError, Path, Problem, check_path, read_map
from planbench.metrics import max_curvature, sample_polyline
from planbench_ompl import ackermann_radius, run_worker
from tests.conftest import shared_map

R = 1.5


def _wrap(a):
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


def test_ackermann_default_radius_is_one_and_a_half_cells(reg):
    assert ackermann_radius(1.0, 33.69) == pytest.approx(1.5, abs=2e-4)
    assert reg.planner("ompl-rrtstar")().params.radius == pytest.approx(1.5, abs=2e-4)


# Iteration caps, not seconds: the same seeds give the same runs on a quiet or a loaded machine (the
# wall-clock version of this test failed one CI run in three under load). Measured at these caps: RRT*
# and Informed RRT* solve 9 of seeds 0-9 at 5000 iterations; BIT* 9 at 10000 (7 at 5000).
CAPS = {"ompl-rrtstar": 5000, "ompl-informed-rrtstar": 5000, "ompl-bitstar": 10000}


# Informed RRT* is RRT* with informed sampling (20 s here): the default suite keeps RRT* and BIT*, `make test-all` all three.
@pytest.mark.parametrize("planner", [pytest.param(p, marks=pytest.mark.slow) if p == "ompl-informed-rrtstar" else p
                                     for p in CAPS])
def test_reeds_shepp_success_on_map_base_30_no_cut(reg, planner):
    grid = read_map(shared_map("iqaco/map_base_30.txt"), reg.formats, "no-cut")
    problem = Problem(grid, (0, 0), (29, 29))
    pl = reg.planner(planner).configure({"turning_radius": R, "max_iterations": CAPS[planner]})
    with ThreadPoolExecutor(2) as pool:  # each plan is its own OMPL process
        results = list(pool.map(lambda s: pl.plan(problem, seed=s, budget=600.0), range(10)))
    solved = [r for r in results if r.solved]
    assert len(solved) >= 9, [r.info.get("reason") for r in results if not r.solved]
    assert all(r.iterations <= CAPS[planner] for r in results)
    for r in solved:
        path = r.path
        assert path.min_turn_radius == R and path.headings is not None
        verdict = check_path(path, problem)
        assert verdict.valid, verdict.reason
        assert abs(_wrap(path.headings[0] - math.pi / 4)) < 1e-9  # start faces the goal
        assert np.allclose(path.points[-1], problem.goal_point, atol=1e-9)
        # Independent of the exact check: every 0.01 cell of the polyline is off the obstacles.
        fine = sample_polyline(path.points, 0.01)
        assert grid.clearance(fine).min() > 0.0
        assert max_curvature(path) <= 1.02 / R
        # The anytime history is per iteration, non-increasing once a path exists, ending at the path's cost.
        h = r.history[np.isfinite(r.history)]
        assert len(r.history) == r.iterations and len(h) > 0
        assert np.all(np.diff(h) <= 1e-9) and h[-1] == pytest.approx(r.info["cost"])
        assert len(r.history_time) == len(r.history)


def _diagonal_wall() -> GridMap:
    occ = np.zeros((6, 6), bool)
    for x in range(6):
        occ[5 - x, x] = True  # cells touch only at their corners: a zero-width gap at each
    return GridMap(occ, name="diagonal-wall")


def test_no_cut_rejects_a_squeeze_and_ompl_never_makes_one(reg):
    grid = _diagonal_wall()
    problem = Problem(grid, (0, 0), (5, 5))
    squeeze = Path(np.array([[0.5, 0.5], [5.5, 5.5]]))  # through the corner point (3, 3)
    assert not check_path(squeeze, problem).valid
    assert check_path(squeeze, Problem(grid.with_diagonal("cut"), (0, 0), (5, 5))).valid
    for planner, params in [("ompl-rrtconnect", {"space": "se2"}), ("ompl-rrtstar", {}), ("ompl-bitstar", {})]:
        pl = reg.planner(planner).configure({**params, "time_limit": 0.3})
        for seed in range(3):
            r = pl.plan(problem, seed=seed)
            assert r.path is None and r.status == "failed", (planner, seed)


def _cli_plan(*extra):
    cmd = [sys.executable, "-m", "planbench.cli", "plan", str(shared_map("iqaco/map_base_30.txt")), "--start", "0,0",
           "--goal", "29,29", "--corner", "no-cut", "--json", *extra]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=120)


def test_same_seed_and_cap_same_path_in_two_processes():
    args = ("--planner", "ompl-rrtstar", "--param", "max_iterations=6000", "--param", "time_limit=60", "--seed", "3")
    a, b = _cli_plan(*args), _cli_plan(*args)
    assert a.returncode == 0 and b.returncode == 0, a.stderr
    ja, jb = json.loads(a.stdout), json.loads(b.stdout)
    assert ja["status"] == "solved" and ja["valid"]
    assert ja["iterations"] == jb["iterations"] == 6000
    assert ja["path"] == jb["path"] and ja["length"] == jb["length"]
    c = json.loads(_cli_plan(*args[:-1], "4").stdout)
    assert c["path"] != ja["path"]
    # Nothing but the JSON on stdout, nothing at all on stderr: no OMPL chatter, no nanobind leak report.
    assert a.stderr == "" and b.stderr == ""


def test_bidirectional_planner_on_dubins_is_refused(reg):
    with pytest.raises(ParameterError, match="forward-only Dubins"):
        reg.planner("ompl-rrtconnect").configure({"space": "dubins"})
    r = _cli_plan("--planner", "ompl-prmstar", "--param", "space=dubins")
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and "Dubins" in r.stderr


def test_dubins_is_forward_only_and_se2_claims_no_kinematics(reg):
    grid = read_map(shared_map("iqaco/map_base_30.txt"), reg.formats, "no-cut")
    problem = Problem(grid, (0, 10), (14, 3))
    r = reg.planner("ompl-rrtstar").configure({"space": "dubins", "max_iterations": 3000, "time_limit": 10}).plan(problem, seed=1)
    assert r.solved and check_path(r.path, problem).valid
    seg = np.diff(r.path.points, axis=0)
    h = r.path.headings[:-1] + _wrap(np.diff(r.path.headings)) / 2
    assert np.all(seg[:, 0] * np.cos(h) + seg[:, 1] * np.sin(h) > 0)  # never reverses
    s = reg.planner("ompl-rrtconnect").configure({"space": "se2", "time_limit": 2}).plan(problem, seed=1)
    assert s.solved and s.path.headings is None and s.path.min_turn_radius is None
    assert check_path(s.path, problem).valid


def test_robot_radius_keeps_its_clearance(reg):
    grid = read_map(shared_map("iqaco/map_base_30.txt"), reg.formats, "no-cut")
    problem = Problem(grid, (0, 0), (12, 9))
    r = reg.planner("ompl-rrtconnect").configure({"space": "se2", "robot_radius": 0.3, "time_limit": 2}).plan(problem, seed=2)
    assert r.solved
    # Checks every 0.3 cell keep the disc centre at least 0.3 - 0.15 from obstacles along every chord.
    assert grid.clearance(sample_polyline(r.path.points, 0.01)).min() >= 0.15 - 1e-9
    with pytest.raises(ParameterError, match="check_step"):
        reg.planner("ompl-rrtstar").configure({"robot_radius": 0.1, "check_step": 0.2})


def _request(**over):
    req = {
        "occupied": bytes(100), "width": 10, "height": 10, "space": "reeds-shepp", "turning_radius": 1.5,
        "robot_radius": 0.1, "check_step": 0.1, "sample_step": 0.05, "start": (0.5, 0.5, 0.0), "goal": (9.5, 9.5),
        "goal_yaws": [0.0], "ompl_class": "RRTstar", "settings": {}, "counter": "numIterations", "anytime": True,
        "max_iterations": 0, "time_limit": 0.2, "simplify": False, "seed": 1,
    }
    req.update(over)
    return req


def test_child_hang_and_crash_become_failed_runs():
    ok = run_worker(_request(), 30)
    assert ok["status"] == "solved"
    hung = run_worker(_request(time_limit=60.0), 1.0)
    assert hung["status"] == "timeout" and "killed after 1 s" in hung["reason"]
    bad = run_worker(_request(ompl_class="NoSuchPlanner"), 30)
    assert bad["status"] == "error" and "NoSuchPlanner" in bad["reason"]
    raised = run_worker(_request(occupied=None), 30)  # the checker fails inside OMPL's callback
    assert raised["status"] == "error" and "TypeError" in raised["reason"]
    crash = run_worker(_request(seed=_Abort()), 30)  # the child process itself dies
    assert crash["status"] == "error" and "SIGABRT" in crash["reason"]


class _Abort:
    """Unpickled in the child, it aborts the process: a real crash through the real protocol."""

    def __reduce__(self):
        import os

        return (os.abort, ())


def test_every_registered_ompl_planner_returns_refereed_paths(reg):
    from planbench_ompl import PLANNERS

    grid = read_map(shared_map("iqaco/map_base_30.txt"), reg.formats, "no-cut")
    problem = Problem(grid, (0, 10), (14, 3))
    names = [cls.name for cls in PLANNERS]
    assert {"ompl-rrtstar", "ompl-informed-rrtstar", "ompl-bitstar", "ompl-prmstar", "ompl-fmt", "ompl-rrtconnect",
            "ompl-kpiece1"} <= set(names)

    # The anytime planners stop at 1.5 s with their best path so far; FMT* stops by itself after one batch of
    # samples (500 take about 0.5 s alone, 1000 took over 1.5 s on the loaded CI machine), so its budget is only a guard.
    budgets = {"ompl-fmt": {"time_limit": 30, "num_samples": 500}}

    def plan(name):
        return name, reg.planner(name).configure(budgets.get(name, {"time_limit": 1.5})).plan(problem, seed=1)

    with ThreadPoolExecutor(2) as pool:
        results = dict(pool.map(plan, names))
    for name, r in results.items():
        assert r.solved, (name, r.info.get("reason"))
        assert check_path(r.path, problem).valid, name
        assert r.path.min_turn_radius == pytest.approx(1.5, abs=2e-4)
