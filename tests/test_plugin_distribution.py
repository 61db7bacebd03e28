"""A real out-of-tree plugin distribution, built and installed by pip, shows up and plans."""
from __future__ import annotations

import json
import subprocess
import sys

from tests.conftest import toy_env


def _cli(site, *args):
    env = toy_env(site)
    return subprocess.run([sys.executable, "-m", "planbench.cli", *map(str, args)], capture_output=True, text=True, env=env)


def test_toy_plugin_listed_and_plans(toy_site, tmp_path):
    r = _cli(toy_site, "plugins")
    assert r.returncode == 0 and "toy-bfs" in r.stdout
    r = _cli(toy_site, "plugins", "toy-bfs")
    assert r.returncode == 0 and "planbench-toy" in r.stdout and "diagonal_moves (bool) = True" in r.stdout
    f = tmp_path / "m.txt"
    f.write_text("00000\n01110\n00000\n")
    r = _cli(toy_site, "plan", f, "--start", "0,0", "--goal", "4,2", "--planner", "toy-bfs", "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["valid"] and out["path"][0] == [0, 0] and out["path"][-1] == [4, 2]
    # Without diagonals the toy needs 4 + 2 moves; the referee still accepts the path.
    r = _cli(toy_site, "plan", f, "--start", "0,0", "--goal", "4,2", "--planner", "toy-bfs", "--param", "diagonal_moves=false", "--json")
    out = json.loads(r.stdout)
    assert out["valid"] and out["length"] == 6.0


def test_toy_plugin_absent_without_install():
    r = subprocess.run([sys.executable, "-m", "planbench.cli", "plugins"], capture_output=True, text=True)
    assert "toy-bfs" not in r.stdout
