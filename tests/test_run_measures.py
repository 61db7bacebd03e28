"""Per run (issue 26 item 3): CPU seconds of planning and of smoothing, the sandbox's peak memory during the run, and
the planner's work (`expanded`), stored as columns that old stores load as NaN and that `results` shows."""
from __future__ import annotations

import math
import sqlite3
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tests.conftest import toy_env

ROOT = Path(__file__).resolve().parents[1]
CORRIDOR = "0000000000\n"  # 1 x 10: A* expands every cell once, the goal included: 10


def _cli(*args, env=None, timeout=300):
    return subprocess.run([sys.executable, "-m", "planbench.cli", *map(str, args)], capture_output=True, text=True,
                          env=env, timeout=timeout)


def _spec(tmp_path: Path) -> Path:
    (tmp_path / "corridor.txt").write_text(CORRIDOR)
    f = tmp_path / "spec.toml"
    f.write_text(f'''[campaign]
name = "measures"
runs = 2
time_limit = 120

[[maps]]
name = "corridor"
file = "corridor.txt"
start = [0, 0]
goal = [9, 0]

[[maps]]
name = "map2"
file = "{ROOT / "maps" / "map2.txt"}"
start = [0, 0]
goal = [39, 39]

[[planners]]
name = "astar"
label = "A*"

[[planners]]
name = "astar"
label = "A* + shortcut"
smoother = "shortcut"

[[planners]]
name = "toy-hog"
label = "hog"
params = {{ mib = 300 }}

[[planners]]
name = "toy-bfs"
label = "bfs"
''')
    return f


@pytest.fixture(scope="module")
def store(toy_site, tmp_path_factory):
    tmp = tmp_path_factory.mktemp("measures")
    r = _cli("run", _spec(tmp), "--workers", "1", "--quiet", env=toy_env(toy_site))
    assert r.returncode == 0, r.stderr
    return tmp / "spec.sqlite", toy_env(toy_site)


def _rows(path: Path, where: str = "1") -> list[dict]:
    with sqlite3.connect(path) as db:
        db.row_factory = sqlite3.Row
        return [dict(r) for r in db.execute(f"SELECT * FROM runs WHERE {where} ORDER BY map, label, seed")]


def test_astar_expanded_is_its_search_expansions(store):
    from planbench.core.gridmap import GridMap
    from planbench.core.model import Problem
    from planbench.formats import read_map
    from planbench.registry import registry

    rows = _rows(store[0], "label = 'A*'")
    by_map = {r["map"]: r["expanded"] for r in rows}
    assert by_map["corridor"] == 10  # every cell of the corridor, the goal's included
    grid = read_map(ROOT / "maps" / "map2.txt", registry().formats)
    grid = GridMap(grid.occupied, name="map2", diagonal=grid.diagonal)
    search = registry().planner("astar")().plan(Problem(grid, (0, 0), (39, 39)))
    assert by_map["map2"] == search.info["expanded"] > 39  # the stored count is the search's own
    assert len({r["expanded"] for r in rows if r["map"] == "map2"}) == 1  # deterministic: both seeds


def test_cpu_seconds_of_planning_and_smoothing_are_stored_apart(store):
    rows = _rows(store[0], "map = 'map2' AND label LIKE 'A*%'")
    for r in rows:
        assert r["cpu_s"] is not None and 0 < r["cpu_s"] < 60, r
    smoothed = [r for r in rows if r["smoother"]]
    plain = [r for r in rows if not r["smoother"]]
    assert len(smoothed) == len(plain) == 2
    assert all(r["smooth_cpu_s"] is not None and 0 < r["smooth_cpu_s"] < 60 for r in smoothed)
    assert all(r["smooth_cpu_s"] is None for r in plain)  # no smoother: no smoothing time, not a zero


def test_peak_memory_is_each_runs_own_in_a_reused_sandbox(store):
    rows = {(r["label"], r["map"], r["seed"]): r for r in _rows(store[0])}
    hog = rows[("hog", "corridor", 0)]["peak_rss_mb"]
    after = rows[("bfs", "corridor", 0)]["peak_rss_mb"]  # the same worker, the run after the hog's (map by map)
    assert len({r["worker"] for r in rows.values()}) == 1
    assert hog >= 300 and after < hog - 250, (hog, after)  # 300 MiB touched in its run only
    assert all(20 < r["peak_rss_mb"] < 4096 for r in rows.values())


def test_results_show_cpu_beside_wall_and_peak_memory(store):
    r = _cli("results", store[0], env=store[1])
    assert r.returncode == 0, r.stderr
    head, *lines = r.stdout.splitlines()
    cols = head.split("  ")
    cols = [c.strip() for c in cols if c.strip()]
    assert cols[cols.index("median ms") + 1] == "cpu ms" and "peak MB" in cols and "expanded" in cols
    csv = _cli("results", store[0], "--csv", env=store[1]).stdout.splitlines()
    names = csv[0].split(",")
    rows = [dict(zip(names, ln.split(","))) for ln in csv[1:]]
    row = next(r for r in rows if r["map"] == "corridor" and r["label"] == "A*")
    assert float(row["median_expanded"]) == 10 and float(row["median_cpu_ms"]) > 0 and float(row["median_peak_rss_mb"]) > 20


def test_an_old_store_loads_the_measures_as_nan(store, tmp_path):
    from planbench.harness.results import aggregate_table, load_runs

    old = tmp_path / "old.sqlite"
    with sqlite3.connect(store[0]) as src, sqlite3.connect(old) as dst:
        src.backup(dst)
        for col in ("cpu_s", "smooth_cpu_s", "peak_rss_mb", "expanded"):
            dst.execute(f"ALTER TABLE runs DROP COLUMN {col}")
    runs = load_runs(old)
    assert len(runs) == 16 and runs["cpu_s"].isna().all() and runs["expanded"].isna().all()
    table = aggregate_table(runs)
    assert table["median_cpu_s"].isna().all() and table["median_peak_rss_mb"].isna().all()


def test_usage_meter_resets_the_high_water_mark():
    from planbench.usage import Usage

    big = Usage().start()
    block = np.ones(200 * 2**20 // 8)  # 200 MiB, touched
    big.stop()
    del block
    small = Usage().start()
    sum(range(200_000))
    small.stop()
    assert big.peak_rss_mb - small.peak_rss_mb > 150  # the second meter does not inherit the first run's peak
    assert small.cpu_s > 0 and math.isfinite(big.cpu_s)
