"""The CLI: JSON output of `plan`, `plugins`, `check-map`, and one clear line with exit 2 for each bad input."""
from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from tests.conftest import ROOT, shared_map


def run_cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "planbench.cli", *map(str, args)], capture_output=True, text=True, cwd=cwd)


def test_plan_json_fields(tmp_path):
    m = shared_map("iqaco/map_base_40.txt")
    plot = tmp_path / "p.png"
    r = run_cli("plan", m, "--start", "0,0", "--goal", "39,39", "--planner", "astar", "--corner", "cut", "--json", "--plot", plot)
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    for key in ("status", "valid", "reason", "length", "turns", "iterations", "convergence_generation", "time_s", "path"):
        assert key in out
    assert out["valid"] and out["status"] == "solved"
    assert out["length"] == pytest.approx(12 + 33 * math.sqrt(2))
    assert out["path"][0] == [0, 0] and out["path"][-1] == [39, 39]
    assert plot.stat().st_size > 1000


def test_plugins_lists_builtins():
    r = run_cli("plugins")
    assert r.returncode == 0
    for name in ("astar", "dijkstra", "thetastar", "text", "movingai", "ros", "image", "length", "turns"):
        assert name in r.stdout


def test_check_map_reports_both_rules():
    r = run_cli("check-map", shared_map("iqaco/map_base_40.txt"), "--start", "0,0", "--goal", "39,39")
    assert r.returncode == 0
    assert "obstacle ratio 0.206" in r.stdout
    assert "58.669048" in r.stdout and "65.698485" in r.stdout


def _bad(tmp_path, content, name="m.txt"):
    f = tmp_path / name
    f.write_text(content)
    return f


OPEN = "0000\n0000\n0000\n"
WALL = "0100\n0100\n0100\n"


@pytest.mark.parametrize(
    "content, name, extra, needle",
    [
        ("", "m.txt", [], "empty"),
        ("000\n00\n", "m.txt", [], "ragged"),
        ("000\n0a0\n", "m.txt", [], "unknown cell"),
        ("type octile\nheight 3\nwidth 2\nmap\n..\n..\n", "m.map", [], "declares height"),
        (OPEN, "m.txt", ["--start", "9,0"], "outside"),
        ("1000\n0000\n", "m.txt", [], "obstacle"),
        (WALL, "m.txt", ["--goal", "3,2"], "unreachable"),
        (OPEN, "m.txt", ["--planner", "nosuch"], "unknown planner 'nosuch'"),
        (OPEN, "m.txt", ["--param", "bogus=1"], "unknown parameter 'bogus'"),
        (OPEN, "m.txt", ["--start", "a,b"], "two whole numbers"),
        (OPEN, "m.txt", ["--param", "novalue"], "NAME=VALUE"),
    ],
)
def test_bad_input_one_line_exit_2(tmp_path, content, name, extra, needle):
    f = _bad(tmp_path, content, name)
    args = {"--start": "0,0", "--goal": "1,1", "--planner": "astar"}
    rest = []
    it = iter(extra)
    for k in it:
        v = next(it, None)
        if k in args:
            args[k] = v
        else:
            rest += [k] + ([v] if v is not None else [])
    flat = [x for kv in args.items() for x in kv]
    r = run_cli("plan", f, *flat, *rest)
    assert r.returncode == 2, (r.stdout, r.stderr)
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    assert "Traceback" not in r.stderr and needle in lines[0]


def test_ill_typed_parameter_exit_2(tmp_path):
    # A planner with typed parameters: the smoother-less `plan` with an int param given a word.
    from planbench.core.interfaces import make_params
    from planbench.errors import ParameterError
    from dataclasses import dataclass

    @dataclass(frozen=True)
    class P:
        ants: int = 50
        rho: float = 0.5
        elite: bool = False

    assert make_params("planner 'x'", P, {"ants": "7", "rho": "0.25", "elite": "true"}) == P(7, 0.25, True)
    with pytest.raises(ParameterError, match="'ants' expects int"):
        make_params("planner 'x'", P, {"ants": "many"})
    with pytest.raises(ParameterError, match="allowed: ants, elite, rho"):
        make_params("planner 'x'", P, {"alpha": 1})


def test_missing_map_and_usage_errors(tmp_path):
    r = run_cli("plan", tmp_path / "none.txt", "--start", "0,0", "--goal", "1,1", "--planner", "astar")
    assert r.returncode == 2 and "no such map file" in r.stderr and len(r.stderr.strip().splitlines()) == 1
    r = run_cli("plan", tmp_path / "none.txt")
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and "--planner" in r.stderr


def test_dask_local_says_which_cluster_and_stores_every_run(tmp_path):
    """`run --dask local` names its cluster in one stderr line and stores the same runs as the pool."""
    spec = tmp_path / "tiny.toml"
    spec.write_text('[campaign]\nname = "tiny"\nruns = 3\n[[maps]]\nfile = "%s"\nstart = [0, 0]\ngoal = [39, 39]\n'
                    '[[planners]]\nname = "astar"\n[[planners]]\nname = "thetastar"\n' % (ROOT / "maps" / "map2.txt"))
    r = run_cli("run", spec, "--dask", "local", "--workers", "2", "--store", tmp_path / "d.sqlite")
    assert r.returncode == 0, r.stderr
    lines = [ln for ln in r.stderr.splitlines() if ln.startswith("dask: ")]
    assert len(lines) == 1 and "local cluster, scheduler inproc://" in lines[0] and "2 in-process workers" in lines[0]
    r2 = run_cli("run", spec, "--workers", "2", "--store", tmp_path / "p.sqlite")
    assert r2.returncode == 0, r2.stderr
    import sqlite3

    def runs(p):
        with sqlite3.connect(p) as db:
            return sorted(db.execute("SELECT key, status, length FROM runs").fetchall())

    assert len(runs(tmp_path / "d.sqlite")) == 6
    assert runs(tmp_path / "d.sqlite") == runs(tmp_path / "p.sqlite")


