"""Budgets in CPU seconds of the run's own process: planbench.Deadline, the planners that honour it, the spec's clock.

Every assertion is on CPU time (a busy loop beside a run takes wall time from it, never CPU), so none depends on
how loaded the machine is; the runs are small and each test takes a few seconds at most.
"""
from __future__ import annotations

import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path as FsPath

import numpy as np
import pytest

import planbench as pb
from planbench.deadline import run_clock
from planbench.evaluate import run_once

ROOT = FsPath(__file__).resolve().parents[1]
OVERSHOOT = 1.02  # a CPU budget may be overrun by under 2 %


@pytest.fixture(scope="module")
def map2(reg):
    return pb.read_map(ROOT / "maps" / "map2.txt", reg.formats, diagonal="no-cut")


@pytest.fixture
def busy_loop():
    """One process spinning beside the test, so the run competes for a core as in a loaded campaign."""
    proc = subprocess.Popen([sys.executable, "-c", "while True: pass"])
    try:
        yield proc
    finally:
        proc.kill()
        proc.wait()


def _spin(seconds: float) -> None:
    end = time.process_time() + seconds
    while time.process_time() < end:
        pass


def test_deadline_counts_cpu_of_this_process_not_sleep():
    d = pb.Deadline(0.05)
    assert d.clock == "cpu"
    time.sleep(0.15)  # sleeping spends wall time, not CPU
    assert d.elapsed() < 0.05 and not d.expired() and d.remaining() > 0
    _spin(0.06)
    assert d.expired() and d.remaining() == 0.0
    never = pb.Deadline(None)
    assert not never.expired() and never.remaining() == float("inf")


def test_run_clock_sets_the_clock_a_deadline_takes_and_bad_clocks_are_one_line():
    with run_clock("wall"):
        assert pb.Deadline(1.0).clock == "wall"
        assert pb.Deadline(1.0, clock="cpu").clock == "cpu"
    assert pb.Deadline(1.0).clock == "cpu"
    with pytest.raises(pb.ParameterError) as err:
        pb.Deadline(1.0, clock="sundial")
    assert "\n" not in str(err.value) and "'sundial'" in str(err.value)


def test_watch_fires_once_the_cpu_budget_is_spent_and_not_before():
    fired: list[float] = []
    d = pb.Deadline(0.1)
    with d.watch(lambda: fired.append(time.process_time() - d.started)):
        time.sleep(0.15)  # no CPU spent: nothing fires
        assert not fired
        _spin(0.2)
    assert len(fired) == 1 and 0.1 <= fired[0] < 0.1 * OVERSHOOT + 0.005


@dataclass(frozen=True)
class _SpinParams:
    chunk: int = field(default=2000, metadata={"doc": "loop steps between two looks at the deadline"})


class SpinPlanner(pb.Planner):
    """A plugin planner that works until its budget is spent, as the README tells plugin authors to."""

    name = "spin"
    Params = _SpinParams

    def plan(self, problem, *, seed=0, budget=None):
        deadline = pb.Deadline(budget)
        steps, x = 0, 0.0
        while not deadline.expired():
            for i in range(self.params.chunk):
                x += i * 1e-9
            steps += 1
        path = pb.Path.from_cells([problem.start, problem.goal])
        return pb.PlanResult(path, "solved", [path.length], steps, deadline.elapsed(),
                             {"clock": deadline.clock, "cpu_used": deadline.elapsed()})


def test_plugin_planner_with_deadline_spends_its_budget_in_cpu_seconds(busy_loop):
    grid = pb.GridMap(np.zeros((2, 2), bool))
    prob = pb.Problem(grid, (0, 0), (1, 1))
    planner = SpinPlanner()
    c0 = time.process_time()
    out = run_once(planner, prob, {}, budget=0.2, budget_clock="cpu")
    used = time.process_time() - c0
    assert out.status == "solved" and out.info["clock"] == "cpu"
    assert 0.2 <= out.info["cpu_used"] < 0.2 * OVERSHOOT
    assert used >= 0.2  # the wall clock ran longer beside the busy loop; the CPU it planned was the budget
    wall = run_once(planner, prob, {}, budget=0.05, budget_clock="wall")
    assert wall.info["clock"] == "wall"


@pytest.mark.parametrize("name", ["ompl-rrtstar", "ompl-prmstar"])
def test_ompl_child_stops_within_two_percent_of_its_cpu_budget_beside_a_busy_loop(reg, map2, busy_loop, name):
    # The child that plans counts its own CPU: RRT* through the per-iteration condition, PRM* through its validity
    # checker (a Python condition deadlocks in PRM*'s second thread).
    prob = pb.Problem(map2, (0, 0), (39, 39), robot_radius=0.1)
    planner = reg.planner(name).configure({"space": "r2"})
    for budget in (0.2, 0.3):
        with run_clock("cpu"):
            res = planner.plan(prob, seed=3, budget=budget)
        assert res.info["clock"] == "cpu" and res.info["stopped_by"] == "budget"
        assert budget <= res.info["cpu_s"] < budget * OVERSHOOT, (budget, res.info["cpu_s"])


