"""The second adversarial pass: every case reproduced against the real CLI, store and processes, and checked fixed."""
from __future__ import annotations

import json
import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest

from planbench.cli import main as cli_main
from tests.conftest import toy_env

# --- process and harness cases ---------------------------------------------------------------------

OPEN_MAP = "00000\n01110\n00000\n"


def _cli(*args, env=None, timeout=180):
    return subprocess.run([sys.executable, "-m", "planbench.cli", *map(str, args)], capture_output=True, text=True,
                          env=env, timeout=timeout)


def _error_line(r) -> str:
    """Exit 2 with one line on stderr (the toy's import chatter aside), no traceback."""
    assert r.returncode == 2, (r.returncode, r.stdout, r.stderr)
    lines = [ln for ln in r.stderr.splitlines() if ln.strip() and not ln.startswith("planbench_toy.noisy")]
    assert len(lines) == 1 and lines[0].startswith("planbench: error:") and "Traceback" not in r.stderr, r.stderr
    return lines[0]


def _in_process(capsys, *args) -> str:
    try:
        rc = cli_main([str(a) for a in args])
    except SystemExit as exc:
        rc = exc.code
    lines = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert rc == 2 and len(lines) == 1 and lines[0].startswith("planbench: error:"), (rc, lines)
    return lines[0]


def _spec(tmp_path: Path, planners: list[tuple[str, dict]], *, campaign: str = "", runs: int = 1) -> Path:
    (tmp_path / "m.txt").write_text(OPEN_MAP)
    body = [f'[campaign]\nname = "adv"\nruns = {runs}\n{campaign}\n', '[[maps]]\nfile = "m.txt"\nstart = [0, 0]\ngoal = [4, 2]\n']
    for i, (planner, params) in enumerate(planners):
        ps = ", ".join(f"{k} = {json.dumps(v)}" for k, v in params.items())
        body.append(f'[[planners]]\nname = "{planner}"\nlabel = "P{i}"\nparams = {{ {ps} }}\n')
    f = tmp_path / "spec.toml"
    f.write_text("\n".join(body))
    return f


def _rows(store: Path, cols: str = "label, seed, status, valid, reason") -> list[tuple]:
    with sqlite3.connect(store) as db:
        return db.execute(f"SELECT {cols} FROM runs ORDER BY label, seed").fetchall()


def _alive(pid: int) -> bool:
    try:
        state = (Path("/proc") / str(pid) / "stat").read_text().rsplit(")", 1)[-1].split()[0]
    except OSError:
        return False
    return state != "Z"


def _pids(f: Path) -> list[int]:
    return [int(x) for x in f.read_text().split()] if f.exists() else []


def _plan(m: Path, planner: str, *extra, env=None, timeout=180):
    return _cli("plan", m, "--start", "0,0", "--goal", "4,2", "--planner", planner, "--json", *extra, env=env, timeout=timeout)


# Broken 1 and Poor: a time limit the OS cannot hold hung `run --workers 1` for ever; now one line, before any run.
@pytest.mark.parametrize("limit", ["3000000", "1e8", "1e308"])
def test_huge_time_limit_in_a_spec_is_one_line_not_a_hang(tmp_path, limit):
    spec = _spec(tmp_path, [("astar", {})], campaign=f"time_limit = {limit}")
    line = _error_line(_cli("run", spec, "--workers", "1", "--quiet", timeout=120))
    assert "time_limit" in line and "1e+06" in line
    assert not (tmp_path / "spec.sqlite").exists()


@pytest.mark.parametrize("opt, value, needle", [("--time-limit", "3e6", "1e+06 s"), ("--time-limit", "1e308", "1e+06 s"),
                                                ("--memory-limit", "abc", "number of MiB"),
                                                ("--memory-limit", "1e300", "MiB")])
def test_plan_limits_out_of_range_are_one_line(capsys, tmp_path, opt, value, needle):
    m = tmp_path / "m.txt"
    m.write_text(OPEN_MAP)
    line = _in_process(capsys, "plan", m, "--start", "0,0", "--goal", "4,2", "--planner", "astar", opt, value)
    assert needle in line and "seconds" not in line.split(opt)[-1].replace("1e+06 s", "")


def test_sandbox_waits_never_overflow():
    """The harness API bounds what a caller passes too: a limit of 1e308 s is a wait, not an OverflowError."""
    from planbench.harness.sandbox import _read_exact

    r, w = os.pipe()
    os.write(w, b"abc")
    try:
        assert _read_exact(r, 3, time.monotonic() + 1e308) == b"abc"
    finally:
        os.close(r)
        os.close(w)


# Broken 2: a metric plugin's failure is that metric's: recorded, the run kept, the campaign going on.
@pytest.mark.parametrize("how, needle", [("sleep", "killed after 2 s"), ("raise", "toy metric failure"), ("lots", "not a number"),
                                         ("huge", "too large"), ("exit", "exit status 3")])
