"""Issue 30's third adversarial pass, the cases outside the explorer: values, summaries, exports, stores and Dask.

Each case was seen by hand first (the issue lists it); each test fails on the code before its fix."""
from __future__ import annotations

import json
import os
import re
import signal
import socket
import sqlite3
import stat
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tests.conftest import toy_env

BIN = Path(sys.executable).parent
OPEN_MAP = "00000\n01110\n00000\n"
BASIC = """[campaign]
name = "poor"
runs = {runs}
time_limit = 60
{campaign}
[[experiments]]
name = {experiment}
  [[experiments.maps]]
  file = "m.txt"
  start = [0, 0]
  goal = [4, 2]
  [[experiments.planners]]
  name = "{planner}"
  label = {label}
  params = {params}
"""


def _cli(*args, env=None, timeout=300, cwd=None):
    return subprocess.run([str(BIN / "planbench"), *map(str, args)], capture_output=True, text=True, env=env,
                          timeout=timeout, cwd=cwd)


def _error_line(r) -> str:
    """Exit 2 with one line on stderr (the toy's import chatter aside), no traceback."""
    assert r.returncode == 2, (r.returncode, r.stdout[-2000:], r.stderr[-2000:])
    lines = [ln for ln in r.stderr.splitlines() if ln.strip() and not ln.startswith("planbench_toy.noisy")]
    assert len(lines) == 1 and lines[0].startswith("planbench: error:") and "Traceback" not in r.stderr, r.stderr[-2000:]
    return lines[0]


def _spec(tmp_path: Path, *, runs: int = 1, campaign: str = "", experiment: str = '"e"', planner: str = "astar",
          label: str = '"A"', params: str = "{}") -> Path:
    (tmp_path / "m.txt").write_text(OPEN_MAP)
    f = tmp_path / "spec.toml"
    f.write_text(BASIC.format(runs=runs, campaign=campaign, experiment=experiment, planner=planner, label=label,
                              params=params))
    return f


def _count(store: Path) -> int:
    with sqlite3.connect(store) as db:
        return db.execute("SELECT COUNT(*) FROM runs").fetchone()[0]


# --- spec and CLI values ----------------------------------------------------------------------------------------

@pytest.mark.parametrize("value", ["1e300", "1e16", "-20000"])
def test_plan_refuses_a_heading_a_spec_refuses(tmp_path, value):
    (tmp_path / "m.txt").write_text(OPEN_MAP)
    line = _error_line(_cli("plan", tmp_path / "m.txt", "--start", "0,0", "--goal", "4,2", f"--start-heading={value}"))
    assert "not a usable angle" in line and "10000" in line


