"""What a sandbox costs: starting one (forked from this process or a fresh interpreter) and one run through it.

Prints the median of 3 starts per way (seconds, CPU of this process tree and wall) and the median round trip
of an A* run on a 30x30 map through a started sandbox (ms; the run itself is well under 1 ms), which includes
the end-of-run check for leftover processes.
"""
from __future__ import annotations

import math
import os
import statistics
import time

import numpy as np

from planbench import GridMap, Problem, registry
from planbench.harness.sandbox import Sandbox
from planbench.harness.tasks import Task, pack

RUNS = 50


def _cpu() -> float:
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system


def _task(seed: int) -> Task:
    grid = GridMap(np.zeros((30, 30), bool), name="open30")
    problem = Problem(grid, (0, 0), (29, 29))
    return Task(key=f"k{seed}", campaign="bench", experiment="bench", map_name=grid.name, problem_name="p", shape=grid.occupied.shape,
                occupied=pack(grid), diagonal=grid.diagonal, start=problem.start, goal=problem.goal, planner="astar", label="astar",
                params={}, smoother=None, smoother_params={}, seed=seed, budget=None, time_limit=60.0, optimum=math.nan)


def main() -> None:
    registry()  # what a command has imported before it starts its sandboxes
    for fork in (True, False):
        walls, cpus = [], []
        for _ in range(3):
            box = Sandbox(fork=fork)
            c0, t0 = _cpu(), time.perf_counter()
            box.start()
            walls.append(time.perf_counter() - t0)
            box.close()
            cpus.append(_cpu() - c0)
        print(f"sandbox start, {'forked' if fork else 'fresh interpreter'}: {statistics.median(walls):.3f} s wall, "
              f"{statistics.median(cpus):.3f} s CPU (median of 3)")
    box = Sandbox(fork=True)
    box.execute(_task(0))  # warm-up and first run
    times = []
    for i in range(1, RUNS + 1):
        t0 = time.perf_counter()
        rec = box.execute(_task(i))
        times.append(time.perf_counter() - t0)
        assert rec["outcome"].status == "solved"
    box.close()
    print(f"run round trip through a sandbox (A*, 30x30): median {statistics.median(times) * 1e3:.2f} ms over {RUNS} runs")


if __name__ == "__main__":
    main()
