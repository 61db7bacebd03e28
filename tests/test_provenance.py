"""What ran and where: recorded in the store when the runs are made, and shown in every report (md and html)."""
from __future__ import annotations

import os
import platform
import sqlite3

import numpy as np
import pandas as pd
import pytest
import scipy

from planbench import registry
from planbench.harness import SerialExecutor, load_spec, run_campaign
from planbench.harness.provenance import sessions
from planbench.report import build_report
from tests.test_problems import ROOT


def _spec(tmp_path):
    spec = tmp_path / "p.toml"
    spec.write_text(f'[campaign]\nname = "prov"\nruns = 2\n[[experiments]]\nname = "e"\n'
                    f'[[experiments.maps]]\nfile = "{ROOT / "maps" / "map1.txt"}"\nstart = [0, 0]\ngoal = [29, 29]\n'
                    '[[experiments.planners]]\nname = "aco"\nparams = { iterations = 2, ants = 4 }\n'
                    '[[experiments.planners]]\nname = "astar"\nruns = 1\nsmoother = "bspline"\n')
    return spec


def test_runs_record_environment_and_effective_parameters(tmp_path):
    reg = registry()
    spec = load_spec(_spec(tmp_path), reg)
    store = tmp_path / "s.sqlite"
    run_campaign(spec, store, SerialExecutor(), reg, quiet=True)
    run_campaign(spec, store, SerialExecutor(), reg, quiet=True)  # nothing left to run: no second session
    db = sqlite3.connect(store)
    got = sessions(db, "prov")
    assert len(got) == 1
    env = got[0].environment
    assert env["numpy"] == np.__version__ and env["scipy"] == scipy.__version__ and env["pandas"] == pd.__version__
    assert env["python"] == platform.python_version() and env["cores"] == os.cpu_count() and env["executor"] == "serial"
    assert env["processor"] and env["os"] == platform.platform()
    entries = {e["label"]: e for e in got[0].entries}
    aco = entries["aco"]
    assert aco["package"] == "planbench_aco" and aco["distribution"] == "planbench" and aco["params"]["iterations"] == 2 and aco["params"]["ants"] == 4
    assert len(aco["params"]) > 5  # defaults included, not only the spec's two overrides
    assert entries["astar"]["smoother"] == "bspline" and entries["astar"]["smoother params"]
    finished = db.execute("SELECT min(finished) FROM runs").fetchone()[0]
    assert got[0].recorded <= finished
    # The smoother is timed in the worker, on its own; the final path's time is the planner's plus the smoother's.
    planner_s, smoother_s = db.execute("SELECT time_s, smoothed_time_s FROM runs WHERE label = 'astar'").fetchone()
    assert smoother_s > 0 and planner_s > 0

    out = build_report(store, tmp_path / "rep")
    md, page = (out / "report.md").read_text(), (out / "index.html").read_text()
    for text in (md, page):
        assert "What ran" in text and np.__version__ in text and "serial" in text
    params = pd.read_csv(out / "tables" / "what-ran-parameters.csv").set_index("algorithm")
    assert "iterations=2" in params.loc["aco", "parameters"] and "alpha=" in params.loc["aco", "parameters"]
    metrics = pd.read_csv(out / "tables" / "e-map1-metrics.csv").set_index("algorithm")
    assert metrics.loc["astar", "median ms"] == pytest.approx((planner_s + smoother_s) * 1e3, rel=1e-5)
    assert metrics.loc["astar", "smoother ms"] == pytest.approx(smoother_s * 1e3, rel=1e-5)
    env_t = pd.read_csv(out / "tables" / "what-ran-environment.csv")
    assert env_t["runs"].tolist() == [3] and env_t["numpy"].tolist() == [np.__version__]


def test_a_store_without_provenance_says_so(tmp_path):
    reg = registry()
    store = tmp_path / "s.sqlite"
    run_campaign(load_spec(_spec(tmp_path), reg), store, SerialExecutor(), reg, quiet=True)
    with sqlite3.connect(store) as db:
        db.execute("DROP TABLE provenance")
    out = build_report(store, tmp_path / "rep")
    md = (out / "report.md").read_text()
    assert "records no environment for these runs" in md
    assert "Not recorded at run time, resolved now from the stored overrides" in md and "e/aco" in md


def test_task_table_states_the_robot_pose_budget_and_what_ended_each_run():
    """Constructed runs: the counts of budget / cap / done come from each run's info, the task from the spec."""
    from planbench.report.provenance import task_table

    info = ['{"stopped_by": "budget"}'] * 3 + ['{"stopped_by": "cap"}'] + [None] + ['{"stopped_by": "done"}'] * 2
    runs = pd.DataFrame({"experiment": ["anytime"] * 5 + ["kin"] * 2, "label": ["aco"] * 5 + ["hybrid"] * 2, "info": info})
    meta = {"anytime": {"budget": 0.5}, "kin": {"turning_radius": 1.5, "robot_radius": 0.2}}
    t = task_table(runs, meta, {"robot_radius": 0.1}).set_index("experiment")
    assert t.loc["anytime", "robot"] == "disc of radius 0.1" and t.loc["kin", "robot"] == "disc of radius 0.2"
    assert t.loc["anytime", "start pose"] == "free (geometric paths)" and t.loc["kin", "start pose"] == "facing the goal"
    assert t.loc["anytime", "budget s"] == "0.5" and t.loc["kin", "budget s"] == "-"
    assert (t.loc["anytime", "ended by budget"], t.loc["anytime", "ended by a cap"], t.loc["anytime", "not recorded"]) == (3, 1, 1)
    assert (t.loc["kin", "finished"], t.loc["kin", "runs"]) == (2, 2)
