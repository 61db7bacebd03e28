"""Each `planbench run` session records how busy the machine was, and the report warns when it was oversubscribed."""
from __future__ import annotations

import json
import os
import sqlite3

import pandas as pd
import pytest

from planbench import registry
from planbench.harness import SerialExecutor, load_spec, run_campaign
from planbench.harness.provenance import Session, sessions
from planbench.report import build_report
from planbench.report.provenance import environment_table, load_warning, oversubscribed
from tests.test_problems import ROOT


def _spec(tmp_path):
    spec = tmp_path / "load.toml"
    spec.write_text(f'[campaign]\nname = "load"\nruns = 3\n[[experiments]]\nname = "e"\n'
                    f'[[experiments.maps]]\nfile = "{ROOT / "maps" / "map1.txt"}"\nstart = [0, 0]\ngoal = [29, 29]\n'
                    '[[experiments.planners]]\nname = "astar"\n')
    return spec


@pytest.fixture
def loads(monkeypatch):
    """os.getloadavg answering 1.25 at the session's start and 4.5 at its end (the serial executor runs here)."""
    answers = iter([(1.25, 1.0, 1.0), (4.5, 2.0, 1.0)])
    monkeypatch.setattr(os, "getloadavg", lambda: next(answers))


def _store(tmp_path):
    reg = registry()
    store = tmp_path / "load.sqlite"
    run_campaign(load_spec(_spec(tmp_path), reg), store, SerialExecutor(), reg, quiet=True)
    return store


def test_session_records_load_at_start_and_end_and_its_runs_cpu_per_wall(tmp_path, loads):
    store = _store(tmp_path)
    with sqlite3.connect(store) as db:
        (s,) = sessions(db, "load")
        wall = sum(r[0] for r in db.execute("SELECT wall_s FROM runs"))
    load = s.load
    assert load["load_start"] == 1.25 and load["load_end"] == 4.5 and load["cores"] == os.cpu_count()
    assert load["runs"] == 3 and load["wall_s"] == pytest.approx(wall)
    assert 0 < load["cpu_s"] <= load["wall_s"] + 0.01  # one thread plans: never more CPU than wall time
    assert load["cpu_per_wall"] == pytest.approx(load["cpu_s"] / load["wall_s"])


def test_a_store_from_before_the_load_record_still_loads_and_gains_the_column(tmp_path):
    store = tmp_path / "old.sqlite"
    with sqlite3.connect(store) as db:
        db.execute("CREATE TABLE provenance (campaign TEXT NOT NULL, recorded REAL NOT NULL, environment TEXT NOT NULL, "
                   "entries TEXT NOT NULL)")
        db.execute("INSERT INTO provenance VALUES ('load', 1.0, ?, '[]')", (json.dumps({"cores": 2}),))
    ro = sqlite3.connect(f"file:{store}?mode=ro", uri=True)
    (old,) = sessions(ro, "load")
    ro.close()
    assert old.load == {} and old.environment == {"cores": 2} and not oversubscribed(old.load)
    from planbench.harness.provenance import Load, finish, record

    class _Exec:
        name = "serial"

    with sqlite3.connect(store) as db:
        s = record(db, "load", [], _Exec(), registry(), Load(0.5, 2))
        finish(db, "load", s, Load(0.5, 2, cpu_s=1.0, wall_s=2.0, runs=1))
        got = sessions(db, "load")
    assert [g.load.get("cpu_per_wall") for g in got] == [None, 0.5]


def _runs(*finished: float) -> pd.DataFrame:
    return pd.DataFrame({"finished": list(finished)})


BUSY = {"load_start": 6.5, "load_end": 5.0, "cores": 2, "cpu_s": 3.1, "wall_s": 10.0, "runs": 4, "cpu_per_wall": 0.31}
QUIET = {"load_start": 1.2, "load_end": 1.9, "cores": 2, "cpu_s": 9.7, "wall_s": 10.0, "runs": 4, "cpu_per_wall": 0.97}


def test_warning_on_an_oversubscribed_session_and_none_on_a_quiet_one():
    runs = _runs(11.0, 12.0, 21.0, 22.0, 23.0)
    busy = [Session(10.0, {}, [], QUIET), Session(20.0, {}, [], BUSY)]
    text = load_warning(busy, runs)
    assert text.count(". ") == 0 and text.endswith(".")  # one sentence
    assert "oversubscribed while 3 of these 5 runs" in text and "1 of 2 sessions" in text
    assert "load average up to 6.5 on 2 cores" in text and "0.31 CPU second per wall second" in text
    assert load_warning([Session(10.0, {}, [], QUIET)], runs) is None
    assert load_warning([Session(10.0, {}, [], {})], runs) is None  # an old session: load unknown, no warning
    # each half of the rule alone: runs that got < 0.8 CPU s per wall s, or a load average above the cores
    assert oversubscribed({**QUIET, "cpu_per_wall": 0.79}) and not oversubscribed({**QUIET, "cpu_per_wall": 0.8})
    assert oversubscribed({**QUIET, "load_end": 2.01}) and not oversubscribed({**QUIET, "load_end": 2.0})
    table = environment_table(busy, runs)
    assert table[["load at start", "load at end", "CPU / wall"]].values.tolist() == [["1.20", "1.90", "0.97"],
                                                                                   ["6.50", "5.00", "0.31"]]


def test_report_what_ran_shows_the_load_and_warns_only_when_oversubscribed(tmp_path, loads):
    store = _store(tmp_path)
    for load, warned in ((BUSY, True), (QUIET, False)):
        with sqlite3.connect(store) as db:
            db.execute("UPDATE provenance SET load = ?", (json.dumps(load),))
        out = tmp_path / f"report-{warned}"
        build_report(store, out)
        md = (out / "report.md").read_text()
        what_ran = md[md.index("## What ran"):]
        assert ("Warning: the machine was oversubscribed" in what_ran) is warned
        assert f"| {load['load_start']:.2f} | {load['load_end']:.2f} | {load['cpu_per_wall']:.2f} |" in what_ran
        assert "| 0.5 | cpu |" not in what_ran and "budget clock" in what_ran  # no budget here: the clock is "-"


def test_a_generated_report_folder_does_not_make_the_checkout_dirty(tmp_path):
    """`make report` writes reports/paper/ before it runs the head-to-head: that output is not code."""
    import subprocess

    from planbench.harness.provenance import git_commit

    def git(*args):
        subprocess.run(["git", "-C", str(tmp_path), *args], check=True, capture_output=True)

    (tmp_path / "reports" / "paper").mkdir(parents=True)
    (tmp_path / "code.py").write_text("x = 1\n")
    (tmp_path / "reports" / "paper.toml").write_text("[campaign]\n")
    (tmp_path / "reports" / "paper" / "report.md").write_text("old\n")
    git("init", "-q")
    git("add", "-A")
    git("-c", "user.name=t", "-c", "user.email=t@t", "commit", "-q", "-m", "c")
    clean = git_commit(tmp_path)
    assert clean is not None and not clean.endswith("+dirty")
    (tmp_path / "reports" / "paper" / "report.md").write_text("new\n")
    assert git_commit(tmp_path) == clean
    (tmp_path / "reports" / "paper.toml").write_text("[campaign]\nname = 'x'\n")  # a spec is an input: dirty
    assert git_commit(tmp_path) == clean + "+dirty"
