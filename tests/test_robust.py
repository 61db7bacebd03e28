"""Issue 10: every failure a new user or an adversary found, reproduced and checked fixed.

Each test runs the real thing: the CLI in a subprocess where the process matters (exit status,
stdout, children), real SQLite files, a real TCP server on loopback, the pip-installed toy plugin.
"""
from __future__ import annotations

import hashlib
import json
import os
import signal
import socket
import sqlite3
import subprocess
import sys
import threading
import time
import uuid
from pathlib import Path

import numpy as np
import pytest

from planbench import generator_seed
from planbench.cli import main as cli_main
from tests.conftest import toy_env

OPEN_MAP = "00000\n01110\n00000\n"


def _cli(*args, env=None, cwd=None, timeout=120):
    return subprocess.run([sys.executable, "-m", "planbench.cli", *map(str, args)], capture_output=True, text=True,
                          env=env, cwd=cwd, timeout=timeout)


def _one_line_error(r) -> str:
    """The run failed the way a user error must: exit 2, one line on stderr, no traceback."""
    assert r.returncode == 2, (r.returncode, r.stdout, r.stderr)
    lines = [ln for ln in r.stderr.splitlines() if ln.strip() and not ln.startswith("planbench_toy.noisy")]  # the toy's own chatter
    assert len(lines) == 1 and lines[0].startswith("planbench: error:"), r.stderr
    assert "Traceback" not in r.stderr
    return lines[0]


def _in_process(capsys, *args) -> str:
    """The CLI in this process: exit 2 and one line on stderr."""
    try:
        rc = cli_main([str(a) for a in args])
    except SystemExit as exc:  # argparse's own usage errors
        rc = exc.code
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert rc == 2 and len(lines) == 1 and lines[0].startswith("planbench: error:"), (rc, err)
    return lines[0]


def _map(tmp_path: Path, text: str = OPEN_MAP, name: str = "m.txt") -> Path:
    f = tmp_path / name
    f.write_text(text)
    return f


def _spec(tmp_path: Path, planners: list[tuple[str, dict]], *, campaign: str = "", runs: int = 1, name="spec.toml") -> Path:
    m = _map(tmp_path)
    body = [f'[campaign]\nname = "robust"\nruns = {runs}\n{campaign}\n',
            f'[[maps]]\nfile = "{m.name}"\nstart = [0, 0]\ngoal = [4, 2]\n']
    for i, (planner, params) in enumerate(planners):
        ps = ", ".join(f"{k} = {json.dumps(v)}" for k, v in params.items())
        body.append(f'[[planners]]\nname = "{planner}"\nlabel = "P{i}"\nparams = {{ {ps} }}\n')
    f = tmp_path / name
    f.write_text("\n".join(body))
    return f


def _rows(store: Path) -> list[tuple]:
    with sqlite3.connect(store) as db:
        return db.execute("SELECT label, seed, status, valid, length, iterations, reason FROM runs ORDER BY label, seed").fetchall()


def _sha(p: Path) -> str:
    return hashlib.sha256(p.read_bytes()).hexdigest()


# --- plan: strict JSON, plugin output, exits, threads ------------------------------------------------

def _strict(text: str) -> dict:
    def refuse(const):
        raise AssertionError(f"not strict JSON: {const}")
    return json.loads(text, parse_constant=refuse)


def test_plan_json_is_strict_and_plugin_prints_go_to_stderr(toy_site, tmp_path):
    m = _map(tmp_path)
    r = _cli("plan", m, "--start", "0,0", "--goal", "4,2", "--planner", "toy-print", "--json", env=toy_env(toy_site))
    assert r.returncode == 0, r.stderr
    out = _strict(r.stdout)  # the noisy plugin printed at import and toy-print while planning
    assert out["valid"] and out["length"] == pytest.approx(6.0)
    assert "toy-print says hello" in r.stderr and "planbench_toy.noisy: imported" in r.stderr
    # A run without a solution has NaN convergence: null, not NaN.
    r = _cli("plan", m, "--start", "0,0", "--goal", "4,2", "--planner", "toy-failpath", "--json", env=toy_env(toy_site))
    out = _strict(r.stdout)
    assert r.returncode == 1 and out["convergence_generation"] is None and out["valid"] is False