def test_a_failing_metric_is_recorded_and_the_campaign_goes_on(toy_site, tmp_path, how, needle):
    spec = _spec(tmp_path, [("toy-bfs", {})], campaign="time_limit = 2", runs=2)
    r = _cli("run", spec, "--workers", "1", "--quiet", env=dict(toy_env(toy_site), TOY_METRIC=how))
    assert r.returncode == 0 and "2 runs" in r.stdout and "0 failed" in r.stdout, (r.stdout, r.stderr)
    assert "metric 'toy-bad' failed on 2 runs" in r.stdout and needle in r.stdout
    rows = _rows(tmp_path / "spec.sqlite", "status, valid, length, info")
    assert [x[:3] for x in rows] == [("solved", 1, pytest.approx(6.0))] * 2
    for row in rows:
        info = json.loads(row[3])
        assert needle in info["metric_error:toy-bad"] and "metric_error:toy-good" not in info


def test_a_sleeping_metric_does_not_hang_plan(toy_site, tmp_path):
    m = tmp_path / "m.txt"
    m.write_text(OPEN_MAP)
    r = _plan(m, "toy-bfs", "--time-limit", "3", env=dict(toy_env(toy_site), TOY_METRIC="sleep"), timeout=120)
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["valid"] and out["metrics"]["toy-good"] == 7.0 and out["metrics"]["toy-bad"] is None


# Broken 3: what a worker hands back is bounded; the parent's memory stays bounded under a memory_limit.
def test_a_huge_legal_path_is_invalid_and_the_parent_stays_small(toy_site, tmp_path):
    m = tmp_path / "m.txt"
    m.write_text(OPEN_MAP)
    code = ("import resource, sys\nfrom planbench.cli import main\n"
            "rc = main(sys.argv[1:])\n"
            "print('MAXRSS', resource.getrusage(resource.RUSAGE_SELF).ru_maxrss, file=sys.stderr)\nsys.exit(rc)\n")
    r = subprocess.run([sys.executable, "-c", code, "plan", str(m), "--start", "0,0", "--goal", "4,2", "--planner", "toy-bounce",
                        "--memory-limit", "300", "--json"], capture_output=True, text=True, env=toy_env(toy_site), timeout=300)
    out = json.loads(r.stdout)
    assert r.returncode == 1 and out["status"] in ("invalid", "memory") and out["path"] is None, out
    if out["status"] == "invalid":
        assert "250000" in out["reason"]
    maxrss_mib = int(r.stderr.split("MAXRSS")[-1].split()[0]) / 1024
    assert maxrss_mib < 700, maxrss_mib  # 2.33 GB before the bound


def test_reply_bytes_and_path_points_are_bounded():
    from planbench.evaluate import RunOutcome
    from planbench.harness.sandbox import MAX_PATH_POINTS, bound_outcome

    ok = {"key": "k", "outcome": RunOutcome("solved", True, "", path=[[0, 0]] * MAX_PATH_POINTS)}
    assert bound_outcome(ok) is ok
    big = bound_outcome({"key": "k", "outcome": RunOutcome("solved", True, "", path=[[0, 0]] * (MAX_PATH_POINTS + 1))})
    assert big["status"] == "invalid" and "outcome" not in big and str(MAX_PATH_POINTS + 1) in big["reason"]


# Broken 4 and Process behaviour: every process a run started dies with it: setsid, double forks, successful runs.
@pytest.mark.parametrize("planner, seconds, status", [("toy-setsid", 100.0, "timeout"), ("toy-setsid", 0.0, "solved"),
                                                      ("toy-doublefork", 0.0, "solved")])
def test_plan_leaves_no_process_behind(toy_site, tmp_path, planner, seconds, status):
    m = tmp_path / "m.txt"
    m.write_text(OPEN_MAP)
    pidfile = tmp_path / "pids"
    r = _plan(m, planner, "--param", f"seconds={seconds}", "--time-limit", "5",
              env=dict(toy_env(toy_site), TOY_SPAWN_PIDFILE=str(pidfile)))
    assert json.loads(r.stdout)["status"] == status, r.stderr
    pids = _pids(pidfile)
    assert len(pids) == (3 if planner == "toy-setsid" else 1)
    assert [p for p in pids if _alive(p)] == []


def test_campaign_leaves_no_process_behind(toy_site, tmp_path):
    pidfile = tmp_path / "pids"
    spec = _spec(tmp_path, [("toy-setsid", {"seconds": 100.0}), ("toy-setsid", {"seconds": 0.0}), ("toy-doublefork", {})],
                 campaign="time_limit = 3", runs=2)
    r = _cli("run", spec, "--workers", "2", "--quiet", env=dict(toy_env(toy_site), TOY_SPAWN_PIDFILE=str(pidfile)))
    assert r.returncode == 0 and "2 timeout" in r.stdout, (r.stdout, r.stderr)
    pids = _pids(pidfile)
    assert len(pids) == 2 * 3 + 2 * 3 + 2
    assert [p for p in pids if _alive(p)] == []


