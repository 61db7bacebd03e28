"""Nothing compiles on the clock (issue 26 item 2): planners, smoothers and metrics are warmed on a tiny problem of
the run's own kind before their first timed run, and the built-in warm-ups reach every kernel their runs use."""
from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tests.conftest import toy_env

ROOT = Path(__file__).resolve().parents[1]


def _cli(*args, env=None, timeout=300):
    return subprocess.run([sys.executable, "-m", "planbench.cli", *map(str, args)], capture_output=True, text=True,
                          env=env, timeout=timeout)


def test_tiny_problem_has_the_runs_kind_and_the_disc_fits():
    from planbench.core.gridmap import GridMap
    from planbench.core.model import Problem
    from planbench.registry import registry
    from planbench.warmup import tiny_path, tiny_problem

    assert (tiny_problem().map.width, tiny_problem().start, tiny_problem().goal) == (4, (0, 0), (3, 3))
    like = Problem(GridMap(np.zeros((9, 12), bool), diagonal="cut"), (1, 4), (10, 4), 0.5, None, robot_radius=0.7)
    tiny = tiny_problem(like)
    assert (tiny.map.width, tiny.map.diagonal, tiny.robot_radius) == (8, "cut", 0.7)
    assert tiny.start_heading == pytest.approx(math.pi / 4) and tiny.goal_heading is None
    res = registry().planner("astar")().plan(tiny)  # the disc robot reaches the goal: the kernels run to the end
    assert res.status == "solved" and res.path.length == pytest.approx(3 * math.sqrt(2))
    path = tiny_path(tiny)
    assert len(path) == 7 and path.length == pytest.approx(6.0)  # along the start's row, up the goal's column


def test_a_smoother_is_warmed_on_the_runs_kind_before_its_first_smoothing(toy_site, tmp_path):
    (tmp_path / "m.txt").write_text("0000000\n0000000\n0000000\n0000000\n0000000\n")
    spec = tmp_path / "spec.toml"
    spec.write_text('[campaign]\nname = "w"\nruns = 3\nrobot_radius = 0.7\n'
                    '[[maps]]\nfile = "m.txt"\nstart = [1, 2]\ngoal = [5, 2]\ncorner = "cut"\n'
                    '[[planners]]\nname = "astar"\nsmoother = "toy-smooth-record"\n')
    record = tmp_path / "record.txt"
    r = _cli("run", spec, "--workers", "1", "--quiet", env=dict(toy_env(toy_site), TOY_RECORD=str(record)))
    assert r.returncode == 0, r.stderr
    lines = record.read_text().splitlines()
    assert lines == ["warm 8x8 cut r=0.7 start_heading=False goal_heading=False"] + ["smooth warmed=1 r=0.7"] * 3


def test_a_warm_up_longer_than_the_time_limit_is_not_a_timeout(toy_site, tmp_path):
    """A cold numba compile can outlast `time_limit`: warm-ups get a limit of their own (at least 600 s)."""
    (tmp_path / "m.txt").write_text("00000\n00000\n")
    spec = tmp_path / "spec.toml"
    spec.write_text('[campaign]\nname = "w"\nruns = 2\ntime_limit = 2\n'
                    '[[maps]]\nfile = "m.txt"\nstart = [0, 0]\ngoal = [4, 1]\n'
                    '[[planners]]\nname = "toy-compile"\nparams = { seconds = 3.0 }\n'
                    'smoother = "toy-smooth-compile"\nsmoother_params = { seconds = 3.0 }\n')
    r = _cli("run", spec, "--workers", "1", "--quiet", env=toy_env(toy_site))
    assert r.returncode == 0, r.stderr
    import sqlite3

    with sqlite3.connect(tmp_path / "spec.sqlite") as db:
        rows = db.execute("SELECT status, smoothed_valid, smoothed_reason FROM runs ORDER BY seed").fetchall()
    assert rows == [("solved", 1, ""), ("solved", 1, "")]


def _fresh(code: str) -> str:
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    return r.stdout.strip()


def test_kinematic_warm_ups_reach_every_kernel_of_a_run():
    """Their warm-ups (on maps with room for the turning radius) compile the search, the path trace, the join search
    and the curve sampling: no kernel of theirs is left to a run's clock."""
    out = _fresh(
        "from planbench.warmup import tiny_problem\n"
        "from planbench.registry import registry\n"
        "from planbench_kinematic import search, smoother\n"
        "registry().planner('hybrid-astar').configure({}).warm_up(tiny_problem())\n"
        "registry().smoother('rs-shortcut').configure({}).warm_up(tiny_problem())\n"
        "print(len(search.hybrid_astar.signatures), len(search.trace.signatures), len(smoother._first_join.signatures),"
        " len(smoother._sample_word.signatures))\n")
    assert out == "1 1 1 1"


def test_plugins_written_before_the_problem_was_passed_still_warm(reg):
    from planbench.warmup import call_warm_up, takes_problem, tiny_problem

    calls = []

    class Old:
        def warm_up(self):
            calls.append("old")

    class New:
        def warm_up(self, problem=None):
            calls.append(problem.map.width)

    assert not takes_problem(Old().warm_up) and takes_problem(New().warm_up)
    call_warm_up(Old(), tiny_problem())
    call_warm_up(New(), tiny_problem())
    assert calls == ["old", 4]


def test_plan_notices_the_smoothers_uncompiled_kernels(tmp_path):
    """`plan` prints its first-run notice from the kernels it loads: the smoother's modules count as well."""
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path))  # empty: nothing is cached
    r = subprocess.run([sys.executable, "-c",
                        "from planbench.registry import registry\n"
                        "registry().planner('astar'); registry().smoother('rs-shortcut')\n"
                        "from planbench.cli.firstrun import uncompiled_modules\n"
                        "print(' '.join(uncompiled_modules()))\n"], capture_output=True, text=True, env=env, timeout=300)
    assert r.returncode == 0, r.stderr
    mods = set(r.stdout.split())
    assert {"planbench_search.kernels", "planbench_kinematic.curves", "planbench_kinematic.smoother"} <= mods


@pytest.mark.slow
def test_make_warm_warms_every_builtin_without_a_failure():
    r = subprocess.run([sys.executable, "-m", "planbench.warmup"], capture_output=True, text=True, timeout=1200, cwd=ROOT)
    assert r.returncode == 0 and "(warm-up skipped)" not in r.stderr, r.stderr
    assert r.stderr.count("warming planner") >= 20 and r.stderr.count("warming smoother") == 4