def test_plan_wraps_a_large_heading_for_planner_and_referee_alike(tmp_path):
    (tmp_path / "m.txt").write_text("0" * 12 + "\n" + ("0" * 12 + "\n") * 8)
    goal = 7.0 + 2 * 3.141592653589793 * 100  # 100 turns and 7 rad: 7 - 2 pi = 0.7168 rad once wrapped
    r = _cli("plan", tmp_path / "m.txt", "--start", "1,4", "--goal", "10,4", "--planner", "hybrid-astar",
             "--goal-heading", repr(goal), "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["valid"], out["reason"]


def test_campaign_start_heading_error_names_the_campaign_table(tmp_path):
    line = _error_line(_cli("run", _spec(tmp_path, campaign="start_heading = 1e16"), "--store", tmp_path / "s.sqlite"))
    assert "[campaign]" in line and "[[experiments]]" not in line


def test_a_long_label_is_named_not_echoed(tmp_path):
    label = json.dumps(" " + "a" * 10_000)
    line = _error_line(_cli("run", _spec(tmp_path, label=label), "--store", tmp_path / "s.sqlite"))
    assert len(line) < 400 and "10001 characters" in line


def test_an_empty_experiment_name_is_refused_like_a_label(tmp_path):
    line = _error_line(_cli("run", _spec(tmp_path, experiment='""'), "--store", tmp_path / "s.sqlite"))
    assert "name ''" in line and "is empty" in line


@pytest.mark.parametrize("where", ["spec", "plan"])
def test_a_memory_limit_below_what_a_run_needs_is_refused(tmp_path, where):
    if where == "spec":
        r = _cli("run", _spec(tmp_path, campaign="memory_limit = 1"), "--store", tmp_path / "s.sqlite")
    else:
        (tmp_path / "m.txt").write_text(OPEN_MAP)
        r = _cli("plan", tmp_path / "m.txt", "--start", "0,0", "--goal", "4,2", "--memory-limit", "1")
    line = _error_line(r)
    assert "16" in line and "MiB" in line
    assert not (tmp_path / "s.sqlite").exists()


def test_a_scen_of_another_version_is_refused(tmp_path):
    (tmp_path / "m.map").write_text("type octile\nheight 3\nwidth 5\nmap\n.....\n.@@@.\n.....\n")
    (tmp_path / "m.scen").write_text("version 99\n0\tm.map\t5\t3\t0\t0\t4\t2\t4.82842712\n")
    line = _error_line(_cli("check-map", tmp_path / "m.scen"))
    assert "version 99" in line and "version 1" in line
    (tmp_path / "m.scen").write_text("version 1.0\n0\tm.map\t5\t3\t0\t0\t4\t2\t4.82842712\n")
    assert _cli("check-map", tmp_path / "m.scen").returncode == 0


# --- what `run` prints ------------------------------------------------------------------------------------------

LOUD = '''
import planbench as pb


class Loud(pb.Planner):
    """Fails with a 10 MB message."""

    name = "loud"

    def warm_up(self):
        pass

    def plan(self, problem, *, seed=0, budget=None):
        raise RuntimeError("x" * 10_000_000)


@pb.hookimpl
def register_planners(register):
    register(Loud)
'''


def _site(tmp_path: Path, name: str, source: str) -> Path:
    site = tmp_path / "site"
    (site / name).mkdir(parents=True)
    (site / name / "__init__.py").write_text(source)
    dist = site / f"{name}-0.1.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {name.replace('_', '-')}\nVersion: 0.1\n")
    (dist / "entry_points.txt").write_text(f"[planbench]\n{name} = {name}\n")
    return site


def test_a_ten_megabyte_failure_is_summarised_in_one_short_line(tmp_path):
    env = dict(os.environ, PYTHONPATH=str(_site(tmp_path, "loud_plugin", LOUD)))
    r = _cli("run", _spec(tmp_path, planner="loud", runs=2), "--store", tmp_path / "s.sqlite", "--workers", "1",
             "--quiet", env=env)
    assert r.returncode == 0, r.stderr[-2000:]
    assert len(r.stdout) + len(r.stderr) < 3000
    said = re.search(r"\.\.\. \((\d+) characters in all\)", r.stdout)  # the 10**7 x's are counted, not printed
    assert said and 10_000_000 < int(said.group(1)) < 10_000_200


@pytest.fixture
def toy(toy_site):
    return toy_env(toy_site)


def test_a_plain_rerun_counts_the_stored_failures(tmp_path, toy):
    spec = _spec(tmp_path, planner="toy-raise", runs=3)
    store = tmp_path / "s.sqlite"
    first = _cli("run", spec, "--store", store, "--workers", "1", "--quiet", env=toy)
    assert first.returncode == 0 and "3 failed or invalid" in first.stdout, first.stdout
    again = _cli("run", spec, "--store", store, "--workers", "1", "--quiet", env=toy)
    assert again.returncode == 0
    assert "0 computed" in again.stdout and "the store holds 3 failed or invalid runs of it (3 error)" in again.stdout


# --- the store: one writer, no lock file left ---------------------------------------------------------------------

