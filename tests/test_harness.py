"""The campaign harness: equal results across executors (real Dask), resume after SIGKILL, fault isolation, spec errors."""
from __future__ import annotations

import json
import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from planbench import registry
from planbench.harness import (DaskExecutor, PoolExecutor, SerialExecutor, Store, aggregate_table, expand, load_runs,
                               load_spec, run_campaign)
from planbench.oracle import optimum
from tests.conftest import shared_map, toy_env

BIN = Path(sys.executable).parent


def _map(tmp_path: Path, n=20, ratio=0.2, seed=3) -> Path:
    rng = np.random.default_rng(seed)
    occ = rng.random((n, n)) < ratio
    occ[0, 0] = occ[-1, -1] = False
    f = tmp_path / f"m{n}.txt"
    f.write_text("\n".join("".join("1" if v else "0" for v in row) for row in occ) + "\n")
    return f


def _spec(tmp_path: Path, body: str, name="spec.toml") -> Path:
    f = tmp_path / name
    f.write_text(body)
    return f


def _campaign(tmp_path, runs=3) -> Path:
    m = _map(tmp_path)
    return _spec(tmp_path, f"""
[campaign]
name = "equal"
runs = {runs}
seed = 11

[[maps]]
file = "{m.name}"
corner = "cut"
start = [0, 0]
goal = [19, 19]

[[planners]]
name = "aco"
label = "Alg.1"
params = {{ iterations = 20 }}

[[planners]]
name = "nms-eaco"
label = "Alg.5"
params = {{ iterations = 20 }}

[[planners]]
name = "thetastar"
""")


def _by_key(store: Path) -> dict:
    df = load_runs(store)
    cols = ["status", "valid", "length", "turns", "convergence_generation", "path", "history", "smoothed_length"]
    clean = lambda v: None if isinstance(v, float) and v != v else v  # noqa: E731  (NaN != NaN)
    return {r["key"]: tuple(clean(r[c]) for c in cols) for _, r in df.iterrows()}


def test_same_metrics_serial_pool_and_dask(tmp_path, dask_cluster):
    reg = registry()
    spec = load_spec(_campaign(tmp_path), reg)
    results = {}
    for name, ex in (("serial", SerialExecutor()), ("pool", PoolExecutor(2)), ("dask", DaskExecutor(dask_cluster))):
        s = run_campaign(spec, tmp_path / f"{name}.sqlite", ex, reg, quiet=True)
        assert (s.total, s.ran, s.failed) == (9, 9, 0)
        results[name] = _by_key(tmp_path / f"{name}.sqlite")
    assert len(results["serial"]) == 9
    assert results["serial"] == results["pool"] == results["dask"]
    workers = set(load_runs(tmp_path / "dask.sqlite")["worker"])
    assert len(workers) >= 2  # both Dask workers' sandboxes did runs


def test_rerun_computes_only_missing_and_aggregates(tmp_path):
    reg = registry()
    spec = load_spec(_campaign(tmp_path, runs=2), reg)
    store = tmp_path / "s.sqlite"
    assert run_campaign(spec, store, SerialExecutor(), reg, quiet=True).ran == 6
    again = run_campaign(spec, store, SerialExecutor(), reg, quiet=True)
    assert (again.skipped, again.ran) == (6, 0)
    bigger = load_spec(_campaign(tmp_path, runs=3), reg)
    assert run_campaign(bigger, store, SerialExecutor(), reg, quiet=True).ran == 3  # seeds 11, 12 are reused
    table = aggregate_table(load_runs(store))
    assert list(table["runs"]) == [3, 3, 3] and (table["success_rate"] == 1.0).all()
    opt = optimum(expand(bigger, reg, optimum)[0].problem())
    assert table.loc[table.label == "thetastar", "best_length"].iloc[0] <= opt + 1e-9
    assert (table["best_length"] >= table.loc[table.label == "thetastar", "best_length"].iloc[0] - 1e-9).all()