def test_ompl_wall_clock_keeps_the_old_timed_condition(reg, map2):
    prob = pb.Problem(map2, (0, 0), (39, 39), robot_radius=0.1)
    with run_clock("wall"):
        res = reg.planner("ompl-rrtstar").configure({"space": "r2"}).plan(prob, seed=3, budget=0.2)
    assert res.info["clock"] == "wall" and res.info["cpu_s"] <= res.time_s + 0.01


def test_anytime_nms_eaco_and_hybrid_astar_stop_on_the_cpu_clock(reg, map2, busy_loop):
    prob = pb.Problem(map2, (0, 0), (39, 39))
    aco = reg.planner("nms-eaco").configure({"iterations": 0})
    aco.plan(prob, seed=0, budget=0.01)  # compiled code loaded before the measured run
    c0 = time.process_time()
    with run_clock("cpu"):
        res = aco.plan(prob, seed=0, budget=0.25)
    used = time.process_time() - c0
    gen = used / res.iterations  # one generation's CPU: the colony stops between generations
    assert res.info["stopped_by"] == "budget" and 0.25 <= used < 0.25 * OVERSHOOT + 2 * gen + 0.005
    hybrid = reg.planner("hybrid-astar").configure({"max_nodes": 10**7})
    kin = pb.Problem(map2, (0, 0), (39, 39))
    hybrid.plan(kin, budget=0.001)
    with run_clock("cpu"):
        res = hybrid.plan(kin, budget=1e-4)  # far less than the search needs
    assert res.status == "failed" and res.info["stopped_by"] == "budget" and "cpu clock" in res.info["reason"]


SPEC = """
[campaign]
name = "clock"
budget = 0.5
{camp}
[[experiments]]
name = "e"
{ex}
  [[experiments.maps]]
  file = "{root}/maps/map1.txt"
  start = [0, 0]
  goal = [29, 29]
  [[experiments.planners]]
  name = "astar"
"""


def _tasks(reg, tmp_path, camp="", ex=""):
    from planbench.harness.spec import load_spec
    from planbench.harness.tasks import expand
    from planbench.oracle import optimum

    f = tmp_path / "s.toml"
    f.write_text(SPEC.format(camp=camp, ex=ex, root=ROOT))
    return expand(load_spec(f, reg), reg, optimum)


def test_spec_budget_clock_per_campaign_and_experiment_and_run_keys(reg, tmp_path):
    cpu = _tasks(reg, tmp_path)
    wall = _tasks(reg, tmp_path, camp='budget_clock = "wall"')
    ex_cpu = _tasks(reg, tmp_path, camp='budget_clock = "wall"', ex='budget_clock = "cpu"')
    assert [t.budget_clock for t in (cpu[0], wall[0], ex_cpu[0])] == ["cpu", "wall", "cpu"]
    assert cpu[0].key == ex_cpu[0].key != wall[0].key  # a CPU budget is another run; a wall one keeps its old key
    for where in ("camp", "ex"):
        with pytest.raises(pb.SpecError) as err:
            _tasks(reg, tmp_path, **{where: 'budget_clock = "sundial"'})
        assert "\n" not in str(err.value) and "budget_clock" in str(err.value) and '"wall"' in str(err.value)


def test_plan_budget_clock_option(map2):
    cli = [sys.executable, "-m", "planbench.cli", "plan", str(ROOT / "maps" / "map1.txt"), "--start", "0,0", "--goal", "29,29",
           "--planner", "astar", "--budget", "1"]
    bad = subprocess.run(cli + ["--budget-clock", "sundial"], capture_output=True, text=True)
    assert bad.returncode == 2 and "--budget-clock" in bad.stderr
    ok = subprocess.run(cli + ["--budget-clock", "wall", "--json"], capture_output=True, text=True)
    assert ok.returncode == 0, ok.stderr


def test_what_ran_names_each_experiments_budget_clock():
    """The clock comes from the session's entry record; an entry recorded before budgets had clocks ran on the wall."""
    import pandas as pd

    from planbench.report.provenance import task_table

    runs = pd.DataFrame({"experiment": ["cpu", "old", "none"], "label": ["A", "B", "C"], "info": [None] * 3})
    meta = {"cpu": {"budget": 0.4}, "old": {"budget": 0.4}, "none": {}}
    records = {("cpu", "A"): {"budget clock": "cpu"}, ("old", "B"): {}, ("none", "C"): {"budget clock": None}}
    t = task_table(runs, meta, {}, records).set_index("experiment")
    assert t["budget clock"].to_dict() == {"cpu": "cpu", "old": "wall", "none": "-"}
