"""The plugin kit on the robot's terms (issue 28): free_map, check_planner's disc/heading/budget checks, plugin
metrics stored, a format plugin that kills its process."""
from __future__ import annotations

import csv
import io
import json
import math
import sqlite3
import subprocess
import sys

import numpy as np
import pytest

import planbench as pb
from planbench.testing import check_planner, field_problem
from tests.conftest import toy_env
from tests.test_adversarial_inputs import one_line, plugin_site, sub_cli
from tests.test_plugin_kit import generated  # noqa: F401  (the scaffolded planner, pip-installed unchanged)

DISC_OPTIMUM = 7 + 2 * math.sqrt(2)  # 9.83: round the obstacle at (5,3); a point goes straight in 9
FIELD = "\n".join("".join("1" if (x, y) == (5, 3) else "0" for x in range(12)) for y in range(9)) + "\n"


def _cli(*args, env=None, timeout=300):
    return subprocess.run([sys.executable, "-m", "planbench.cli", *map(str, args)], capture_output=True, text=True,
                          env=env, timeout=timeout)


def test_free_map_is_the_inflated_map_cached_and_its_moves_are_the_discs():
    prob = field_problem()
    assert prob.free_map is prob.map.inflated(0.7) and prob.free_map is prob.free_map
    point = pb.Problem(prob.map, (1, 4), (10, 4))
    assert point.free_map is point.map
    # (5,4) lies 0.5 from the obstacle square: free for a point, not for the disc, and no move leads into it
    assert (5, 4) in prob.map.neighbours(4, 4) and (5, 4) not in prob.free_map.neighbours(4, 4)
    assert prob.free_map.neighbours(5, 4) == []
    from planbench.oracle import optimum

    assert optimum(point) == pytest.approx(9.0) and optimum(prob) == pytest.approx(DISC_OPTIMUM)


def test_neighbours_read_the_move_mask_on_an_inflated_map():
    """On a disc's map a diagonal between two free centres can still pass too close to a corner: neighbours must
    follow the move mask, as the compiled searches and the referee do."""
    rng = np.random.default_rng(3)
    occ = rng.random((14, 14)) < 0.25
    for rule in ("cut", "no-cut"):
        for r in (0.3, 0.6):
            m = pb.GridMap(occ, diagonal=rule).inflated(r)
            for y in range(m.height):
                for x in range(m.width):
                    bits = int(m.move_mask[y * m.width + x]) if m.is_free(x, y) else 0
                    assert len(m.neighbours(x, y)) == bin(bits).count("1")
                    assert all(m.move_allowed(x, y, nx - x, ny - y) for nx, ny in m.neighbours(x, y))


def test_the_harness_prepares_the_robots_map():
    from planbench.harness.execute import prepare_for

    seen = []

    class Records(pb.Planner):
        name = "records"

        def prepare(self, grid):
            seen.append(grid)

        def plan(self, problem, *, seed=0, budget=None):
            raise NotImplementedError

    prob = field_problem()
    prepare_for(Records(), prob)
    assert seen == [prob.free_map] and seen[0].meta["robot_radius"] == 0.7


def test_scaffolded_planner_installed_unchanged_keeps_the_robot_radius(generated, tmp_path):  # noqa: F811
    """Issue 28: the scaffold planned on the bare map and all 3 runs were refused ('passes 0.500 cells')."""
    _, env = generated
    (tmp_path / "field.txt").write_text(FIELD)
    spec = tmp_path / "robot.toml"
    spec.write_text('[campaign]\nname = "robot"\nruns = 3\nrobot_radius = 0.7\n'
                    '[[maps]]\nfile = "field.txt"\nstart = [1, 4]\ngoal = [10, 4]\n'
                    '[[planners]]\nname = "kit-demo"\n')
    r = _cli("run", spec, "--workers", "1", "--quiet", env=env)
    assert r.returncode == 0, r.stdout + r.stderr
    with sqlite3.connect(tmp_path / "robot.sqlite") as db:
        rows = db.execute("SELECT status, valid, length, optimum, min_clearance, reason FROM runs ORDER BY seed").fetchall()
    assert len(rows) == 3
    for status, valid, length, opt, clearance, reason in rows:
        assert (status, valid) == ("solved", 1), reason
        assert length == pytest.approx(DISC_OPTIMUM) and opt == pytest.approx(DISC_OPTIMUM)
        assert clearance >= 0.7 - 1e-9


class BareAStar(pb.Planner):
    """Exact A* on the bare map whatever the robot: right for a point, refused for a disc."""

    name = "bare-astar"

    def warm_up(self):
        pass

    def plan(self, problem, *, seed=0, budget=None):
        point = pb.Problem(problem.map, problem.start, problem.goal)
        return pb.registry().planner("astar")().plan(point)


class FreeMapAStar(BareAStar):
    """The same A* on the robot's map."""

    name = "free-map-astar"

    def plan(self, problem, *, seed=0, budget=None):
        return pb.registry().planner("astar")().plan(problem)


