"""OMPL benchmark-log export: the wheel's own ompl_benchmark_statistics reads a mixed ACO + OMPL campaign."""
from __future__ import annotations

import sqlite3
import subprocess
import sys
from pathlib import Path

from planbench.harness import load_runs

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent

SPEC = """
[campaign]
name = "mixed"
seed = 5
runs = 3
time_limit = 60

[[experiments]]
name = "mixed"
  [[experiments.maps]]
  file = "{map1}"
  name = "Map-1"
  corner = "no-cut"
  start = [0, 0]
  goal = [29, 29]
  [[experiments.maps]]
  file = "{map1}"
  name = "Map-1 short"
  corner = "no-cut"
  start = [0, 0]
  goal = [12, 12]

  [[experiments.planners]]
  name = "aco"
  label = "ACO"
  params = {{ ants = 10, iterations = 12 }}
  [[experiments.planners]]
  name = "ompl-rrtstar"
  label = "RRT*"
  params = {{ max_iterations = 1500, time_limit = 20 }}
  [[experiments.planners]]
  name = "ompl-bitstar"
  label = "BIT*"
  params = {{ max_iterations = 3000, time_limit = 20 }}
"""


def test_export_reads_into_planner_arena_database(tmp_path):
    spec_file = tmp_path / "mixed.toml"
    spec_file.write_text(SPEC.format(map1=ROOT / "maps" / "map1.txt"))
    store = tmp_path / "mixed.sqlite"
    run = subprocess.run([str(BIN / "planbench"), "run", str(spec_file), "--store", str(store), "--workers", "2"],
                         capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stderr
    assert "18 computed" in run.stdout
    for noise in ("leaked", "Debug:", "Info:", "Warning:", "Error:"):  # nanobind and OMPL stay quiet
        assert noise not in run.stdout + run.stderr
    runs = load_runs(store)
    assert len(runs) == 18

    r = subprocess.run([str(BIN / "planbench"), "export", "ompl", str(store), "-o", str(tmp_path / "mixed.log")],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    logs = sorted(tmp_path.glob("mixed.*.log"))
    assert [p.name for p in logs] == ["mixed.Map-1.log", "mixed.Map-1_short.log"]

    db = tmp_path / "arena.db"
    s = subprocess.run([str(BIN / "ompl_benchmark_statistics"), "-d", str(db), *map(str, logs)], capture_output=True, text=True)
    assert s.returncode == 0, s.stderr + s.stdout
    con = sqlite3.connect(db)
    try:
        assert con.execute("SELECT COUNT(*) FROM experiments").fetchone()[0] == 2
        per = dict(con.execute(
            "SELECT p.name, COUNT(*) FROM runs r JOIN plannerConfigs p ON r.plannerid = p.id GROUP BY p.name").fetchall())
        assert per == {"ACO": 6, "RRT*": 6, "BIT*": 6}
        # Every run's solved flag and length match the store.
        got = con.execute(
            "SELECT e.name, p.name, r.seed, r.solved, r.solution_length FROM runs r JOIN plannerConfigs p ON r.plannerid = p.id "
            "JOIN experiments e ON r.experimentid = e.id").fetchall()
        name = {"Map-1": "Map-1", "Map-1 short": "Map-1_short"}
        want = {(name[x.map], x.label, x.seed): (int(x.status == "solved"), x.length) for x in runs.itertuples()}
        for exp, planner, seed, solved, length in got:
            w = want[(exp, planner, seed)]
            assert solved == w[0]
            assert (length is None and w[1] != w[1]) or abs(length - w[1]) < 1e-9
        # Progress rows for both kinds of planner: ACO generations and OMPL iterations, cost never rising.
        prog = con.execute(
            "SELECT p.name, COUNT(*), MAX(g.iterations) FROM progress g JOIN runs r ON g.runid = r.id "
            "JOIN plannerConfigs p ON r.plannerid = p.id GROUP BY p.name").fetchall()
        counts = {n: (c, it) for n, c, it in prog}
        assert set(counts) == {"ACO", "RRT*", "BIT*"}
        assert counts["ACO"][1] == 12 and counts["RRT*"][1] == 1500 and counts["BIT*"][1] == 3000
        for (runid,) in con.execute("SELECT id FROM runs").fetchall():
            costs = [c for (c,) in con.execute("SELECT best_cost FROM progress WHERE runid = ? ORDER BY time", (runid,)) if c is not None]
            assert all(b <= a + 1e-12 for a, b in zip(costs, costs[1:]))
    finally:
        con.close()
