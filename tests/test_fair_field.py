"""One task for every planner of an experiment: one disc robot, one start pose, budgets that mean the same, per-map
preparation off the clock for plugins as for built-ins, and an OMPL export true to the runs."""
from __future__ import annotations

import json
import math
import os
import sqlite3
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from planbench import GridMap, Path as PbPath, Problem, check_path, read_map
from planbench.errors import ParameterError, SpecError
from planbench.harness import SerialExecutor, expand, load_runs, parse_spec, run_campaign
from tests.conftest import ROOT

MAP1, MAP2 = ROOT / "maps" / "map1.txt", ROOT / "maps" / "map2.txt"
BIN = Path(sys.executable).parent


def _spec(tmp_path, text: str, reg, name: str = "fair"):
    f = tmp_path / f"{name}.toml"
    f.write_text(textwrap.dedent(text))
    return parse_spec(f.read_text(), f, reg)


def _maps(corner: str = "no-cut") -> str:
    return f"""
    [[maps]]
    file = "{MAP1}"
    name = "Map-1"
    corner = "{corner}"
    start = [0, 0]
    goal = [29, 29]
    [[maps]]
    file = "{MAP2}"
    name = "Map-2"
    corner = "{corner}"
    start = [0, 0]
    goal = [39, 39]
    """


# --- one robot -------------------------------------------------------------------------------------------------


def _brute_mask(grid: GridMap, r: float) -> np.ndarray:
    """The disc's legal moves by dense sampling of each move's segment (exact clearance at each sample)."""
    from planbench.core.gridmap import MOVES

    h, w = grid.occupied.shape
    out = np.zeros((h, w), dtype=np.uint8)
    t = np.linspace(0.0, 1.0, 401)
    for y in range(h):
        for x in range(w):
            for d, (dx, dy) in enumerate(MOVES):
                if not grid.move_allowed(x, y, int(dx), int(dy)):
                    continue
                pts = np.column_stack([x + 0.5 + t * dx, y + 0.5 + t * dy])
                if grid.clearance(pts).min() >= r:
                    out[y, x] |= 1 << d
    return out.reshape(-1)


@pytest.mark.parametrize("corner", ["cut", "no-cut"])
@pytest.mark.parametrize("r", [0.1, 0.45, 0.7])
def test_inflated_move_mask_is_the_discs_own(corner, r):
    rng = np.random.default_rng(7)
    grid = GridMap(rng.random((9, 11)) < 0.25, diagonal=corner)
    inflated = grid.inflated(r)
    # Sampling can only miss a touch between samples, never invent one: equal here (no grazing segments).
    assert np.array_equal(inflated.move_mask, _brute_mask(grid, r))
    assert grid.inflated(r) is inflated and grid.inflated(0.0) is grid  # cached per map; a point is the map itself


def test_a_disc_cannot_cut_a_corner_the_point_may():
    occ = np.zeros((3, 3), bool)
    occ[0, 1] = occ[1, 0] = True  # (0,0) -> (1,1) squeezes between two squares
    grid = GridMap(occ, diagonal="cut")
    point = Problem(grid, (0, 0), (1, 1))
    disc = Problem(grid, (0, 0), (1, 1), robot_radius=0.1)
    from planbench.oracle import optimum, require_reachable

    assert optimum(point) == pytest.approx(math.sqrt(2))
    assert optimum(disc) == math.inf  # boxed in for the disc
    with pytest.raises(Exception, match="robot of radius 0.1"):
        require_reachable(disc)
    v = check_path(PbPath.from_cells([(0, 0), (1, 1)]), disc)
    assert not v and "does not fit" in v.reason and "(0.48,0.48)" in v.reason  # at the squeeze


