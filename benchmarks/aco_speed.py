"""NMS-EACO speed with Table 1 parameters on a 50x50 map (corner cutting, corner to corner).

Prints the median ms per run and ns per ant step after JIT warm-up, and the first run's time in a
fresh process with a warm compile cache (numba cache=True). Targets: <= 60 ms per run,
<= 150 ns per ant step, first run in a fresh process <= 2 s.
"""
from __future__ import annotations

import pathlib
import statistics
import subprocess
import sys
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared" / "maps" / "iqaco" / "map_base_50.txt"
RUNS = 30

FIRST_RUN = r"""
import sys, time
t0 = time.perf_counter()
sys.path.insert(0, {root!r})
sys.path.insert(0, {bench!r})
from aco_speed import problem
from planbench import registry
t1 = time.perf_counter()
planner = registry().planner("nms-eaco")()
res = planner.plan(problem(), seed=0)
t2 = time.perf_counter()
print(f"{{t1 - t0:.3f}} {{t2 - t1:.3f}}")
"""


def problem():
    """map_base_50 from ../shared/maps when present, else a seeded random 50x50 map with 25 % obstacles."""
    import numpy as np

    from planbench import GridMap, Problem, read_map, registry
    from planbench.oracle import optimum

    if SHARED.is_file():
        grid = read_map(SHARED, registry().formats, diagonal="cut")
    else:
        rng = np.random.default_rng(3)
        while True:
            occ = rng.random((50, 50)) < 0.25
            occ[0, 0] = occ[49, 49] = False
            grid = GridMap(occ, name="random-50", diagonal="cut")
            if optimum(Problem(grid, (0, 0), (49, 49))) < float("inf"):
                break
    return Problem(grid, (0, 0), (grid.width - 1, grid.height - 1))


def main() -> None:
    from planbench import registry

    prob = problem()
    planner = registry().planner("nms-eaco")()
    planner.plan(prob, seed=0)  # warm-up (compiles or loads the cache)
    times, per_step = [], []
    for seed in range(RUNS):
        t0 = time.perf_counter()
        res = planner.plan(prob, seed=seed)
        dt = time.perf_counter() - t0
        times.append(dt)
        per_step.append(dt / res.info["ant_steps"])
    r = subprocess.run([sys.executable, "-c", FIRST_RUN.format(root=str(ROOT), bench=str(ROOT / "benchmarks"))], capture_output=True, text=True, check=True)
    imports, first = map(float, r.stdout.split())
    print(f"NMS-EACO, Table 1 parameters (50 ants x 50 iterations) on {prob.label}, {RUNS} seeds")
    print(f"median per run        : {statistics.median(times) * 1e3:7.1f} ms   (target <= 60 ms)")
    print(f"median per ant step   : {statistics.median(per_step) * 1e9:7.1f} ns   (target <= 150 ns)")
    print(f"fresh process, 1st run: {first:7.3f} s    (target <= 2 s; imports before it took {imports:.3f} s)")


if __name__ == "__main__":
    main()