def test_no_lock_file_is_left_once_a_run_ends(tmp_path):
    store = tmp_path / "s.sqlite"
    r = _cli("run", _spec(tmp_path), "--store", store, "--serial", "--quiet")
    assert r.returncode == 0, r.stderr
    assert _count(store) == 1 and not (tmp_path / "s.sqlite.lock").exists()
    with sqlite3.connect(store) as db:
        assert db.execute("SELECT COUNT(*) FROM writers").fetchone()[0] == 0  # the writer's claim is gone too


def test_the_store_refuses_a_second_writer_whose_lock_file_was_deleted(tmp_path, toy):
    spec = _spec(tmp_path, planner="toy-sleep", params="{ seconds = 60.0 }", runs=2)
    store = tmp_path / "s.sqlite"
    first = subprocess.Popen([str(BIN / "planbench"), "run", str(spec), "--store", str(store), "--workers", "1", "--quiet"],
                             env=toy, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        for _ in range(1200):  # polls for the claim, not a time assertion
            try:
                with sqlite3.connect(store) as db:
                    if db.execute("SELECT COUNT(*) FROM writers").fetchone()[0]:
                        break
            except sqlite3.DatabaseError:
                pass
            time.sleep(0.1)
        (tmp_path / "s.sqlite.lock").unlink()  # what a clean-up script might do
        line = _error_line(_cli("run", spec, "--store", store, "--workers", "1", "--quiet", env=toy))
        assert "busy" in line and f"process {first.pid}" in line
    finally:
        os.kill(first.pid, signal.SIGKILL)
        first.wait()
    assert _count(store) == 0
    ok = _cli("run", _spec(tmp_path), "--store", store, "--serial", "--quiet")  # a killed writer's claim is stale
    assert ok.returncode == 0, ok.stderr


# --- export ompl and new-plugin -----------------------------------------------------------------------------------

def _two_entry_store(tmp_path: Path) -> Path:
    (tmp_path / "m.txt").write_text(OPEN_MAP)
    spec = tmp_path / "two.toml"
    spec.write_text('[campaign]\nname = "two"\nruns = 1\nrobot_radius = 0.2\n[[maps]]\nfile = "m.txt"\nstart = [0, 0]\n'
                    'goal = [4, 0]\n[[planners]]\nname = "astar"\nlabel = "A*"\n[[planners]]\nname = "thetastar"\n'
                    'label = "Theta*"\nruns = 3\n')
    store = tmp_path / "two.sqlite"
    r = _cli("run", spec, "--store", store, "--serial", "--quiet")
    assert r.returncode == 0, r.stderr
    return store


def test_export_ompl_keeps_the_task_and_the_umask(tmp_path):
    store = _two_entry_store(tmp_path)
    old = os.umask(0o022)
    try:
        r = _cli("export", "ompl", store, "-o", tmp_path / "run.log")
    finally:
        os.umask(old)
    assert r.returncode == 0, r.stderr
    log = tmp_path / "run.log"
    assert stat.S_IMODE(log.stat().st_mode) == 0o644
    text = log.read_text()
    blocks = text.split("<<<|\n")
    setup, cpuinfo = blocks[1].split("|>>>")[0], blocks[2].split("|>>>")[0]
    assert "robot: disc of radius 0.2 cells" in setup and "runs per planner: A* 1, Theta* 3" in setup
    assert "cores" in cpuinfo and cpuinfo.strip()
    assert "3 runs per planner" in text
    db = tmp_path / "arena.db"
    s = subprocess.run([str(BIN / "ompl_benchmark_statistics"), "-d", str(db), str(log)], capture_output=True, text=True)
    assert s.returncode == 0, s.stderr + s.stdout
    with sqlite3.connect(db) as con:
        (cpu,) = con.execute("SELECT cpuinfo FROM experiments").fetchone()
    assert "cores" in cpu


def test_export_ompl_refuses_a_device(tmp_path):
    store = _two_entry_store(tmp_path)
    line = _error_line(_cli("export", "ompl", store, "-o", "/dev/null"))
    assert "not a regular file" in line
    assert not list(Path("/dev").glob("null.*.log"))


def test_new_plugin_says_what_a_dangling_link_is(tmp_path):
    (tmp_path / "link").symlink_to(tmp_path / "missing")
    line = _error_line(_cli("new-plugin", "my-planner", "-o", tmp_path / "link"))
    assert "symbolic link" in line and "missing" in line and "File exists" not in line
    r = _cli("new-plugin", "my-planner", "-o", f"{tmp_path / 'fresh'}/")
    assert r.returncode == 0 and "//" not in r.stdout.splitlines()[0], r.stdout


# --- Dask against a real scheduler ---------------------------------------------------------------------------------

def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _wait_port(port: int, seconds: float = 120.0) -> None:
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        with socket.socket() as s:
            if s.connect_ex(("127.0.0.1", port)) == 0:
                return
        time.sleep(0.2)
    raise AssertionError(f"nothing listens on {port}")


def test_a_killed_scheduler_keeps_the_finished_runs_and_prints_one_line(tmp_path, toy):
    port = _free_port()
    addr = f"tcp://127.0.0.1:{port}"
    dask = str(BIN / "dask")
    sched = subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"], env=toy,
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    worker = None
    try:
        _wait_port(port)
        worker = subprocess.Popen([dask, "worker", addr, "--nthreads", "1", "--no-dashboard", "--host", "127.0.0.1"],
                                  env=toy, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        spec = _spec(tmp_path, planner="toy-sleep", params="{ seconds = 1.0 }", runs=30)
        store = tmp_path / "s.sqlite"
        run = subprocess.Popen([str(BIN / "planbench"), "run", str(spec), "--store", str(store), "--dask", addr],
                               env=toy, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        for _ in range(3000):  # polls for stored runs, not a time assertion
            try:
                if _count(store) >= 2:
                    break
            except sqlite3.DatabaseError:
                pass
            time.sleep(0.1)
        sched.kill()
        out, err = run.communicate(timeout=120)
    finally:
        for p in (worker, sched):
            if p is not None and p.poll() is None:
                p.kill()
                p.wait()
    assert run.returncode == 2
    assert "Traceback" not in err and "distributed." not in err, err
    lines = [ln for ln in err.splitlines() if ln.strip() and not ln.startswith(("planbench_toy.noisy", "poor "))]
    assert lines[0].startswith("dask: scheduler") and lines[0].endswith("no dashboard"), lines
    assert len(lines) == 2 and lines[1].startswith("planbench: error: a Dask task failed"), lines
    assert 2 <= _count(store) < 30  # each run came back as it finished: those are kept


# --- the report ---------------------------------------------------------------------------------------------------

def test_report_md_takes_a_failing_labels_html_literally_and_refuses_an_unknown_show(tmp_path, toy):
    (tmp_path / "m.txt").write_text(OPEN_MAP)
    spec = tmp_path / "cheat.toml"
    spec.write_text('[campaign]\nname = "cheat"\nruns = 1\n[[maps]]\nfile = "m.txt"\nstart = [0, 0]\ngoal = [4, 2]\n'
                    '[[planners]]\nname = "astar"\nlabel = "A*"\n[[planners]]\nname = "toy-raise"\n'
                    'label = "cheat</script><script>alert(1)</script>"\n')
    store = tmp_path / "s.sqlite"
    assert _cli("run", spec, "--store", store, "--workers", "1", "--quiet", env=toy).returncode == 0
    r = _cli("report", store, "-o", tmp_path / "rep", env=toy)
    assert r.returncode == 0, r.stderr
    md = (tmp_path / "rep" / "report.md").read_text(encoding="utf-8")
    assert "No valid path on this problem: cheat&lt;/script&gt;&lt;script&gt;" in md
    assert "<script>" not in md and "</script>" not in md
    line = _error_line(_cli("report", store, "-o", tmp_path / "rep2", "--show", "nosuch", env=toy))
    assert "--show 'nosuch'" in line and "its entries: m " in line
    assert not (tmp_path / "rep2").exists()
