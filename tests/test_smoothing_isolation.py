"""Smoothing is isolated from planning (issue 28 item 4): whatever a smoother does, the planner's path, length and
status `solved` are stored, and the smoothing is recorded as failed with a reason naming the smoother and what it did.
A planner's prepare(grid) has a limit of its own and a reason that names it."""
from __future__ import annotations

import json
import math
import sqlite3
import subprocess
import sys
from pathlib import Path

import pytest

from tests.conftest import toy_env

# 7 x 3, a wall in the middle row: A* from (0,0) to (6,2) without corner cutting is 6 straight moves and a diagonal
MAP = "0000000\n0011100\n0000000\n"
OPTIMUM = 6 + math.sqrt(2)

# smoother -> what its failure reason must say (besides the smoother's name)
FAULTS = {
    "toy-smooth-raise": "raised RuntimeError: toy smoother failure",
    "toy-smooth-hang": "did not return within its own 2 s limit",
    "toy-smooth-exit": "crashed: worker process died (exit status 7)",
    "toy-smooth-none": "returned NoneType",
    "toy-smooth-text": "returned str 'a smooth path', not a planbench Path",
    "toy-smooth-huge": "returned a path of 1000000 points, more than the 250000",
}


def _cli(*args, env=None, timeout=300):
    return subprocess.run([sys.executable, "-m", "planbench.cli", *map(str, args)], capture_output=True, text=True,
                          env=env, timeout=timeout)


def _spec(tmp_path: Path, entries: list[tuple[str, str | None]], time_limit: float = 4, runs: int = 1) -> Path:
    (tmp_path / "m.txt").write_text(MAP)
    body = [f'[campaign]\nname = "iso"\nruns = {runs}\ntime_limit = {time_limit}\n',
            '[[maps]]\nfile = "m.txt"\nstart = [0, 0]\ngoal = [6, 2]\n']
    for planner, smoother in entries:
        body.append(f'[[planners]]\nname = "{planner}"\nlabel = "{smoother or planner}"\n'
                    + (f'smoother = "{smoother}"\n' if smoother else ""))
    f = tmp_path / "spec.toml"
    f.write_text("\n".join(body))
    return f


def _rows(store: Path) -> dict[str, list[dict]]:
    with sqlite3.connect(store) as db:
        db.row_factory = sqlite3.Row
        rows = [dict(r) for r in db.execute("SELECT * FROM runs ORDER BY label, seed")]
    out: dict[str, list[dict]] = {}
    for r in rows:
        out.setdefault(r["label"], []).append(r)
    return out


def _check_planner_kept(row: dict, smoother: str, needle: str) -> None:
    assert row["status"] == "solved" and row["valid"] == 1, (smoother, row["status"], row["reason"])
    assert row["length"] == pytest.approx(OPTIMUM, abs=1e-9), smoother
    assert len(json.loads(row["path"])) == 8, smoother  # the planner's 8 cells, stored
    assert row["smoothed_valid"] == 0 and row["smoothed_path"] is None and row["smoothed_length"] is None, smoother
    assert f"smoother {smoother!r}" in row["smoothed_reason"] and needle in row["smoothed_reason"], row["smoothed_reason"]


def test_every_faulty_smoother_leaves_the_planners_run_intact(toy_site, tmp_path):
    spec = _spec(tmp_path, [("astar", s) for s in FAULTS] + [("astar", "shortcut")])
    r = _cli("run", spec, "--workers", "1", "--quiet", env=toy_env(toy_site))
    assert r.returncode == 0, r.stderr
    assert "0 failed or invalid" in r.stdout, r.stdout  # a failed smoothing is not a failed run
    rows = _rows(tmp_path / "spec.sqlite")
    assert sorted(rows) == sorted([*FAULTS, "shortcut"])
    for smoother, needle in FAULTS.items():
        for row in rows[smoother]:
            _check_planner_kept(row, smoother, needle)
    # the hang was stopped by the smoother's own 2 s limit (half of time_limit), not by the run's 4 s one
    assert all(2.0 <= row["smoothed_time_s"] < 4.0 for row in rows["toy-smooth-hang"])
    # after the crash and the kill the worker came back: the well-behaved smoother after them still ran
    good = rows["shortcut"]
    assert [g["smoothed_valid"] for g in good] == [1]
    assert math.hypot(6, 2) < good[0]["smoothed_length"] < OPTIMUM - 0.1  # shorter than the grid path, not through the wall


def test_serial_runs_keep_the_planners_path_too(toy_site, tmp_path):
    faults = ["toy-smooth-raise", "toy-smooth-exit", "toy-smooth-none", "toy-smooth-huge"]  # a hang is not isolated in-process
    spec = _spec(tmp_path, [("astar", s) for s in faults])
    r = _cli("run", spec, "--serial", "--quiet", env=toy_env(toy_site))
    assert r.returncode == 0, r.stderr
    rows = _rows(tmp_path / "spec.sqlite")
    for smoother in faults:
        needle = "raised PluginExit: os._exit(7)" if smoother == "toy-smooth-exit" else FAULTS[smoother]
        _check_planner_kept(rows[smoother][0], smoother, needle)


def test_plan_keeps_the_planners_path_when_the_smoother_returns_none(toy_site, tmp_path):
    (tmp_path / "m.txt").write_text(MAP)
    r = _cli("plan", tmp_path / "m.txt", "--start", "0,0", "--goal", "6,2", "--planner", "astar",
             "--smoother", "toy-smooth-none", "--json", env=toy_env(toy_site))
    assert r.returncode == 0, r.stderr  # solved and valid: the smoother's failure is its own
    out = json.loads(r.stdout)
    assert out["status"] == "solved" and out["length"] == pytest.approx(OPTIMUM, abs=1e-9)
    assert out["smoothed"]["valid"] is False and "smoother 'toy-smooth-none' returned NoneType" in out["smoothed"]["reason"]


def test_prepare_has_its_own_limit_and_a_reason_that_names_it(toy_site, tmp_path):
    spec = _spec(tmp_path, [("toy-prepare-hang", None), ("toy-prepare-exit", None), ("toy-bfs", None)], time_limit=2,
                 runs=2)
    r = _cli("run", spec, "--workers", "1", "--quiet", env=toy_env(toy_site))
    assert r.returncode == 0, r.stderr
    rows = _rows(tmp_path / "spec.sqlite")
    hang, exits = rows["toy-prepare-hang"], rows["toy-prepare-exit"]
    assert [h["status"] for h in hang] == ["timeout", "timeout"]
    assert all("planner 'toy-prepare-hang': prepare(grid) for map" in h["reason"]
               and "did not return within its 2 s limit" in h["reason"] for h in hang), hang[0]["reason"]
    assert hang[1]["wall_s"] == 0.0  # a prepare that hung is not waited for again on the same map
    assert [e["status"] for e in exits] == ["crashed", "crashed"]
    assert all("prepare(grid)" in e["reason"] and "exit status 5" in e["reason"] for e in exits), exits[0]["reason"]
    assert [b["status"] for b in rows["toy-bfs"]] == ["solved", "solved"]
