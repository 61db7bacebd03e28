"""planbench's compiled A* against a plain C++ binary-heap A* (astar_ref.cpp, g++ -O3) on the same 40 queries.

512x512 map, 20 % random obstacles, no corner cutting. Both search the same move mask with the same costs and
order, so they return the same lengths; expansions agree up to ties in both f and g (printed). Each query is
timed as the best of REPEATS runs in CPU time of the thread (preemption on a loaded machine is not counted), the two implementations alternating per round so machine load hits both;
prints the median time per query, ns per expansion and the ratio (target <= 1.3x). Skipped, with the reason,
when g++ is absent.
"""
from __future__ import annotations

import math
import os
import shutil
import statistics
import struct
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from planbench import GridMap
from planbench_search import kernels

SIZE, RATIO, QUERIES, SEED, REPEATS, ROUNDS = 512, 0.20, 40, 7, 5, 3
CPP = Path(__file__).with_name("astar_ref.cpp")


def queries(grid: GridMap, rng: np.random.Generator) -> list[tuple[int, int, int, int]]:
    """QUERIES start/goal pairs of free cells at least half the map apart (as benchmarks/astar_speed.py)."""
    free = np.argwhere(~grid.occupied)
    out = []
    while len(out) < QUERIES:
        a, b = free[rng.integers(len(free), size=2)]
        if abs(a - b).sum() > SIZE // 2:
            out.append((int(a[1]), int(a[0]), int(b[1]), int(b[0])))
    return out


def run_ours(grid: GridMap, qs) -> list[tuple[float, int, float]]:
    """(length, expansions, best seconds) per query, calling the kernel as the planner does."""
    ws = kernels.Workspace.for_shape(grid.height, grid.width)
    mask, w = grid.move_mask, grid.width
    out = []
    for sx, sy, gx, gy in qs:
        best = math.inf
        for _ in range(REPEATS):
            t0 = time.thread_time()
            length, expanded, ws.heap = kernels.astar(mask, w, sx, sy, gx, gy, kernels.H_OCTILE, ws.g, ws.parent, ws.heap)
            best = min(best, time.thread_time() - t0)
        out.append((float(length), int(expanded), best))
    return out


def run_cpp(binary: Path, grid: GridMap, qs) -> list[tuple[float, int, float]]:
    payload = struct.pack("<4q", grid.width, grid.height, len(qs), REPEATS) + np.asarray(grid.move_mask, np.uint8).tobytes()
    payload += np.asarray(qs, dtype="<i8").tobytes()
    r = subprocess.run([str(binary)], input=payload, capture_output=True, check=True)
    rows = [line.split() for line in r.stdout.decode().splitlines()]
    return [(float(L), int(e), int(ns) * 1e-9) for L, e, ns in rows]


def main() -> None:
    gxx = shutil.which("g++")
    if gxx is None:
        print("astar_vs_cpp: skipped: g++ is not installed, so the C++ reference cannot be compiled")
        return
    with tempfile.TemporaryDirectory() as tmp:
        binary = Path(tmp) / "astar_ref"
        subprocess.run([gxx, "-O3", "-o", str(binary), str(CPP)], check=True)
        rng = np.random.default_rng(SEED)
        grid = GridMap(rng.random((SIZE, SIZE)) < RATIO, name="random-512")
        qs = queries(grid, rng)
        run_ours(grid, qs[:1])  # compile / load the kernel
        ours_t: list[list[float]] = []
        cpp_t: list[list[float]] = []
        for _ in range(ROUNDS):
            ours = run_ours(grid, qs)
            cpp = run_cpp(binary, grid, qs)
            ours_t.append([t for *_, t in ours])
            cpp_t.append([t for *_, t in cpp])
    solved = [i for i, (L, _, _) in enumerate(ours) if math.isfinite(L)]
    same_len = all(abs(ours[i][0] - cpp[i][0]) < 1e-6 for i in solved)
    same_exp = sum(ours[i][1] == cpp[i][1] for i in solved)
    exp_ours = sum(ours[i][1] for i in solved)
    exp_cpp = sum(cpp[i][1] for i in solved)
    t_ours = [min(r[i] for r in ours_t) for i in solved]
    t_cpp = [min(r[i] for r in cpp_t) for i in solved]
    med_o, med_c = statistics.median(t_ours), statistics.median(t_cpp)
    ns_o, ns_c = sum(t_ours) / exp_ours * 1e9, sum(t_cpp) / exp_cpp * 1e9
    print(f"{len(solved)} of {QUERIES} queries reachable on {SIZE}x{SIZE}, {RATIO:.0%} obstacles; load average "
          f"{os.getloadavg()[0]:.1f}; best of {REPEATS} x {ROUNDS} rounds per query")
    print(f"  same lengths: {same_len}; same expansions on {same_exp} of {len(solved)} queries "
          f"(total {exp_ours} planbench, {exp_cpp} C++)")
    print(f"  planbench A*  median {med_o * 1e3:6.2f} ms per query, {ns_o:6.1f} ns per expansion")
    print(f"  C++ A*        median {med_c * 1e3:6.2f} ms per query, {ns_c:6.1f} ns per expansion")
    ratio = ns_o / ns_c
    print(f"  ratio {ratio:.2f}x per expansion, {med_o / med_c:.2f}x median per query "
          f"(target <= 1.3x: {'met' if ratio <= 1.3 else 'MISSED'})")
    if not same_len:
        sys.exit("lengths differ: the two searches do not solve the same problem")


if __name__ == "__main__":
    main()