def test_referee_refuses_a_path_closer_than_the_robot_radius():
    grid = GridMap(np.array([[0, 0, 0], [0, 1, 0], [0, 0, 0]], bool))
    # From (0,0) to (2,0) passing 0.05 above the obstacle's top edge... of the map edge: y = 0.05 is 0.05 from the edge.
    path = PbPath(np.array([[0.5, 0.5], [1.0, 0.05], [2.5, 0.5]]))
    assert check_path(path, Problem(grid, (0, 0), (2, 0)))
    v = check_path(path, Problem(grid, (0, 0), (2, 0), robot_radius=0.1))
    assert not v and "radius 0.1" in v.reason and "0.050 cells" in v.reason


def test_robot_radius_keeps_every_valid_grid_any_angle_and_smoothed_path_clear(tmp_path, reg):
    """robot_radius = 0.1: Theta* once passed 0.066 cells from an obstacle on Map-1 and its B-spline 0.016."""
    planners = """
    [[planners]]
    name = "astar"
    label = "A*"
    [[planners]]
    name = "thetastar"
    label = "Theta*"
    [[planners]]
    name = "thetastar"
    label = "Theta* + B-spline"
    smoother = "bspline"
    """
    spec = _spec(tmp_path, "[campaign]\nname = \"robot\"\nrobot_radius = 0.1\n" + _maps() + planners, reg)
    assert {e.robot_radius for e in spec.experiments} == {0.1}
    store = tmp_path / "robot.sqlite"
    run_campaign(spec, store, SerialExecutor(), reg, quiet=True)
    runs = load_runs(store)
    assert len(runs) == 6
    for r in runs.itertuples():
        assert r.status == "solved" and r.valid, (r.label, r.map, r.reason)  # the disc fits: every planner finds a path
        assert r.min_clearance >= 0.1 - 1e-9, (r.label, r.map, r.min_clearance)
        if r.smoother == "bspline":
            assert (r.smoothed_valid == 1 and r.smoothed_min_clearance >= 0.1 - 1e-9) or (
                r.smoothed_valid == 0 and "does not fit" in r.smoothed_reason), (r.map, r.smoothed_reason)
    theta = runs[runs["label"] == "Theta*"].set_index("map")
    point = {m: reg.planner("thetastar")().plan(Problem(read_map(f, reg.formats, "no-cut"), (0, 0), (g, g))).path
             for m, f, g in (("Map-1", MAP1, 29), ("Map-2", MAP2, 39))}
    m1 = Problem(read_map(MAP1, reg.formats, "no-cut"), (0, 0), (29, 29))
    from planbench.metrics import min_clearance

    assert min_clearance(point["Map-1"], m1) < 0.1  # the point robot's Theta* grazes an obstacle (0.066)
    for m in ("Map-1", "Map-2"):  # the disc's Theta* is longer or equal, and never longer than the disc's A* optimum
        assert theta.loc[m, "length"] >= point[m].length - 1e-9
        assert theta.loc[m, "length"] <= theta.loc[m, "optimum"] + 1e-9


def test_robot_radius_reaches_ompl_and_the_spec_checks_it(tmp_path, reg):
    from planbench_ompl.planners import RRTStar

    grid = read_map(MAP1, reg.formats, "no-cut")
    pl = RRTStar.configure({"space": "r2", "robot_radius": 0.3})
    assert pl.request(Problem(grid, (0, 0), (29, 29), robot_radius=0.1), 0, 0.1)["robot_radius"] == pytest.approx(0.125)
    assert pl.request(Problem(grid, (0, 0), (29, 29)), 0, 0.1)["robot_radius"] == pytest.approx(0.3)  # a point problem
    with pytest.raises(SpecError, match="robot_radius must be >= 0"):
        _spec(tmp_path, "[campaign]\nrobot_radius = -0.1\n" + _maps() + '[[planners]]\nname = "astar"\n', reg)


# --- one start pose --------------------------------------------------------------------------------------------