def test_plugin_that_exits_is_an_error_never_exit_0(toy_site, tmp_path):
    m = _map(tmp_path)
    r = _cli("plan", m, "--start", "0,0", "--goal", "4,2", "--planner", "toy-exit", "--json", env=toy_env(toy_site))
    assert r.returncode == 1
    out = _strict(r.stdout)
    assert out["status"] == "crashed" and "exit status 0" in out["reason"]


def test_plugin_thread_does_not_keep_plan_alive(toy_site, tmp_path):
    m = _map(tmp_path)
    r = _cli("plan", m, "--start", "0,0", "--goal", "4,2", "--planner", "toy-thread", "--json", env=toy_env(toy_site), timeout=60)
    assert r.returncode == 0 and _strict(r.stdout)["valid"]


def test_base_exception_and_start_equals_goal(toy_site, tmp_path):
    m = _map(tmp_path)
    r = _cli("plan", m, "--start", "0,0", "--goal", "4,2", "--planner", "toy-base", "--json", env=toy_env(toy_site))
    out = _strict(r.stdout)
    assert r.returncode == 1 and out["status"] == "error" and "Custom" in out["reason"]
    for planner in ("aco", "nms-eaco"):
        r = _cli("plan", m, "--start", "0,0", "--goal", "0,0", "--planner", planner, "--json")
        assert r.returncode == 0, r.stderr
        out = _strict(r.stdout)
        assert out["valid"] and out["length"] == 0.0


def test_plan_memory_limit_gives_memory_status(toy_site, tmp_path):
    m = _map(tmp_path)
    r = _cli("plan", m, "--start", "0,0", "--goal", "4,2", "--planner", "toy-hog", "--param", "mib=8192",
             "--memory-limit", "256", "--json", env=toy_env(toy_site))
    out = _strict(r.stdout)
    assert r.returncode == 1 and out["status"] == "memory", out


# --- numbers at the edges ----------------------------------------------------------------------------

@pytest.mark.parametrize("extra", [
    ["--param", "alpha=nan"], ["--param", "alpha=inf"], ["--param", "beta=-inf"], ["--param", f"iterations={2**70}"],
    ["--budget", "nan"], ["--budget", "-1"], ["--budget", "inf"], ["--seed", str(2**63)], ["--seed", "-1"],
    ["--time-limit", "nan"], ["--plot", "no/such/folder/x.png"], ["--plot", "x.unknown"],
])
def test_plan_bad_values_one_line(capsys, tmp_path, extra):
    m = _map(tmp_path)
    _in_process(capsys, "plan", m, "--start", "0,0", "--goal", "4,2", "--planner", "aco", *extra)


def test_generator_seed_uses_the_whole_value():
    assert generator_seed(0) == 0 and generator_seed(2**32 - 1) == 2**32 - 1  # small seeds keep their streams
    big = [generator_seed(2**70), generator_seed(2**32), generator_seed(2**63 - 1), generator_seed(2**32 + 1)]
    assert len(set(big)) == 4 and all(0 <= s < 2**32 for s in big) and 0 not in big and 1 not in big
    assert generator_seed(2**31 - 2 + 5, 2**31 - 2) != 5  # OMPL's range: no wrap-around either


def test_big_seed_is_not_seed_zero(tmp_path):
    m = _map(tmp_path, "\n".join(["0" * 12] * 12) + "\n")
    paths = []
    for seed in (0, 2**32, 2**62):
        r = _cli("plan", m, "--start", "0,0", "--goal", "11,11", "--planner", "aco", "--corner", "cut", "--seed", seed,
                 "--param", "iterations=3", "--json")
        assert r.returncode in (0, 1), r.stderr
        paths.append(json.dumps(_strict(r.stdout)["path"]))
    assert paths[0] != paths[1] and paths[0] != paths[2]


@pytest.mark.parametrize("campaign, message", [
    ("time_limit = nan", "finite"), ("time_limit = inf", "finite"), ("budget = nan", "finite"), ("time_limit = -1", ">"),
    ("seed = 9223372036854775807\nruns = 2", "2**63"), (f"seed = {2**70}", "64-bit"), ("memory_limit = 0", ">"),
])
def test_spec_bad_numbers_refused_before_any_run(capsys, tmp_path, campaign, message):
    spec = _spec(tmp_path, [("astar", {})], campaign=campaign.replace("runs = 2", ""), runs=2 if "runs = 2" in campaign else 1)
    line = _in_process(capsys, "run", spec, "--serial", "--quiet")
    assert message in line
    assert not (tmp_path / "spec.sqlite").exists()


