"""Do budgets hold on a busy machine? RRT* (R2) and anytime NMS-EACO, 0.4 s budget, Map-2 no-cut, robot radius 0.1,
10 runs each, 2 workers: run quiet and again beside 4 busy-loop processes this script starts and stops itself.

Targets (CPU-second budgets, the default): median iterations under load at least 0.75x the quiet median for both
planners, and success counts within 2 of each other. The same pair of campaigns with `budget_clock = "wall"` is
printed beside them, to show what a wall-clock budget loses to the load (skip it with --cpu-only).
"""
from __future__ import annotations

import argparse
import os
import pathlib
import sqlite3
import statistics
import subprocess
import sys
import tempfile
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
BUSY_LOOPS = 4
SPEC = """
[campaign]
name = "budget-under-load"
runs = 10
seed = 0
budget = 0.4
budget_clock = "{clock}"
robot_radius = 0.1
time_limit = 120
[[experiments]]
name = "geometric"
  [[experiments.maps]]
  file = "{root}/maps/map2.txt"
  name = "Map-2"
  corner = "no-cut"
  start = [0, 0]
  goal = [39, 39]
  [[experiments.planners]]
  name = "ompl-rrtstar"
  label = "RRT* (R2)"
  params = {{ space = "r2" }}
  [[experiments.planners]]
  name = "nms-eaco"
  label = "NMS-EACO anytime"
  params = {{ iterations = 0 }}
  smoother = "none"
"""


def campaign(folder: pathlib.Path, clock: str, tag: str) -> dict[str, tuple[float, int, int]]:
    """Run the campaign from an empty store as a user would (one `planbench run`): label -> (median iterations,
    successes, runs), with the wall seconds it took and the session's recorded load."""
    spec = folder / f"{clock}-{tag}.toml"
    spec.write_text(SPEC.format(clock=clock, root=ROOT))
    store = folder / f"{clock}-{tag}.sqlite"
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "planbench.cli", "run", str(spec), "--store", str(store), "--workers", "2",
                    "--quiet"], check=True, capture_output=True)
    took = time.perf_counter() - t0
    with sqlite3.connect(store) as db:
        rows = db.execute("SELECT label, iterations, valid FROM runs").fetchall()
        load = db.execute("SELECT load FROM provenance").fetchone()[0]
    out = {}
    for label in sorted({r[0] for r in rows}):
        mine = [r for r in rows if r[0] == label]
        out[label] = (statistics.median(r[1] for r in mine), sum(bool(r[2]) for r in mine), len(mine))
    print(f"  {clock:>4} {tag:<5} {took:6.1f} s wall; session load {load}")
    return out


def busy(n: int) -> list[subprocess.Popen]:
    return [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(n)]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cpu-only", action="store_true", help="skip the wall-clock comparison")
    args = ap.parse_args()
    print(f"machine: {os.cpu_count()} cores, load average now {os.getloadavg()[0]:.2f}")
    results = {}
    with tempfile.TemporaryDirectory() as tmp:
        folder = pathlib.Path(tmp)
        for clock in ("cpu",) if args.cpu_only else ("cpu", "wall"):
            quiet = campaign(folder, clock, "quiet")
            loops = busy(BUSY_LOOPS)
            try:
                loaded = campaign(folder, clock, "load")
            finally:
                for p in loops:
                    p.kill()
                    p.wait()
            results[clock] = (quiet, loaded)
    for clock, (quiet, loaded) in results.items():
        print(f"\nbudget_clock = {clock!r}: beside {BUSY_LOOPS} busy loops vs quiet (2 workers, 0.4 s, 10 runs each)")
        for label in quiet:
            (mq, sq, n), (ml, sl, _) = quiet[label], loaded[label]
            ratio = ml / mq if mq else float("nan")
            verdict = "" if clock != "cpu" else ("  [met]" if ratio >= 0.75 and abs(sq - sl) <= 2 else "  [NOT met]")
            print(f"  {label:<18} median iterations {mq:8.0f} quiet, {ml:8.0f} loaded: {ratio:.2f}x (target >= 0.75); "
                  f"solved {sq}/{n} quiet, {sl}/{n} loaded (target: within 2){verdict}")


if __name__ == "__main__":
    main()