def test_kinematic_entries_all_start_at_the_experiments_heading(tmp_path, reg):
    """Theta* + rs-shortcut once started at its path's first segment (42, 59.7, 56.3 degrees) instead of 45."""
    text = f"""
    [[experiments]]
    name = "kinematic"
    turning_radius = 1.5
    robot_radius = 0.1
    budget = 5.0
    {_maps()}
      [[experiments.planners]]
      name = "hybrid-astar"
      label = "Hybrid A*"
      [[experiments.planners]]
      name = "thetastar"
      label = "Theta* + rs-shortcut"
      smoother = "rs-shortcut"
      [[experiments.planners]]
      name = "astar"
      label = "A* + rs-shortcut"
      smoother = "rs-shortcut"
      [[experiments.planners]]
      name = "ompl-rrtstar"
      label = "RRT* (RS)"
      params = {{ turning_radius = 1.5, max_iterations = 3000, time_limit = 60 }}
    """.replace("[[maps]]", "[[experiments.maps]]")
    spec = _spec(tmp_path, text, reg)
    from planbench.harness.execute import execute_task
    from planbench.harness.campaign import referee_again

    tasks = expand(spec, reg, lambda p: 1.0)
    assert len(tasks) == 8 and all(abs(t.start_heading - math.pi / 4) < 1e-12 for t in tasks)
    for t in tasks:
        rec = execute_task(t)
        referee_again(t, rec, reg.metrics)
        out = rec["outcome"]
        final = out.smoothed if t.smoother else None
        heads = final["headings"] if final else out.headings
        if t.planner.startswith("ompl-") and t.map_name == "Map-2" and out.status == "failed":
            continue  # 3000 RRT* iterations do not always reach Map-2's goal (then there is no pose to check)
        assert (final["valid"] if final else out.valid), (t.label, t.map_name, final and final["reason"], out.reason)
        assert heads is not None and abs(heads[0] - math.pi / 4) < 1e-3, (t.label, t.map_name, heads and heads[0])
    # The referee holds every heading-claiming path to the pose: the same drivable path turned by 15 degrees is refused.
    prob = tasks[0].problem()
    res = reg.planner("hybrid-astar")().plan(prob)
    turned = Problem(prob.map, prob.start, prob.goal, math.pi / 4 + math.radians(15))
    v = check_path(res.path, turned)
    assert check_path(res.path, prob) and not v and "starts with heading" in v.reason


def test_a_geometric_experiment_leaves_the_start_pose_free_and_an_explicit_one_binds(tmp_path, reg):
    spec = _spec(tmp_path, _maps() + '[[planners]]\nname = "astar"\n', reg)
    assert {t.start_heading for t in expand(spec, reg, lambda p: 1.0)} == {None}
    spec = _spec(tmp_path, "[campaign]\nstart_heading = 0.5\n" + _maps() + '[[planners]]\nname = "astar"\n', reg)
    assert {t.start_heading for t in expand(spec, reg, lambda p: 1.0)} == {0.5}


# --- budgets that mean the same --------------------------------------------------------------------------------


def test_open_iterations_run_until_the_budget_and_repeat_the_capped_run_first(reg):
    prob = Problem(read_map(MAP2, reg.formats, "no-cut"), (0, 0), (39, 39))
    open_ = reg.planner("nms-eaco").configure({"max_turn": "right-angle", "iterations": 0})
    capped = reg.planner("nms-eaco").configure({"max_turn": "right-angle", "iterations": 50})
    ref = capped.plan(prob, seed=3)  # first: loads the compiled engine outside the open run's budget
    res = open_.plan(prob, seed=3, budget=0.3)
    assert res.info["stopped_by"] == "budget" and ref.info["stopped_by"] == "cap"
    assert res.iterations > 64  # past the history's first doubling
    assert len(res.history) == res.iterations == len(res.info["iteration_best"])
    # The same run as iterations = 50 for its first 50 generations (schedules held after N_max), then refining.
    assert np.array_equal(res.history[:50], ref.history, equal_nan=True)
    assert res.history[-1] <= ref.history[-1]
    with pytest.raises(ParameterError, match="iterations = 0 runs until the budget"):
        open_.plan(prob, seed=3)