def test_spec_param_nan_refused(capsys, tmp_path):
    spec = _spec(tmp_path, [("aco", {"alpha": "nan"})])
    assert "finite" in _in_process(capsys, "run", spec, "--serial")


def test_largest_seed_runs_and_is_stored_exactly(tmp_path):
    spec = _spec(tmp_path, [("aco", {"iterations": 2})], campaign="seed = 9223372036854775807")
    r = _cli("run", spec, "--quiet", "--workers", "1")
    assert r.returncode == 0, r.stderr
    with sqlite3.connect(tmp_path / "spec.sqlite") as db:
        assert db.execute("SELECT seed FROM runs").fetchall() == [(2**63 - 1,)]
    r = _cli("run", spec, "--quiet", "--workers", "1")
    assert r.returncode == 0 and "1 already in" in r.stdout


@pytest.mark.parametrize("opt", [["--workers", "0"], ["--workers", "-3"], ["--dask", "garbage"], ["--dask", "tcp://127.0.0.1:99999"]])
def test_run_bad_options(capsys, tmp_path, opt):
    spec = _spec(tmp_path, [("astar", {})])
    _in_process(capsys, "run", spec, *opt)


def test_non_utf8_spec(capsys, tmp_path):
    f = tmp_path / "bad.toml"
    f.write_bytes(b'[campaign]\nname = "\xff\xfe"\n')
    assert "UTF-8" in _in_process(capsys, "run", f)


def test_dask_address_that_is_not_a_scheduler(tmp_path):
    """A TCP server that accepts and says nothing: one line within the connect timeout, no hang."""
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(4)
    port = srv.getsockname()[1]
    held = []
    stop = threading.Event()

    def accept():
        srv.settimeout(0.2)
        while not stop.is_set():
            try:
                held.append(srv.accept()[0])
            except OSError:
                pass

    th = threading.Thread(target=accept, daemon=True)
    th.start()
    try:
        spec = _spec(tmp_path, [("astar", {})])
        r = _cli("run", spec, "--dask", f"tcp://127.0.0.1:{port}", timeout=60)
        assert "not a Dask scheduler" in _one_line_error(r)
        assert not (tmp_path / "spec.sqlite").exists()
        r = _cli("run", spec, "--dask", "tcp://127.0.0.1:1", timeout=60)  # refused at once, nothing written either
        assert "Connection refused" in _one_line_error(r) and not (tmp_path / "spec.sqlite").exists()
    finally:
        stop.set()
        th.join()
        for c in held:
            c.close()
        srv.close()


# --- the parent measures again; what counts as solved ------------------------------------------------

def test_parent_recomputes_and_validity_rules(toy_site, tmp_path):
    spec = _spec(tmp_path, [("toy-bfs", {}), ("toy-tamper", {}), ("toy-nopath", {}), ("toy-failpath", {}), ("toy-bigint", {})])
    r = _cli("run", spec, "--quiet", "--workers", "1", env=toy_env(toy_site))
    assert r.returncode == 0, r.stderr
    rows = {row[0]: row for row in _rows(tmp_path / "spec.sqlite")}
    bfs_len = rows["P0"][4]
    assert bfs_len == pytest.approx(6.0)
    assert rows["P1"][2:5] == ("solved", 1, pytest.approx(bfs_len))  # the tampered worker metric (1.0) is not trusted
    assert rows["P2"][2:4] == ("invalid", 0) and "no path" in rows["P2"][6]
    assert rows["P3"][2:4] == ("failed", 0)  # a path with status 'failed' is no success
    assert rows["P4"][2:4] == ("invalid", 0) and "2**63" in rows["P4"][6]
    from planbench.harness import aggregate_table, load_runs

    agg = aggregate_table(load_runs(tmp_path / "spec.sqlite")).set_index("label")
    assert agg.loc["P3", "success_rate"] == 0.0 and agg.loc["P1", "mean_length"] == pytest.approx(bfs_len)
    assert "5 runs" in r.stdout and "3 failed" in r.stdout and "invalid" in r.stdout and "--retry-failed" in r.stdout
    r = _cli("run", spec, "--quiet", "--workers", "1", env=toy_env(toy_site))  # a rerun is not stopped by the big integer
    assert r.returncode == 0 and "5 already in" in r.stdout and "--retry-failed" in r.stdout


# --- retries -----------------------------------------------------------------------------------------

