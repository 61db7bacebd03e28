"""Theta* against A* per length bucket on the 512x512 city map of suite_scale.py: where Theta* spends its time.

Queries are drawn at random and binned by their A* optimum (buckets of 100 cells, up to 40 per bucket); each
query is timed in thread CPU time, best of 3, both kernels alternating. Prints per bucket the median time of
each, their ratio (target <= 3x in every bucket) and Theta*'s expansions relative to A*'s: Theta* expands
fewer nodes, so its extra time is the line-of-sight walks per relaxed neighbour.
"""
from __future__ import annotations

import math
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from suite_scale import city_map  # noqa: E402  (the same map as the suite's scale benchmark)

from planbench import GridMap  # noqa: E402
from planbench_search import kernels  # noqa: E402

PER_BUCKET, WIDTH, BUCKETS, SEED, REPEATS, TARGET = 40, 100, 7, 5, 3, 3.0


def main() -> None:
    grid = GridMap(city_map(), name="city-512")
    ws = kernels.Workspace.for_shape(grid.height, grid.width)
    occ, cut, mask, w = grid.occupied, grid.cut, grid.move_mask, grid.width

    def astar(q):
        length, expanded, ws.heap = kernels.astar(mask, w, *q, kernels.H_OCTILE, ws.g, ws.parent, ws.heap)
        return length, expanded

    def theta(q):
        length, expanded, ws.heap = kernels.thetastar(occ, cut, mask, *q, ws.g, ws.parent, ws.heap)
        return length, expanded

    rng = np.random.default_rng(SEED)
    free = np.argwhere(~occ)
    buckets: dict[int, list[tuple[int, int, int, int]]] = {b: [] for b in range(BUCKETS)}
    tries = 0
    while any(len(v) < PER_BUCKET for v in buckets.values()) and tries < 20000:
        tries += 1
        a, b = free[rng.integers(len(free), size=2)]
        q = (int(a[1]), int(a[0]), int(b[1]), int(b[0]))
        length, _ = astar(q)
        if math.isfinite(length) and len(buckets[min(int(length // WIDTH), BUCKETS - 1)]) < PER_BUCKET:
            buckets[min(int(length // WIDTH), BUCKETS - 1)].append(q)
    astar(buckets[0][0]), theta(buckets[0][0])  # compile / load both kernels

    def best(fn, q):
        out = math.inf
        for _ in range(REPEATS):
            t0 = time.thread_time()
            res = fn(q)
            out = min(out, time.thread_time() - t0)
        return out, res

    print(f"city map {grid.width}x{grid.height}, {grid.obstacle_ratio:.1%} occupied; load average {os.getloadavg()[0]:.1f}")
    worst = 0.0
    for b, qs in buckets.items():
        if not qs:
            continue
        ta, tt, ea, et = [], [], 0, 0
        for q in qs:
            t, (la, e) = best(astar, q)
            ta.append(t)
            ea += e
            t, (lt, e) = best(theta, q)
            tt.append(t)
            et += e
            if lt > la + 1e-9:
                sys.exit(f"Theta* longer than A* on {q}")
        ratio = statistics.median(tt) / statistics.median(ta)
        worst = max(worst, ratio)
        label = f"{b * WIDTH}-{(b + 1) * WIDTH}" if b < BUCKETS - 1 else f">= {b * WIDTH}"
        print(f"  length {label:>9}: {len(qs):3d} queries, A* {statistics.median(ta) * 1e3:7.2f} ms, Theta* "
              f"{statistics.median(tt) * 1e3:7.2f} ms = {ratio:4.2f}x, Theta* expansions {et / ea:4.2f}x A*'s")
    print(f"worst bucket {worst:.2f}x (target <= {TARGET:g}x: {'met' if worst <= TARGET else 'MISSED'})")


if __name__ == "__main__":
    main()