def test_check_planner_refuses_a_on_the_bare_map_whatever_the_radius():
    report = check_planner(BareAStar, raise_on_failure=False)
    assert list(report.failures) == ["robot-radius-kept"]
    why = report.failures["robot-radius-kept"]
    assert "check-field for a robot of radius 0.7" in why and "passes 0.500 cells" in why
    assert "Plan on problem.free_map" in why
    with pytest.raises(pb.PlannerCheckError, match="FAILED robot-radius-kept"):
        check_planner(BareAStar)
    assert len(check_planner(FreeMapAStar).passed) == 10


class IgnoresHeading(BareAStar):
    """Claims headings, all along the chord from start to goal, whatever pose the problem asks (open rooms only)."""

    name = "ignores-heading"

    def plan(self, problem, *, seed=0, budget=None):
        res = FreeMapAStar().plan(problem)
        if res.path is None or problem.map.occupied.any():
            return res
        a, b = problem.start_point, problem.goal_point
        yaw = math.atan2(b[1] - a[1], b[0] - a[0])
        return pb.PlanResult(pb.Path(np.array([a, b]), headings=np.array([yaw, yaw])), "solved", [1.0], 1)


def test_check_planner_refuses_a_kinematic_planner_ignoring_the_pose():
    report = check_planner(IgnoresHeading, raise_on_failure=False)
    assert list(report.failures) == ["headings-kept"]
    why = report.failures["headings-kept"]
    assert "path starts with heading 0.7854, the problem asks 0.0000" in why and "problem.start_heading" in why
    notes = check_planner(FreeMapAStar).notes
    assert "no headings claimed (a geometric planner): start and goal headings not checked" in notes


class ClaimsCpu(FreeMapAStar):
    """Reports more CPU than the budget allows (the harness's per-run cpu_s says the same of a real overrun)."""

    name = "claims-cpu"

    def plan(self, problem, *, seed=0, budget=None):
        res = super().plan(problem)
        res.info["cpu_s"] = 9.0 if budget is not None and budget < 1 else 0.0
        return res


def test_check_planner_judges_the_budget_in_cpu_seconds():
    report = check_planner(ClaimsCpu, budget_slack=0.5, raise_on_failure=False)
    assert list(report.failures) == ["budget-honoured"]
    assert "spent 9.0 CPU s" in report.failures["budget-honoured"] and "0.5 s of slack" in report.failures["budget-honoured"]


def test_a_plugin_metric_is_stored_and_read_back_by_results_csv_and_the_report(toy_site, tmp_path):
    (tmp_path / "m.txt").write_text("00000\n01110\n00000\n")
    spec = tmp_path / "spec.toml"
    spec.write_text('[campaign]\nname = "metric"\nruns = 2\n[[maps]]\nfile = "m.txt"\nstart = [0, 0]\ngoal = [4, 2]\n'
                    '[[planners]]\nname = "toy-bfs"\n')
    r = _cli("run", spec, "--workers", "1", "--quiet", env=dict(toy_env(toy_site), TOY_METRIC="ok"))
    assert r.returncode == 0, r.stdout + r.stderr
    store = tmp_path / "spec.sqlite"
    with sqlite3.connect(store) as db:
        stored = [json.loads(m) for (m,) in db.execute("SELECT metrics FROM runs")]
    assert stored == [{"toy-bad": 1.0, "toy-good": 7.0}] * 2
    r = _cli("results", store, "--csv")  # read-only: no plugin needed to read what was stored
    row = next(csv.DictReader(io.StringIO(r.stdout)))
    assert float(row["metric:toy-good"]) == 7.0 and float(row["metric:toy-bad"]) == 1.0
    # the report's per-entry table, from the aggregate the report builds (build_report itself is the slow suite's)
    from planbench.harness import aggregate_table, load_runs
    from planbench.harness.plugin_metrics import with_plugin_metrics
    from planbench.report.tables import main_table

    runs = load_runs(store)
    main = main_table(with_plugin_metrics(aggregate_table(runs), runs))
    assert list(main.columns[-2:]) == ["toy-bad", "toy-good"] and main[["toy-bad", "toy-good"]].values.tolist() == [[1.0, 7.0]]


KILLER_FORMAT = """
    import os
    import planbench as pb
    from planbench.formats import MapFormat


    class Killer(MapFormat):
        name = "killer"
        suffixes = (".kill",)

        def read(self, path):
            os._exit(9)


    @pb.hookimpl
    def register_map_formats(register):
        register(Killer())
"""


def test_a_format_plugin_that_kills_its_process_is_one_line_naming_it(tmp_path):
    env = plugin_site(tmp_path, "pb_killfmt", KILLER_FORMAT)
    m = tmp_path / "m.kill"
    m.write_text("x", encoding="utf-8")
    for args in (("check-map", m), ("plan", m, "--start", "0,0", "--goal", "1,1", "--planner", "astar")):
        line = one_line(*(lambda r: (r.returncode, r.stderr))(sub_cli(*args, env=env, timeout=120)))
        assert "map format 'killer' (plugin pb_killfmt) ended its process (exit status 9)" in line, line
