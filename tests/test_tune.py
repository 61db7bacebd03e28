"""`planbench tune`: search spaces from metadata, deterministic TUNED.toml, resume after SIGKILL, tuned specs."""
from __future__ import annotations

import os
import signal
import sqlite3
import subprocess
import sys
import time
import tomllib

import numpy as np
import pytest

from planbench.errors import SpecError
from planbench.tune import read_tuned, search_space
from planbench.tune.tuned import TunedEntry, write_tuned


def cli(*args, **kw):
    return subprocess.run([sys.executable, "-m", "planbench.cli", *map(str, args)], capture_output=True, text=True, **kw)


def write_spec(tmp_path, trials_planners: str, iterations: int = 4, runs: int = 2) -> object:
    occ = np.zeros((12, 12), dtype=int)
    occ[3:9, 5] = 1
    occ[6, 2:5] = 1
    (tmp_path / "m.txt").write_text("\n".join("".join(map(str, r)) for r in occ) + "\n")
    spec = tmp_path / "train.toml"
    spec.write_text(f"""
[campaign]
name = "train"
runs = {runs}

[[maps]]
file = "m.txt"
corner = "cut"
start = [0, 0]
goal = [11, 11]

{trials_planners.replace("ITER", str(iterations))}
""")
    return spec


PLANNERS = """
[[planners]]
name = "mmas"
label = "MMAS"
params = { iterations = ITER, ants = 8 }
tune = { beta = [1, 10], p_best = false, reinit_after = false, deposit = false, alpha = false }

[[planners]]
name = "acs"
label = "ACS"
params = { iterations = ITER, ants = 8 }
"""


def test_every_aco_variant_declares_a_search_space(reg):
    for name in ("aco", "aco1", "aco2", "aco3", "aco4", "nms-eaco", "nf-aco", "acs", "mmas", "iaaco", "maaco", "iqaco"):
        cls = reg.planner(name)
        dims = search_space(cls.Params, cls.Params())
        assert len(dims) >= 2, name
        assert "ants" not in {d.name for d in dims} and "iterations" not in {d.name for d in dims}  # the budget is fixed
    aco = {d.name for d in search_space(reg.planner("aco").Params, reg.planner("aco").Params())}
    nms = {d.name for d in search_space(reg.planner("nms-eaco").Params, reg.planner("nms-eaco").Params())}
    assert aco == {"alpha", "beta", "rho", "Q"}  # Eq. 5's epsilon only where the A*-guided heuristic is on
    assert nms == aco | {"epsilon", "gamma_turn", "nu", "chi", "gamma_smooth"}


def test_spec_overrides_replace_add_and_remove(reg):
    cls = reg.planner("mmas")
    dims = {d.name: d for d in search_space(cls.Params, cls.Params(), {"beta": [1, 10], "rho": False, "ants": [10, 20]})}
    assert (dims["beta"].low, dims["beta"].high, dims["beta"].kind) == (1, 10, "float")
    assert "rho" not in dims and dims["ants"].kind == "int"
    assert dims["deposit"].choices == ("iteration-best", "best-so-far")
    with pytest.raises(SpecError, match="unknown parameter 'betta'"):
        search_space(cls.Params, cls.Params(), {"betta": [1, 2]})
    with pytest.raises(SpecError, match="low < high"):
        search_space(cls.Params, cls.Params(), {"beta": [5, 1]})


def test_tune_twice_with_the_same_seed_writes_the_same_file(tmp_path):
    spec = write_spec(tmp_path, PLANNERS)
    a, b = tmp_path / "a.toml", tmp_path / "b.toml"
    r1 = cli("tune", spec, "-o", a, "--trials", 6, "--seed", 3, "--store", tmp_path / "s1.sqlite", "--workers", 2, "--quiet")
    assert r1.returncode == 0, r1.stderr
    r2 = cli("tune", spec, "-o", b, "--trials", 6, "--seed", 3, "--store", tmp_path / "s2.sqlite", "--serial", "--quiet")
    assert r2.returncode == 0, r2.stderr
    assert a.read_text() == b.read_text()  # another store, another executor: the same file
    doc = tomllib.loads(a.read_text())
    assert list(doc) == ["MMAS", "ACS"]
    assert doc["MMAS"]["planner"] == "mmas" and doc["MMAS"]["trials"] == 6 and doc["MMAS"]["training_spec"] == "train"
    assert set(doc["MMAS"]["params"]) == {"iterations", "ants", "beta", "rho"}
    assert 1 <= doc["MMAS"]["params"]["beta"] <= 10 and doc["MMAS"]["objective"] >= 0
    c = tmp_path / "c.toml"
    assert cli("tune", spec, "-o", c, "--trials", 6, "--seed", 4, "--store", tmp_path / "s3.sqlite", "--serial",
               "--quiet").returncode == 0
    assert c.read_text() != a.read_text()


def complete_trials(store) -> int:
    try:
        with sqlite3.connect(store, timeout=30) as db:
            return db.execute("SELECT COUNT(*) FROM trials WHERE state = 'COMPLETE'").fetchone()[0]
    except sqlite3.OperationalError:
        return 0