@pytest.mark.slow
def test_an_aco_entry_with_a_half_second_budget_runs_about_half_a_second(reg):
    prob = Problem(read_map(MAP2, reg.formats, "no-cut"), (0, 0), (39, 39))
    pl = reg.planner("nms-eaco").configure({"max_turn": "right-angle", "iterations": 0})
    pl.plan(prob, seed=0, budget=0.05)  # compiled code loaded
    res = pl.plan(prob, seed=0, budget=0.5)
    per_generation = res.time_s / res.iterations
    assert 0.5 <= res.time_s <= 0.5 + 5 * per_generation + 0.1, (res.time_s, res.iterations)


def test_hybrid_astar_honours_the_budget():
    occ = np.zeros((40, 40), bool)
    occ[:, 30] = True  # the goal is walled off: the search would expand up to max_nodes
    prob = Problem(GridMap(occ), (0, 0), (35, 35))
    from planbench_kinematic import HybridAStar

    res = HybridAStar.configure({"max_nodes": 5_000_000}).plan(prob, budget=0.05)
    assert res.status == "failed" and res.info["stopped_by"] == "budget" and "budget of 0.05 s" in res.info["reason"]
    assert res.info["nodes"] < 5_000_000
    done = HybridAStar().plan(Problem(GridMap(np.zeros((8, 8), bool)), (0, 0), (7, 7)), budget=10.0)
    assert done.solved and done.info["stopped_by"] == "done"


def test_stopped_by_is_stored_with_every_run(tmp_path, reg):
    text = _maps() + """
    [campaign]
    budget = 0.05
    [[planners]]
    name = "nms-eaco"
    label = "open"
    params = { max_turn = "right-angle", iterations = 0, ants = 10 }
    smoother = "none"
    [[planners]]
    name = "nms-eaco"
    label = "capped"
    params = { max_turn = "right-angle", iterations = 3, ants = 10 }
    smoother = "none"
    [[planners]]
    name = "astar"
    label = "A*"
    """
    spec = _spec(tmp_path, text, reg)
    store = tmp_path / "fair.sqlite"
    run_campaign(spec, store, SerialExecutor(), reg, quiet=True)
    runs = load_runs(store)
    got = {(r.label, r.map): json.loads(r.info)["stopped_by"] for r in runs.itertuples()}
    assert set(got.values()) == {"budget", "cap", "done"}
    assert all(v == {"open": "budget", "capped": "cap", "A*": "done"}[label] for (label, _), v in got.items())


# --- plugins prepare off the clock -----------------------------------------------------------------------------

SLEEPY = '''
import time
import planbench as pb


class Sleepy(pb.Planner):
    """A* after a slow per-map set-up, as a wrapper of another library would build its own grid."""

    name = "sleepy"

    def __init__(self, params=None):
        super().__init__(params)
        self.ready = {}

    def prepare(self, grid):
        time.sleep(0.3)
        self.ready[id(grid)] = grid

    def plan(self, problem, *, seed=0, budget=None):
        if id(problem.map) not in self.ready:  # without the hook the set-up falls inside the clock
            self.prepare(problem.map)
        res = pb.registry().planner("astar")().plan(problem, seed=seed, budget=budget)
        res.time_s = 0.0  # the harness's own clock
        return res


@pb.hookimpl
def register_planners(register):
    register(Sleepy)
'''