def test_a_changed_spec_reports_only_its_own_runs_and_keeps_the_old(tmp_path):
    reg = registry()
    store = tmp_path / "s.sqlite"
    run_campaign(load_spec(_campaign(tmp_path, runs=3), reg), store, SerialExecutor(), reg, quiet=True)
    changed = _campaign(tmp_path, runs=2)
    changed.write_text(changed.read_text().replace("iterations = 20 }", "iterations = 21 }", 1))  # Alg.1 changes
    s = run_campaign(load_spec(changed, reg), store, SerialExecutor(), reg, quiet=True)
    assert (s.total, s.ran) == (6, 2)  # Alg.5 and thetastar seeds 11, 12 are reused; Alg.1 runs anew
    runs = load_runs(store)
    assert len(runs) == 6 and sorted(runs["seed"]) == [11, 11, 11, 12, 12, 12]
    assert {p["iterations"] for p in runs.loc[runs.label == "Alg.1", "params"].map(json.loads)} == {21}
    with Store(store, create=False) as st:
        assert st.count("equal") == 11  # nothing lost: the 9 first runs plus the 2 new ones


def test_sigkill_mid_campaign_then_resume(tmp_path):
    m = _map(tmp_path, n=30, ratio=0.15)
    spec = _spec(tmp_path, f"""
[campaign]
name = "resume"
runs = 40
[[maps]]
file = "{m.name}"
corner = "cut"
start = [0, 0]
goal = [29, 29]
[[planners]]
name = "aco"
params = {{ iterations = 40 }}
""")
    store = tmp_path / "r.sqlite"
    runner = subprocess.Popen([sys.executable, "-m", "planbench.cli", "run", str(spec), "--store", str(store), "--workers", "1", "--quiet"],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 120
    n = 0
    while time.time() < deadline and n < 8:
        time.sleep(0.05)
        if store.exists():
            try:
                with sqlite3.connect(store) as db:
                    n = db.execute("SELECT COUNT(*) FROM runs").fetchone()[0]
            except sqlite3.OperationalError:
                pass
    os.kill(runner.pid, signal.SIGKILL)
    runner.wait()
    with sqlite3.connect(store) as db:
        before = dict(db.execute("SELECT key, finished FROM runs").fetchall())
    assert 8 <= len(before) < 40, len(before)
    r = subprocess.run([sys.executable, "-m", "planbench.cli", "run", str(spec), "--store", str(store), "--workers", "2", "--quiet"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert f"{len(before)} already in" in r.stdout and f"{40 - len(before)} computed" in r.stdout
    with sqlite3.connect(store) as db:
        rows = db.execute("SELECT key, finished FROM runs").fetchall()
        seeds = sorted(s for (s,) in db.execute("SELECT seed FROM runs"))
    assert len(rows) == 40 and len({k for k, _ in rows}) == 40 and seeds == list(range(40))
    after = dict(rows)
    assert all(after[k] == t for k, t in before.items())  # finished runs were not recomputed


def test_faulty_plugins_recorded_and_campaign_carries_on(tmp_path, toy_site):
    m = _map(tmp_path, n=12, ratio=0.1)
    spec = _spec(tmp_path, f"""
[campaign]
name = "faults"
runs = 2
time_limit = 3
[[maps]]
file = "{m.name}"
start = [0, 0]
goal = [11, 11]
[[planners]]
name = "toy-raise"
[[planners]]
name = "toy-sleep"
[[planners]]
name = "toy-abort"
[[planners]]
name = "toy-cheat"
[[planners]]
name = "toy-bfs"
[[planners]]
name = "astar"
""")
    store = tmp_path / "f.sqlite"
    t0 = time.time()
    r = subprocess.run([sys.executable, "-m", "planbench.cli", "run", str(spec), "--store", str(store), "--workers", "2"],
                       capture_output=True, text=True, env=toy_env(toy_site))
    assert r.returncode == 0, r.stderr
    assert time.time() - t0 < 60
    df = load_runs(store)
    assert len(df) == 12
    by = {lab: g for lab, g in df.groupby("label")}
    assert set(by["toy-raise"]["status"]) == {"error"}
    assert all("RuntimeError: toy planner failure on seed" in x for x in by["toy-raise"]["reason"])
    assert set(by["toy-sleep"]["status"]) == {"timeout"} and all("3 s time limit" in x for x in by["toy-sleep"]["reason"])
    assert set(by["toy-abort"]["status"]) == {"crashed"} and all("SIGABRT" in x for x in by["toy-abort"]["reason"])
    assert set(by["toy-cheat"]["status"]) == {"invalid"} and all("hits an obstacle" in x for x in by["toy-cheat"]["reason"])
    assert by["toy-bfs"]["valid"].all() and by["astar"]["valid"].all()
    assert "8 failed or invalid" in r.stdout


@pytest.mark.parametrize(
    "body, needle",
    [
        ('[campaign]\nnmae = "x"\n', "unknown key 'nmae'"),
        ('[[maps]]\nfile = "missing.txt"\nstart = [0, 0]\ngoal = [1, 1]\n[[planners]]\nname = "astar"\n', "not found"),
        ('[campaign]\nruns = "many"\n[[maps]]\nfile = "m20.txt"\nstart = [0,0]\ngoal=[1,1]\n[[planners]]\nname="astar"\n', "runs must be int"),
        ('[[maps]]\nfile = "m20.txt"\nstart = [0,0]\ngoal=[1,1]\n[[planners]]\nname="nosuch"\n', "unknown planner 'nosuch'"),
        ('[[maps]]\nfile = "m20.txt"\nstart = [0,0]\ngoal=[1,1]\n[[planners]]\nname="aco"\nparams={antz=3}\n', "unknown parameter 'antz'"),
        ('[[maps]]\nfile = "m20.txt"\nstart = [0,0]\ngoal=[1,1]\n[[planners]]\nname="aco"\nparams={ants="x"}\n', "'ants' expects int"),
        ('[[maps]]\nfile = "m20.txt"\nstart = [0]\ngoal=[1,1]\n[[planners]]\nname="aco"\n', "start must be [x, y]"),
        ('[[maps]]\nfile = "m20.txt"\ncorner = "sometimes"\nstart = [0,0]\ngoal=[1,1]\n[[planners]]\nname="aco"\n', "corner must be one of"),
        ("this is not toml", "not valid TOML"),
    ],
)
def test_malformed_spec_fails_before_any_run(tmp_path, body, needle):
    _map(tmp_path)
    spec = _spec(tmp_path, body)
    store = tmp_path / "never.sqlite"
    r = subprocess.run([sys.executable, "-m", "planbench.cli", "run", str(spec), "--store", str(store)], capture_output=True, text=True)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0] and "Traceback" not in r.stderr
    assert not store.exists()


def test_scen_selection_and_results_csv(tmp_path):
    from tests.conftest import shared_map

    scen = shared_map("movingai/random-32-32-20-random-1.scen")
    spec = _spec(tmp_path, f"""
[campaign]
name = "scen"
[[maps]]
scen = "{scen}"
buckets = [3, 4]
every = 2
limit = 5
[[planners]]
name = "astar"
""")
    store = tmp_path / "scen.sqlite"
    reg = registry()
    run_campaign(load_spec(spec, reg), store, SerialExecutor(), reg, quiet=True)
    df = load_runs(store)
    assert len(df) == 5 and (df["length"] - df["optimum"]).abs().max() < 1e-9
    r = subprocess.run([sys.executable, "-m", "planbench.cli", "results", str(store), "--csv"], capture_output=True, text=True)
    head = r.stdout.splitlines()[0].split(",")
    for col in ("map", "planner", "label", "runs", "success_rate", "best_length", "mean_length", "mean_turns",
                "mean_convergence_generation", "std_length", "gap_to_optimum", "median_time_s"):
        assert col in head
    with Store(store) as s:
        assert "buckets = [3, 4]" in s.spec_of("scen")


def test_annotated_example_spec_is_valid_and_expands_as_documented(tmp_path):
    reg = registry()  # the example's scenario is the project's own maps/movingai/map3.scen: no ../shared needed
    spec = load_spec(Path(__file__).resolve().parents[1] / "reports" / "example.toml", reg)
    tasks = expand(spec, reg, optimum)
    by_planner = {}
    for t in tasks:
        by_planner.setdefault(t.planner, set()).add(t.seed)
    problems = {t.problem().label for t in tasks}
    # Map-1 plus 2 scenario lines: buckets 9 and 13 hold lines 1, 2, 3, 5, 7; every 2nd gives 1, 3, 7; the first 2
    assert problems == {"Map-1", "map3-scen#1", "map3-scen#3"}
    assert by_planner["astar"] == {100}  # runs = 1 on the planner entry
    assert by_planner["nms-eaco"] == set(range(100, 105)) and by_planner["ompl-bitstar"] == set(range(100, 103))
    assert len(tasks) == 3 * (1 + 5 + 3)


_FORKED_PROBE = """
import sys
from planbench import registry
from planbench.harness import DaskExecutor, executors, load_spec, run_campaign
from planbench.harness.sandbox import Sandbox

started, original = [], Sandbox.start

def start(self):
    running = self.proc is not None and self.proc.poll() is None
    original(self)
    if not running:
        started.append(bool(self.hello.get("forked")))

Sandbox.start = start
reg = registry()
run_campaign(load_spec(sys.argv[1], reg), sys.argv[2], DaskExecutor("local", 2), reg, quiet=True)
print(started, len(executors._spare), len(executors._opened))
"""


def test_dask_local_workers_use_sandboxes_forked_before_the_cluster(tmp_path):
    """The local cluster's worker threads take sandboxes forked from the single-threaded campaign (as the pool's),
    not fresh interpreters started once Dask's threads exist; the same runs as serial. In a process of its own, as
    a user's `planbench run --dask local` (a cluster leaves a thread behind in the process that ran it)."""
    spec_file = _campaign(tmp_path, runs=2)
    r = subprocess.run([sys.executable, "-c", _FORKED_PROBE, str(spec_file), str(tmp_path / "dask.sqlite")],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert r.stdout.split("\n")[-2] == "[True, True] 0 0"
    reg = registry()
    from planbench.harness import load_spec, run_campaign

    run_campaign(load_spec(spec_file, reg), tmp_path / "serial.sqlite", SerialExecutor(), reg, quiet=True)
    assert _by_key(tmp_path / "dask.sqlite") == _by_key(tmp_path / "serial.sqlite")


def test_dask_chunks_shrink_to_single_tasks_at_the_end():
    from planbench.harness.executors import chunks

    sizes = [len(c) for c in chunks(list(range(240)), 2)]
    assert sum(sizes) == 240 and max(sizes) == 16 and sizes[-8:] == [1] * 8
    assert sizes == sorted(sizes, reverse=True)
    assert [len(c) for c in chunks(list(range(3)), 2)] == [1, 1, 1]


def test_local_cluster_runs_no_dask_monitors_its_sandboxes_make_moot():
    """The embedded cluster's workers only wait on their sandboxes: no statistical profiler, no memory monitor (it
    would pause this very process for its size), a 1-s event-loop tick instead of 20 ms; a user's own Dask
    configuration is left as it was."""
    import dask
    from dask.distributed import Client

    from planbench.harness.executors import local_cluster

    before = dask.config.get("distributed.admin.tick.interval")
    with local_cluster(2) as cluster, Client(cluster) as client:
        workers = list(cluster.workers.values())
        assert len(workers) == len(client.scheduler_info()["workers"]) == 2
        for w in workers:
            assert "profile" not in w.periodic_callbacks and "memory_monitor" not in w.periodic_callbacks
            assert w.periodic_callbacks["tick"].callback_time == 1000
            assert w.memory_manager.memory_limit is None
        assert cluster.scheduler.periodic_callbacks["tick"].callback_time == 1000
    assert dask.config.get("distributed.admin.tick.interval") == before