def test_retry_failed_turns_timeouts_into_solved_runs(toy_site, tmp_path):
    spec = _spec(tmp_path, [("toy-sleep", {"seconds": 3.0}), ("toy-bfs", {})], campaign="time_limit = 1.5", runs=2)
    env = toy_env(toy_site)
    r = _cli("run", spec, "--quiet", "--workers", "2", env=env)
    assert r.returncode == 0, r.stderr
    assert "2 timeout" in r.stdout and "--retry-failed" in r.stdout
    assert [x[2] for x in _rows(tmp_path / "spec.sqlite")] == ["timeout", "timeout", "solved", "solved"]
    r = _cli("run", spec, "--quiet", env=env)
    assert "0 computed" in r.stdout and "2 stored runs ended in" in r.stdout and "--retry-failed" in r.stdout
    spec.write_text(spec.read_text().replace("time_limit = 1.5", "time_limit = 60"))
    r = _cli("run", spec, "--quiet", "--workers", "2", "--retry-failed", env=env)
    assert r.returncode == 0 and "2 retried" in r.stdout and "0 failed" in r.stdout, r.stdout
    rows = _rows(tmp_path / "spec.sqlite")
    assert [x[2] for x in rows] == ["solved"] * 4 and len(rows) == 4  # replaced, not duplicated
    assert "--retry-failed" not in _cli("run", spec, "--quiet", env=env).stdout


# --- workers: plugins, children, memory --------------------------------------------------------------

def test_plugin_failing_in_worker_stops_campaign_before_any_run(toy_site, tmp_path):
    spec = _spec(tmp_path, [("toy-bfs", {})], runs=3)
    # Workers forked from the campaign hold its modules and cannot differ; fresh interpreters (Dask workers, a pool
    # started from a threaded process) can, and PLANBENCH_SANDBOX_SPAWN=1 makes every worker one.
    env = dict(toy_env(toy_site), TOY_FRAGILE="1", PLANBENCH_SANDBOX_SPAWN="1")
    r = _cli("run", spec, "--quiet", "--workers", "2", env=env)
    line = _one_line_error(r)
    assert "toy-fragile" in line and "fails to import in a worker" in line and "native library" in line
    assert not (tmp_path / "spec.sqlite").exists()  # refused before the store was created


def test_worker_ignores_a_planbench_folder_in_the_current_directory(tmp_path):
    """A folder named planbench/ where the campaign starts must not shadow the installed package in workers."""
    fake = tmp_path / "planbench"
    fake.mkdir()
    (fake / "__init__.py").write_text("raise ImportError('the shadowing folder was imported')\n")
    spec = _spec(tmp_path, [("astar", {})], runs=1)
    r = subprocess.run([str(Path(sys.executable).parent / "planbench"), "run", spec.name, "--quiet", "--workers", "1"],
                       capture_output=True, text=True, cwd=tmp_path, timeout=120)
    assert r.returncode == 0 and "0 failed" in r.stdout, (r.stdout, r.stderr)


def _marked_pids(mark: str) -> list[int]:
    pids = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                if f"TOY_MARK={mark}".encode() in (d / "environ").read_bytes():
                    pids.append(int(d.name))
            except OSError:
                pass
    return pids


def _alive(pid: int) -> bool:
    try:
        state = (Path("/proc") / str(pid) / "stat").read_text().split(")")[-1].split()[0]
    except OSError:
        return False
    return state != "Z"


def test_time_limit_kills_the_runs_grandchildren(toy_site, tmp_path):
    pidfile = tmp_path / "grandchild.pid"
    spec = _spec(tmp_path, [("toy-spawn", {"seconds": 100.0})], campaign="time_limit = 3")
    env = dict(toy_env(toy_site), TOY_SPAWN_PIDFILE=str(pidfile))
    r = _cli("run", spec, "--quiet", "--workers", "1", env=env)
    assert r.returncode == 0 and "1 timeout" in r.stdout, r.stdout + r.stderr
    pid = int(pidfile.read_text())
    assert not _alive(pid)