def test_plugins_descriptions_are_whole_first_sentences():
    """A docstring whose first sentence runs over two lines is shown whole; abbreviations do not end it."""
    from planbench.cli.plugins import first_sentence

    class Doc:
        """Greedy pruning (see Eq. 15, e.g. the paper's
        Fig. 3): jump to the farthest waypoint in sight. Then more.

        Details."""

    assert first_sentence(Doc) == ("Greedy pruning (see Eq. 15, e.g. the paper's Fig. 3): jump to the farthest "
                                   "waypoint in sight.")
    r = run_cli("plugins", "--kind", "planners")
    assert r.returncode == 0, r.stderr
    rows = {ln.split()[0]: ln.split(None, 1)[1] for ln in r.stdout.splitlines() if ln.startswith("  ")}
    assert all(doc.rstrip().endswith((".", ")", "!")) for doc in rows.values()), rows


def test_plan_text_output_is_rounded():
    r = run_cli("plan", ROOT / "maps" / "map2.txt", "--start", "0,0", "--goal", "39,39", "--planner", "thetastar",
                "--smoother", "bspline")
    assert r.returncode == 0, r.stderr
    import re

    numbers = re.findall(r"\d+\.\d+", r.stdout)
    assert numbers and all(len(n.split(".")[1]) <= 4 for n in numbers), r.stdout
    assert "length " in r.stdout and "smoothed by bspline" in r.stdout


def test_plan_and_check_map_take_the_campaigns_robot():
    """`plan --robot-radius` plans for the same disc robot a campaign's robot_radius describes: A*'s length is the
    oracle's optimum on the inflated map and the refereed clearance keeps the radius; a robot that cannot fit is one
    line and exit 2, which check-map reports as unreachable for it."""
    from planbench import registry
    from planbench.core.model import Problem
    from planbench.formats import read_map
    from planbench.oracle import optimum

    m = ROOT / "maps" / "map2.txt"
    grid = read_map(m, registry().formats, diagonal="cut")
    want = optimum(Problem(grid, (0, 0), (39, 39), robot_radius=0.4))
    assert want > optimum(Problem(grid, (0, 0), (39, 39)))  # the disc cannot cut corners: a longer optimum
    r = run_cli("plan", m, "--start", "0,0", "--goal", "39,39", "--planner", "astar", "--corner", "cut", "--robot-radius", "0.4", "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["valid"] and out["length"] == pytest.approx(want, abs=1e-9)
    assert out["metrics"]["min_clearance"] >= 0.4
    text = run_cli("plan", m, "--start", "0,0", "--goal", "39,39", "--planner", "astar", "--corner", "cut", "--robot-radius", "0.4")
    assert "(cut, robot radius 0.4)" in text.stdout.splitlines()[0]
    big = run_cli("plan", m, "--start", "0,0", "--goal", "39,39", "--planner", "astar", "--robot-radius", "0.6")
    assert big.returncode == 2 and len(big.stderr.strip().splitlines()) == 1 and "radius 0.6" in big.stderr
    for bad in ("-1", "nan", "wide"):
        r = run_cli("plan", m, "--start", "0,0", "--goal", "39,39", "--planner", "astar", "--robot-radius", bad)
        assert r.returncode == 2 and "Traceback" not in r.stderr and "--robot-radius" in r.stderr
    chk = run_cli("check-map", m, "--start", "0,0", "--goal", "39,39", "--robot-radius", "0.6")
    assert chk.returncode == 0, chk.stderr
    assert [ln.split(": ")[-1] for ln in chk.stdout.splitlines()[1:]] == ["UNREACHABLE", "UNREACHABLE"]
    chk = run_cli("check-map", m, "--start", "0,0", "--goal", "39,39", "--robot-radius", "0.4")
    assert f"reachable, optimum {want:.6f}" in chk.stdout.splitlines()[1]


def test_plan_start_heading_is_the_kinematic_start_pose():
    """`plan --start-heading` fixes the start yaw (radians, y down) a kinematic planner leaves from; the referee
    checks the path starts at it."""
    paths = {}
    for h in ("0", str(math.pi / 2)):
        r = run_cli("plan", ROOT / "maps" / "map2.txt", "--start", "0,0", "--goal", "39,39", "--planner", "hybrid-astar",
                    "--start-heading", h, "--json")
        assert r.returncode == 0, r.stderr
        out = json.loads(r.stdout)
        assert out["valid"]
        paths[h] = np.asarray(out["path"][:2])
    east, down = (p[1] - p[0] for p in paths.values())
    assert abs(east[1]) < 0.01 < east[0] and abs(down[0]) < 0.01 < down[1]


def test_robot_radius_errors_are_one_line():
    """check-map keeps refusing a start outside the map (exit 2) with a robot radius; a radius no point of the map
    can keep is one line, not an internal error."""
    m = ROOT / "maps" / "map2.txt"
    r = run_cli("check-map", m, "--start", "0,0", "--goal", "99,99", "--robot-radius", "0.4")
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and "99" in r.stderr
    for radius in ("21", "1e300"):
        for cmd in (("plan", m, "--planner", "astar"), ("check-map", m)):
            r = run_cli(*cmd, "--start", "0,0", "--goal", "39,39", "--robot-radius", radius)
            assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, r.stderr
            assert "cannot fit on the 40x40 map" in r.stderr and "Traceback" not in r.stderr