def test_sigkill_mid_tune_resumes_without_recomputing(tmp_path):
    spec = write_spec(tmp_path, PLANNERS, iterations=20, runs=3)
    store, out = tmp_path / "s.sqlite", tmp_path / "t.toml"
    trials = 8
    p = subprocess.Popen([sys.executable, "-m", "planbench.cli", "tune", str(spec), "-o", str(out), "--trials", str(trials),
                          "--store", str(store), "--workers", "1", "--quiet"], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    for _ in range(1200):  # polls, not a time assertion
        if complete_trials(store) >= 4 or p.poll() is not None:
            break
        time.sleep(0.1)
    assert p.poll() is None, "tune finished before it could be killed"
    os.kill(p.pid, signal.SIGKILL)
    p.wait()
    before = complete_trials(store)
    assert 4 <= before < 2 * trials and not out.exists()
    r = cli("tune", spec, "-o", out, "--trials", trials, "--store", store, "--workers", 1, "--quiet")
    assert r.returncode == 0, r.stderr
    assert complete_trials(store) == 2 * trials
    assert f"{2 * trials - before} trials computed, {before} already in" in r.stdout  # none computed twice
    with sqlite3.connect(store) as db:
        runs, distinct = db.execute("SELECT COUNT(*), COUNT(DISTINCT key) FROM runs").fetchone()
    assert runs == distinct
    doc = read_tuned(out)
    assert doc["MMAS"].trials == trials and doc["ACS"].trials == trials
    # The same spec tuned in one go gives the same file: resuming does not change which parameters are asked.
    once = tmp_path / "once.toml"
    assert cli("tune", spec, "-o", once, "--trials", trials, "--store", tmp_path / "o.sqlite", "--serial", "--quiet").returncode == 0
    assert once.read_text() == out.read_text()


def test_tuned_file_applies_to_specs_and_run_keys(tmp_path, reg):
    from planbench.harness import expand, load_spec

    spec = write_spec(tmp_path, PLANNERS)
    tuned = write_tuned(tmp_path / "tuned.toml", [TunedEntry("MMAS", "mmas", {"beta": 6.5, "rho": 0.25, "iterations": 9}, 30, 1.5, "x")])
    plain = load_spec(spec, reg)
    applied = load_spec(spec, reg, tuned=tuned)
    mm = [p for p in applied.planners if p.label == "MMAS"][0]
    assert mm.params == {"beta": 6.5, "rho": 0.25, "iterations": 4, "ants": 8}  # the spec's own params win
    assert [p for p in applied.planners if p.label == "ACS"][0].params == {"iterations": 4, "ants": 8}
    keys = lambda s: {t.label: t.key for t in expand(s, reg, lambda p: 1.0)}
    assert keys(plain)["MMAS"] != keys(applied)["MMAS"] and keys(plain)["ACS"] == keys(applied)["ACS"]
    text = spec.read_text().replace('name = "train"', 'name = "train"\ntuned = "tuned.toml"')
    spec.write_text(text)
    assert [p for p in load_spec(spec, reg).planners if p.label == "MMAS"][0].params["beta"] == 6.5
    bad = write_tuned(tmp_path / "bad.toml", [TunedEntry("MMAS", "acs", {}, 1, 0.0, "x")])
    r = cli("run", spec, "--tuned", bad, "--store", tmp_path / "r.sqlite")
    assert r.returncode == 2 and "tunes 'MMAS' as planner 'acs'" in r.stderr and len(r.stderr.strip().splitlines()) == 1


def test_tune_errors_are_one_line(tmp_path):
    spec = write_spec(tmp_path, PLANNERS.replace("tune = { beta = [1, 10]", "tune = { beta = [10, 1]"))
    r = cli("tune", spec, "-o", tmp_path / "x.toml", "--trials", 2, "--serial")
    assert r.returncode == 2 and "low < high" in r.stderr and len(r.stderr.strip().splitlines()) == 1


def test_a_study_belongs_to_its_settings(tmp_path):
    """Another --penalty, --seed, or ants/iterations reused the old study ("0 trials computed") and wrote its results."""
    spec = write_spec(tmp_path, PLANNERS)
    store = tmp_path / "s.sqlite"

    def tune(out, *extra):
        r = cli("tune", spec, "-o", tmp_path / out, "--trials", 2, "--store", store, "--serial", "--quiet", *extra)
        assert r.returncode == 0, r.stderr
        return r.stdout

    assert "4 trials computed, 0 already in" in tune("a.toml")
    assert "0 trials computed, 4 already in" in tune("a2.toml")  # the same settings resume the same studies
    assert "4 trials computed, 0 already in" in tune("b.toml", "--penalty", "50")
    assert "4 trials computed, 0 already in" in tune("c.toml", "--seed", "7")
    spec.write_text(spec.read_text().replace("iterations = 4", "iterations = 5"))
    assert "4 trials computed, 0 already in" in tune("d.toml")
    assert (tmp_path / "a.toml").read_text() == (tmp_path / "a2.toml").read_text()
    assert tomllib.loads((tmp_path / "d.toml").read_text())["MMAS"]["params"]["iterations"] == 5
    with sqlite3.connect(store) as db:
        names = [r[0] for r in db.execute("SELECT study_name FROM studies ORDER BY study_id")]
    assert len(names) == 8 and len(set(names)) == 8 and all("#" in n for n in names)