def test_no_process_survives_kill_9_of_the_campaign(toy_site, tmp_path):
    mark = uuid.uuid4().hex
    pidfile = tmp_path / "grandchild.pid"
    spec = _spec(tmp_path, [("toy-spawn", {"seconds": 100.0}), ("toy-sleep", {"seconds": 100.0})], runs=2)
    env = dict(toy_env(toy_site), TOY_MARK=mark, TOY_SPAWN_PIDFILE=str(pidfile))
    proc = subprocess.Popen([sys.executable, "-m", "planbench.cli", "run", str(spec), "--quiet", "--workers", "2"],
                            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 90
    while time.monotonic() < deadline and not (pidfile.exists() and pidfile.read_text() and len(_marked_pids(mark)) >= 4):
        time.sleep(0.2)
    assert len(_marked_pids(mark)) >= 4  # the runner, two workers, and a grandchild
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    time.sleep(3)
    left = [p for p in _marked_pids(mark) if _alive(p)]
    assert left == [], left


def test_memory_limit_in_a_campaign(toy_site, tmp_path):
    spec = _spec(tmp_path, [("toy-hog", {"mib": 8192}), ("toy-bfs", {})], campaign="memory_limit = 256")
    r = _cli("run", spec, "--quiet", "--workers", "1", env=toy_env(toy_site))
    assert r.returncode == 0, r.stderr
    assert [x[2] for x in _rows(tmp_path / "spec.sqlite")] == ["memory", "solved"]


def test_crash_reason_quotes_only_its_own_run(toy_site, tmp_path):
    spec = _spec(tmp_path, [("toy-print", {}), ("toy-exit", {})])
    r = _cli("run", spec, "--quiet", "--workers", "1", env=toy_env(toy_site))
    assert r.returncode == 0, r.stderr
    reasons = {row[0]: row[6] for row in _rows(tmp_path / "spec.sqlite")}
    assert "exit status 0" in reasons["P1"] and "toy-print" not in reasons["P1"]


# --- stores: read-only commands, foreign files, unwritable places ------------------------------------

def _foreign(tmp_path: Path) -> Path:
    f = tmp_path / "other.sqlite"
    with sqlite3.connect(f) as db:
        db.execute("CREATE TABLE things (id INTEGER, name TEXT)")
        db.execute("INSERT INTO things VALUES (1, 'a')")
    return f


@pytest.mark.parametrize("cmd", [["results"], ["results", "--csv"], ["export", "ompl"], ["report"]])
def test_read_only_commands_refuse_a_foreign_sqlite_unchanged(capsys, tmp_path, cmd):
    f = _foreign(tmp_path)
    before = _sha(f)
    args = [*cmd, f] + (["-o", tmp_path / "out.log"] if cmd[0] == "export" else []) + (["-o", tmp_path / "rep"] if cmd[0] == "report" else [])
    assert "not a planbench result store" in _in_process(capsys, *args)
    assert _sha(f) == before and sorted(os.listdir(tmp_path)) == ["other.sqlite"]


def test_results_on_an_empty_store_and_a_store_in_unwritable_places(capsys, tmp_path):
    spec = _spec(tmp_path, [("astar", {})])
    assert "cannot open" in _in_process(capsys, "run", spec, "--store", "/dev/null/x", "--serial")
    assert "not a file" in _in_process(capsys, "run", spec, "--store", tmp_path, "--serial")
    f = _foreign(tmp_path)
    assert "not a planbench result store" in _in_process(capsys, "run", spec, "--store", f, "--serial")
    with sqlite3.connect(f) as db:
        assert [r[0] for r in db.execute("SELECT name FROM sqlite_master")] == ["things"]
    empty = tmp_path / "empty.sqlite"
    from planbench.harness import Store

    Store(empty).close()
    assert "no runs" in _in_process(capsys, "results", empty)


def test_results_reads_without_writing(tmp_path):
    spec = _spec(tmp_path, [("astar", {})])
    assert _cli("run", spec, "--quiet", "--serial").returncode == 0
    store = tmp_path / "spec.sqlite"
    with sqlite3.connect(store) as db:
        db.execute("PRAGMA wal_checkpoint(TRUNCATE)")
    before = _sha(store)
    assert _cli("results", store).returncode == 0
    assert _sha(store) == before


# --- maps: scenarios that point elsewhere, image bombs, ROS values -----------------------------------

def test_scen_cannot_read_files_outside_its_folder(capsys, tmp_path):
    secret = tmp_path / "secret.map"
    secret.write_text("root:x:0:0:secret first line\n")
    sub = tmp_path / "scen"
    sub.mkdir()
    (sub / "a.scen").write_text("version 1\n0\t../secret.map\t5\t3\t0\t0\t4\t2\t6.8\n")
    line = _in_process(capsys, "check-map", sub / "a.scen")
    assert "beside the .scen" in line and "root:x" not in line
    (sub / "b.scen").write_text("version 1\n0\t/etc/passwd\t5\t3\t0\t0\t4\t2\t6.8\n")
    line = _in_process(capsys, "check-map", sub / "b.scen")
    assert "root:" not in line
    (sub / "local.map").write_text("root:x:0:0 a secret\nheight 3\nwidth 5\nmap\n.....\n.....\n.....\n")
    (sub / "c.scen").write_text("version 1\n0\tlocal.map\t5\t3\t0\t0\t4\t2\t6.8\n")
    line = _in_process(capsys, "check-map", sub / "c.scen")
    assert "type octile" in line and "secret" not in line


def test_image_size_checked_before_decoding(capsys, tmp_path):
    from PIL import Image

    f = tmp_path / "bomb.png"
    Image.new("1", (9000, 9000), 1).save(f)  # a few kB on disk, 81 million pixels
    assert f.stat().st_size < 200_000
    assert "more than" in _in_process(capsys, "check-map", f)


@pytest.mark.parametrize("line, what", [("resolution: .nan", "resolution"), ("resolution: 1e400", "resolution"),
                                        ("negate: 0.5", "negate"), ("origin: [0, .inf, 0]", "origin")])
def test_ros_yaml_values_checked(capsys, tmp_path, line, what):
    from PIL import Image

    Image.new("L", (5, 3), 255).save(tmp_path / "m.pgm")
    base = {"image": "image: m.pgm", "resolution": "resolution: 0.05", "origin": "origin: [0, 0, 0]", "negate": "negate: 0"}
    base[what] = line
    (tmp_path / "m.yaml").write_text("\n".join(base.values()) + "\n")
    assert what in _in_process(capsys, "check-map", tmp_path / "m.yaml")


# --- a new user's route: fresh clone, make setup, an out-of-tree plugin, run from the parent folder ---

ROOT = Path(__file__).resolve().parents[1]


def _user_plugin(where: Path) -> Path:
    """A user's out-of-tree planner plugin (A* under another name), written only against the public API."""
    plugin = where / "pf-plugin"
    (plugin / "pf_astar").mkdir(parents=True)
    (plugin / "pyproject.toml").write_text(
        '[build-system]\nrequires = ["setuptools>=61"]\nbuild-backend = "setuptools.build_meta"\n'
        '[project]\nname = "pf-astar"\nversion = "0.1"\n[project.entry-points.planbench]\npf = "pf_astar"\n')
    (plugin / "pf_astar" / "__init__.py").write_text(
        "import planbench as pb\n\n"
        "class PfAstar(pb.Planner):\n"
        '    """A* under another name, as a user\'s plugin."""\n'
        '    name = "pf-astar"\n'
        "    def plan(self, problem, *, seed=0, budget=None):\n"
        '        return pb.registry().planner("astar")().plan(problem, seed=seed, budget=budget)\n\n'
        "@pb.hookimpl\ndef register_planners(register):\n    register(PfAstar)\n")
    return plugin


def _user_campaign(parent: Path, planbench: Path, env: dict[str, str]) -> None:
    """From a folder outside the checkout: a spec whose map path is relative to it, the plugin against A*."""
    (parent / "maps").mkdir()
    (parent / "maps" / "m.txt").write_text("\n".join(["0000000000"] * 10) + "\n")
    (parent / "campaign.toml").write_text(
        '[campaign]\nname = "user"\nruns = 3\n[[maps]]\nfile = "maps/m.txt"\nstart = [0, 0]\ngoal = [9, 9]\n'
        '[[planners]]\nname = "pf-astar"\n[[planners]]\nname = "astar"\n')
    r = subprocess.run([str(planbench), "run", "campaign.toml", "--workers", "2", "--quiet"],
                       capture_output=True, text=True, cwd=parent, env=env, timeout=300)
    assert r.returncode == 0 and "6 runs" in r.stdout and "0 failed" in r.stdout, r.stdout + r.stderr
    with sqlite3.connect(parent / "campaign.sqlite") as db:
        assert db.execute("SELECT COUNT(*), SUM(status = 'solved'), SUM(valid) FROM runs").fetchone() == (6, 6, 6)


def test_out_of_tree_plugin_campaign_from_another_folder(tmp_path):
    """The plugin is pip-installed into a folder of its own on PYTHONPATH (this .venv stays as it is), and the
    campaign runs from a folder that is not the checkout; the fresh-clone version below adds `make setup`."""
    site = tmp_path / "site"
    r = subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "--no-build-isolation", "--no-deps",
                        "--target", str(site), str(_user_plugin(tmp_path))], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    parent = tmp_path / "work"
    parent.mkdir()
    env = {k: v for k, v in os.environ.items() if not k.startswith(("PYTHON", "VIRTUAL_ENV"))}
    env["PYTHONPATH"] = str(site)
    _user_campaign(parent, Path(sys.executable).with_name("planbench"), env)


