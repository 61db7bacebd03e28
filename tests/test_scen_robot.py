"""Scenario problems for a disc robot (issue 28 item 6): check-map per scenario line, skip_unreachable, line numbers."""
from __future__ import annotations

import math
import sqlite3
import subprocess
import sys

import pytest

from planbench.cli import main as cli_main

# The 12x9 field (obstacle at (5,3)) with a wall at x = 12 whose one gap (12,4) a point passes and a disc of 0.7
# does not, and a 3-column room behind it.
ROWS = ["".join("@" if (x, y) == (5, 3) or (x == 12 and y != 4) else "." for x in range(16)) for y in range(9)]
SCEN = [  # (start, goal, point optimum): line 2 is the problem, 3 starts too near the obstacle, 4 is cut off
    ((1, 4), (10, 4), 9.0), ((5, 4), (10, 4), 5.0), ((1, 4), (14, 4), 13.0), ((1, 1), (10, 7), 3 + 6 * math.sqrt(2)),
]


@pytest.fixture
def field(tmp_path):
    (tmp_path / "field.map").write_text("type octile\nheight 9\nwidth 16\nmap\n" + "\n".join(ROWS) + "\n")
    lines = [f"0\tfield.map\t16\t9\t{s[0]}\t{s[1]}\t{g[0]}\t{g[1]}\t{opt:.8f}" for s, g, opt in SCEN]
    (tmp_path / "field.scen").write_text("version 1\n" + "\n".join(lines) + "\n")
    return tmp_path / "field.scen"


def _run(capsys, *args) -> tuple[int, str, str]:
    try:
        rc = cli_main([str(a) for a in args])
    except SystemExit as exc:
        rc = exc.code
    out = capsys.readouterr()
    return rc, out.out, out.err


def test_check_map_reports_per_scenario_line_what_the_robot_can_do(field, capsys):
    rc, out, _ = _run(capsys, "check-map", field, "--robot-radius", "0.7")
    lines = out.splitlines()
    assert rc == 0
    assert lines[1] == "scenario field.scen: 4 problems; a robot of radius 0.7 can do 2 and cannot do 2 under the no-cut rule"
    assert lines[2] == "  line 3 (problem 1) (5, 4) -> (10, 4): the robot does not fit at the start"
    assert lines[3] == "  line 4 (problem 2) (1, 4) -> (14, 4): the goal is cut off from the start"
    rc, out, _ = _run(capsys, "check-map", field)
    assert "a point robot can do 4 and cannot do 0" in out.splitlines()[1]


def test_scenario_reach_gives_the_discs_optimum():
    import numpy as np

    from planbench.core.gridmap import GridMap
    from planbench.formats import ScenarioLine
    from planbench.scenario_reach import scenario_reach

    grid = GridMap(np.array([[c == "@" for c in row] for row in ROWS]))
    reach = scenario_reach(grid, [ScenarioLine(s, g, opt, index=i, line=i + 2) for i, (s, g, opt) in enumerate(SCEN)], 0.7)
    assert [r.reachable for r in reach] == [True, False, False, True]
    assert reach[0].optimum == pytest.approx(7 + 2 * math.sqrt(2))  # 9.83 against the point's 9
    point = scenario_reach(grid, [ScenarioLine(s, g, opt) for s, g, opt in SCEN], 0.0)
    assert [r.optimum for r in point] == pytest.approx([opt for _, _, opt in SCEN])


def _spec(tmp_path, extra: str = "") -> str:
    spec = tmp_path / "scen.toml"
    spec.write_text('[campaign]\nname = "scen"\nruns = 1\nrobot_radius = 0.7\n'
                    f'[[maps]]\nscen = "field.scen"\n{extra}\n[[planners]]\nname = "astar"\n')
    return str(spec)


def test_a_campaign_refusing_an_unreachable_scenario_problem_names_its_line(field, tmp_path, capsys):
    rc, _, err = _run(capsys, "run", _spec(tmp_path), "--serial", "--quiet")
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert rc == 2 and len(lines) == 1, err
    assert "(scenario line 3, problem field#1)" in lines[0] and "skip_unreachable = true" in lines[0]
    assert not (tmp_path / "scen.sqlite").exists()


def test_skip_unreachable_drops_them_with_a_count(field, tmp_path, capsys):
    rc, out, err = _run(capsys, "run", _spec(tmp_path, "skip_unreachable = true"), "--serial", "--quiet")
    assert rc == 0, err
    assert "2 scenario problems left out as unreachable for the robot (skip_unreachable), first: map 'field' scenario line 3" in out
    store = tmp_path / "scen.sqlite"
    with sqlite3.connect(store) as db:
        runs = db.execute("SELECT problem, status, valid, length FROM runs ORDER BY problem").fetchall()
    assert [r[:3] for r in runs] == [("field#0", "solved", 1), ("field#3", "solved", 1)]
    assert runs[0][3] == pytest.approx(7 + 2 * math.sqrt(2))
    from planbench.harness.store import Store
    from planbench.report.build import _left_out

    with Store(store, create=False) as s:
        rows = s.skipped("scen")
    assert [(r[2], r[3]) for r in rows] == [("field#1", 3), ("field#2", 4)]
    assert ("`skip_unreachable = true`): 2 in all, 2 in experiment scen map entry field (scenario lines 3, 4)."
            in _left_out(rows))


def test_skip_unreachable_needs_a_scenario_entry(tmp_path, capsys):
    (tmp_path / "m.txt").write_text("000\n000\n")
    spec = tmp_path / "f.toml"
    spec.write_text('[campaign]\nname = "f"\n[[maps]]\nfile = "m.txt"\nstart = [0, 0]\ngoal = [2, 1]\n'
                    'skip_unreachable = true\n[[planners]]\nname = "astar"\n')
    rc, _, err = _run(capsys, "run", spec, "--serial", "--quiet")
    assert rc == 2 and "skip_unreachable selects scenario lines; it needs 'scen', not 'file'" in err