def test_a_plugins_prepare_stays_outside_every_runs_time(tmp_path):
    site = tmp_path / "site"
    (site / "sleepy_plugin").mkdir(parents=True)
    (site / "sleepy_plugin" / "__init__.py").write_text(SLEEPY)
    dist = site / "sleepy_plugin-0.1.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: sleepy-plugin\nVersion: 0.1\n")
    (dist / "entry_points.txt").write_text("[planbench]\nsleepy = sleepy_plugin\n")
    spec = tmp_path / "sleepy.toml"
    spec.write_text(textwrap.dedent("[campaign]\nname = \"sleepy\"\nruns = 3\n" + _maps()
                                    + '[[planners]]\nname = "sleepy"\n'))
    env = dict(os.environ, PYTHONPATH=str(site))
    r = subprocess.run([str(BIN / "planbench"), "run", str(spec), "--workers", "2", "--quiet"], capture_output=True,
                       text=True, env=env, timeout=600)
    assert r.returncode == 0, r.stdout + r.stderr
    with sqlite3.connect(tmp_path / "sleepy.sqlite") as db:
        rows = db.execute("SELECT status, valid, time_s FROM runs").fetchall()
    assert len(rows) == 6 and all(s == "solved" and v == 1 for s, v, _ in rows)
    assert max(t for *_, t in rows) < 0.1, rows  # each run pays nothing for the 0.3 s set-up (the sleep dominates)


def test_check_planner_exercises_prepare(tmp_path):
    import planbench as pb
    from planbench.testing import check_planner

    calls = []

    class Prepared(pb.Planner):
        """A* that counts its preparations."""

        name = "prepared-astar"

        def prepare(self, grid):
            calls.append(grid.occupied.shape)

        def plan(self, problem, *, seed=0, budget=None):
            return pb.registry().planner("astar")().plan(problem)

    check_planner(Prepared)
    assert calls, "check_planner never called prepare"

    class Broken(Prepared):
        name = "broken-prepare"

        def prepare(self, grid):
            raise RuntimeError("no grid for you")

    with pytest.raises(AssertionError, match="prepare"):
        check_planner(Broken)


# --- the OMPL export -------------------------------------------------------------------------------------------


def test_export_of_a_three_problem_entry_gives_three_arena_experiments(tmp_path, reg):
    text = """
    [campaign]
    name = "three"
    runs = 2
    time_limit = 42
    memory_limit = 512
    budget = 0.5
    [[maps]]
    generate = "random"
    name = "fam"
    size = [16, 16]
    density = 0.2
    count = 1
    problems = 3
    seed = 4
    [[planners]]
    name = "aco"
    label = "ACO"
    params = { ants = 5, iterations = 4 }
    [[planners]]
    name = "astar"
    label = "A*"
    runs = 1
    """
    spec = _spec(tmp_path, text, reg, "three")
    store = tmp_path / "three.sqlite"
    run_campaign(spec, store, SerialExecutor(), reg, quiet=True)
    from planbench.export_ompl import write_ompl_logs

    out = write_ompl_logs(store, tmp_path / "three.log")
    assert len(out) == 3 and len({e.problem for e in out}) == 3
    host = __import__("socket").gethostname()
    for e in out:
        text = e.path.read_text()
        assert "nan" not in text.lower() and "1970-01-01" not in text
        lines = text.splitlines()
        start = next(x for x in lines if x.startswith("Starting at "))
        assert int(start[len("Starting at "):][:4]) >= 2024
        assert f"Running on {host}" in lines
        assert "42.0 seconds per run" in lines and "512.0 MB per run" in lines
        assert "smoother = none" not in text and "simplified solution length" not in text  # leave out what does not apply
        assert e.runs == 3
    db = tmp_path / "arena.db"
    tool = BIN / "ompl_benchmark_statistics"
    assert tool.exists(), "the OMPL wheel ships ompl_benchmark_statistics"
    s = subprocess.run([str(tool), "-d", str(db), *[str(e.path) for e in out]], capture_output=True, text=True)
    assert s.returncode == 0, s.stderr + s.stdout
    with sqlite3.connect(db) as con:
        exps = con.execute("SELECT name, totaltime, timelimit, memorylimit, hostname FROM experiments").fetchall()
        assert len(exps) == 3 and len({x[0] for x in exps}) == 3
        assert all(x[2] == 42.0 and x[3] == 512.0 and x[4] == host for x in exps)
        assert con.execute("SELECT COUNT(*) FROM runs").fetchone()[0] == 9