# Broken 8: warm-up runs outside the run's time limit (a 2 s planner under a 3 s limit timed out on every run).
def test_warm_up_is_not_charged_to_the_time_limit(toy_site, tmp_path):
    spec = _spec(tmp_path, [("toy-slowwarm", {"seconds": 2.0})], campaign="time_limit = 3.5", runs=2)
    r = _cli("run", spec, "--workers", "1", "--quiet", env=toy_env(toy_site))
    assert r.returncode == 0, r.stderr
    assert [x[2] for x in _rows(tmp_path / "spec.sqlite")] == ["solved", "solved"], r.stdout


# Process behaviour: --serial says it enforces no limits, and a plugin's os._exit(0) no longer ends it silently.
def test_serial_survives_os_exit_and_says_it_has_no_limits(toy_site, tmp_path):
    spec = _spec(tmp_path, [("toy-exit", {}), ("toy-bfs", {})])
    r = _cli("run", spec, "--serial", "--quiet", env=toy_env(toy_site))
    assert r.returncode == 0 and "2 runs" in r.stdout and "1 failed" in r.stdout, (r.stdout, r.stderr)
    rows = _rows(tmp_path / "spec.sqlite")
    assert [x[2] for x in rows] == ["error", "solved"] and "os._exit(0)" in rows[0][4]
    help_text = _cli("run", "--help").stdout
    assert "time_limit and memory_limit are NOT enforced" in " ".join(help_text.split())


# Process behaviour: two concurrent runs of one store no longer each compute every run; the second is told it is busy.
def test_a_second_run_on_a_busy_store_is_refused(toy_site, tmp_path):
    spec = _spec(tmp_path, [("toy-sleep", {"seconds": 60.0})], campaign="time_limit = 120", runs=2)
    env = toy_env(toy_site)
    first = subprocess.Popen([sys.executable, "-m", "planbench.cli", "run", str(spec), "--workers", "1", "--quiet"], env=env,
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        lock = tmp_path / "spec.sqlite.lock"
        for _ in range(1200):  # polls, not a time assertion
            if lock.exists() and lock.read_text().startswith("pid"):
                break
            time.sleep(0.1)
        line = _error_line(_cli("run", spec, "--workers", "1", "--quiet", env=env))
        assert "busy" in line and f"pid {first.pid}" in line
    finally:
        os.kill(first.pid, signal.SIGKILL)
        first.wait()
    with sqlite3.connect(tmp_path / "spec.sqlite") as db:
        assert db.execute("SELECT COUNT(*) FROM runs").fetchone()[0] == 0
    from planbench.harness.store import store_lock

    with store_lock(tmp_path / "spec.sqlite"):  # the kernel released the killed run's lock: no stale claim
        assert (tmp_path / "spec.sqlite.lock").read_text() == f"pid {os.getpid()}"


# Issue 20: the sandbox does not start from nothing: `plan`'s child and pool workers reuse the parent's imports.
def test_plan_child_and_pool_workers_do_not_import_the_plugins_again(toy_site, tmp_path):
    log = tmp_path / "imports"
    env = dict(toy_env(toy_site), TOY_IMPORT_LOG=str(log))
    m = tmp_path / "m.txt"
    m.write_text(OPEN_MAP)
    r = _plan(m, "toy-bfs", env=env)
    assert r.returncode == 0 and json.loads(r.stdout)["valid"], r.stderr
    assert len(_pids(log)) == 1  # the parent's import only: the child is a fork that already holds the registry
    log.unlink()
    spec = _spec(tmp_path, [("toy-bfs", {})], runs=4)
    r = _cli("run", spec, "--workers", "2", "--quiet", env=env)
    assert r.returncode == 0 and "0 failed" in r.stdout, r.stderr
    assert len(_pids(log)) == 1
    log.unlink()
    r = _cli("run", spec, "--workers", "2", "--quiet", "--store", tmp_path / "b.sqlite", env=dict(env, PLANBENCH_SANDBOX_SPAWN="1"))
    assert r.returncode == 0 and len(_pids(log)) == 3  # fresh interpreters (the Dask route) import for themselves


def test_forked_sandbox_keeps_its_isolation(toy_site):
    """A forked child still leads its own process group, dies with its parent's pipe, and keeps stdout clean."""
    from planbench.harness.sandbox import Sandbox

    box = Sandbox(fork=True)
    try:
        box.start()
        assert box.hello["forked"] is True and os.getpgid(box.proc.pid) == box.proc.pid != os.getpgid(0)
        worker = box.hello["pid"]
        assert os.getpgid(worker) == box.proc.pid
    finally:
        box.close()
    assert not _alive(worker)
