"""A cold numba cache must not change a stored time (issue 26 item 2): warm-ups compile off the clock.

With ``NUMBA_CACHE_DIR`` pointing at an empty folder (as after ``pip install``), runs a serial campaign of
A* + rs-shortcut and hybrid A* on maps/map2.txt (no-cut, turning radius 1.5, 1 s budget), 4 runs each, once
with ``--serial`` (in-process) and once with ``--workers 1`` (one sandbox), each from its own empty cache and
store, and prints per entry the first run's planner + smoother time over the median of the other three
(wall and CPU seconds). Target: at most 3x. Usage: ``python benchmarks/cold_cache.py [--mode serial|workers]``.

Measured on the project's busy 2-core machine (each cold campaign 235-260 s, nearly all of it compiling in the
warm-ups): --serial A* + rs-shortcut 0.61x wall / 0.77x CPU, hybrid A* 1.34x / 1.04x; --workers 1 0.83x / 1.11x
and 1.25x / 1.05x. Before the warm-ups covered smoothers, the first A* + rs-shortcut run recorded 172 s.
"""
from __future__ import annotations

import argparse
import os
import sqlite3
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SPEC = """[campaign]
name = "cold-cache"
runs = 4
time_limit = 600

[[experiments]]
name = "kinematic"
turning_radius = 1.5
budget = 1.0

[[experiments.maps]]
name = "Map-2"
file = "{map}"
start = [0, 0]
goal = [39, 39]
corner = "no-cut"

[[experiments.planners]]
name = "astar"
label = "A* + rs-shortcut"
smoother = "rs-shortcut"

[[experiments.planners]]
name = "hybrid-astar"
label = "Hybrid A*"
"""
TARGET = 3.0


def campaign(mode: str) -> list[str]:
    """One cold campaign; the printed lines."""
    with tempfile.TemporaryDirectory(prefix="planbench-cold-") as tmp:
        tmp = Path(tmp)
        (tmp / "numba").mkdir()
        spec = tmp / "cold.toml"
        spec.write_text(SPEC.format(map=ROOT / "maps" / "map2.txt"))
        env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp / "numba"))
        how = ["--serial"] if mode == "serial" else ["--workers", "1"]
        t0 = time.perf_counter()
        r = subprocess.run([sys.executable, "-m", "planbench.cli", "run", str(spec), "--store", str(tmp / "s.sqlite"),
                            "--quiet", *how], capture_output=True, text=True, env=env, cwd=tmp)
        took = time.perf_counter() - t0
        if r.returncode != 0:
            raise SystemExit(f"campaign failed: {r.stderr[-2000:]}")
        with sqlite3.connect(tmp / "s.sqlite") as db:
            rows = db.execute("SELECT label, seed, status, time_s, COALESCE(smoothed_time_s, 0), cpu_s, "
                              "COALESCE(smooth_cpu_s, 0) FROM runs ORDER BY label, seed").fetchall()
    out = [f"{mode}: cold campaign of {len(rows)} runs in {took:.0f} s (compiling included)"]
    worst = 0.0
    for label in dict.fromkeys(r[0] for r in rows):
        mine = [r for r in rows if r[0] == label]
        wall = [r[3] + r[4] for r in mine]
        cpu = [r[5] + r[6] for r in mine]
        rw = wall[0] / statistics.median(wall[1:])
        rc = cpu[0] / statistics.median(cpu[1:])
        worst = max(worst, rw, rc)
        out.append(f"  {label:<18} first run {wall[0] * 1e3:8.1f} ms wall {cpu[0] * 1e3:8.1f} ms CPU; median of the "
                   f"others {statistics.median(wall[1:]) * 1e3:7.1f} ms wall {statistics.median(cpu[1:]) * 1e3:7.1f} ms "
                   f"CPU; ratio {rw:.2f}x wall, {rc:.2f}x CPU ({'/'.join(sorted({r[2] for r in mine}))})")
    out.append(f"  worst ratio {worst:.2f}x (target <= {TARGET:g}x): {'met' if worst <= TARGET else 'NOT met'}")
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mode", choices=("serial", "workers", "both"), default="both")
    args = ap.parse_args()
    for mode in ("serial", "workers") if args.mode == "both" else (args.mode,):
        print("\n".join(campaign(mode)), flush=True)


if __name__ == "__main__":
    main()