@pytest.mark.slow  # a whole `make setup` (a new .venv, every dependency): CI's own fresh set-up covers it too
@pytest.mark.skipif(not (ROOT / ".git").exists(), reason="needs the project's git checkout to clone")
def test_fresh_clone_plugin_campaign_from_parent_folder(tmp_path):
    parent = tmp_path / "work"
    parent.mkdir()
    clone = parent / "planbench"
    subprocess.run(["git", "clone", "--quiet", str(ROOT), str(clone)], check=True, timeout=120)
    env = {k: v for k, v in os.environ.items() if not k.startswith(("PYTHON", "VIRTUAL_ENV"))}
    # NO_WARM=1: the kernels compile on first use instead (make warm is the README's plan, covered by make setup itself)
    r = subprocess.run(["make", "-C", str(clone), "setup", "NO_WARM=1"], capture_output=True, text=True, env=env,
                       timeout=900)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    venv_py = clone / ".venv" / "bin" / "python"
    r = subprocess.run([str(venv_py), "-m", "pip", "install", "--quiet", "--no-build-isolation", str(_user_plugin(tmp_path))],
                       capture_output=True, text=True, env=env, timeout=300)
    assert r.returncode == 0, r.stderr
    _user_campaign(parent, clone / ".venv" / "bin" / "planbench", env)


def test_a_map_name_used_twice_in_an_experiment_is_refused(capsys, tmp_path):
    m = _map(tmp_path)
    spec = tmp_path / "twice.toml"
    spec.write_text(f'[[maps]]\nfile = "{m.name}"\nstart = [0, 0]\ngoal = [4, 2]\n'
                    f'[[maps]]\nfile = "{m.name}"\nstart = [0, 0]\ngoal = [4, 0]\n[[planners]]\nname = "astar"\n')
    line = _in_process(capsys, "run", spec, "--serial")
    assert "#1 and #2 are both named 'm'" in line and not (tmp_path / "twice.sqlite").exists()


def test_unreachable_goal_in_a_spec_is_refused(capsys, tmp_path):
    m = _map(tmp_path, "000\n111\n000\n")
    spec = tmp_path / "cut.toml"
    spec.write_text(f'[[maps]]\nfile = "{m.name}"\nstart = [0, 0]\ngoal = [0, 2]\n[[planners]]\nname = "astar"\n')
    assert "unreachable" in _in_process(capsys, "run", spec, "--serial")


def test_smoothed_metrics_are_measured_by_the_parent_not_taken_from_claims(tmp_path):
    """The smoothed record once stored the smoother's claimed radius (None for Bezier) as its measured min turn radius."""
    from planbench import Path as PbPath, Problem, read_map, registry
    from planbench.metrics import path_metrics

    m = _map(tmp_path, "\n".join(["0" * 12] * 12) + "\n")
    spec = tmp_path / "s.toml"
    spec.write_text(f'[[maps]]\nfile = "{m.name}"\ncorner = "cut"\nstart = [0, 0]\ngoal = [11, 5]\n'
                    '[[planners]]\nname = "astar"\nsmoother = "bezier"\n')
    assert _cli("run", spec, "--quiet", "--serial").returncode == 0
    with sqlite3.connect(tmp_path / "s.sqlite") as db:
        sp, radius, turns, valid = db.execute(
            "SELECT smoothed_path, smoothed_min_turn_radius, smoothed_turns, smoothed_valid FROM runs").fetchone()
    reg = registry()
    problem = Problem(read_map(m, reg.formats, "cut"), (0, 0), (11, 5))
    want = path_metrics(PbPath(np.asarray(json.loads(sp), dtype=float) + 0.5), problem, reg.metrics)
    assert valid == 1 and radius is not None and radius == pytest.approx(want["min_turn_radius"])
    assert turns == pytest.approx(want["turns"])
