"""Theta* against A* per length bucket on 512x512 city maps, and where Theta*'s time goes.

Maps: the generated city map of suite_scale.py and, when ../shared/maps holds it, Moving AI's Boston_1_1024 street
map brought to 512x512 (a cell is blocked when any of the four it covers is). Queries are drawn at random and
binned by their A* optimum (buckets of 100 cells, up to --per-bucket each); each query is timed in thread CPU time,
best of 3, both kernels alternating. Prints per bucket the median time of each, their ratio (target <= 3x in every
bucket, issue 31) and Theta*'s breakdown from its counters (kernels.thetastar's ``stats``): expansions against
A*'s, re-expansions (nodes re-opened after their g improved), stale heap entries, square roots of shortcut
lengths, line-of-sight tests (share blocked, cells walked) and the share of Theta*'s time in those tests (timed
apart by replaying the logged tests) and in square roots (their count at the measured cost of one).
"""
from __future__ import annotations

import argparse
import math
import os
import statistics
import sys
import time
from pathlib import Path

import numba
import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from suite_scale import city_map  # noqa: E402  (the same map as the suite's scale benchmark)

from planbench import GridMap, read_map  # noqa: E402
from planbench_search import kernels  # noqa: E402

WIDTH, BUCKETS, SEED, REPEATS, TARGET = 100, 7, 5, 3, 3.0
BOSTON = Path(__file__).resolve().parents[2] / "shared" / "maps" / "movingai" / "Boston_1_1024.map"
LOG = 1 << 20  # line-of-sight tests logged per query


@numba.njit(cache=True)
def _replay(occ, log, n, closed):
    """Run n logged line-of-sight tests as the kernel does (new node first); returns how many were blocked."""
    blocked = 0
    for k in range(n):
        i = kernels.ST_N + 4 * k
        blocked += kernels.centres_collide(occ, log[i + 2], log[i + 3], log[i], log[i + 1], closed)
    return blocked


@numba.njit(cache=True)
def _roots(n, w):
    """n square roots of shortcut lengths as the kernel takes them (math.hypot of cell differences)."""
    acc = 0.0
    for k in range(n):
        acc += math.hypot(k % w, (k * 7) % w)
    return acc


def maps() -> list[GridMap]:
    out = [GridMap(city_map(), name="generated city 512")]
    if BOSTON.is_file():
        big = read_map(BOSTON).occupied
        h, w = big.shape[0] // 2, big.shape[1] // 2
        small = big[: 2 * h, : 2 * w].reshape(h, 2, w, 2).any(axis=(1, 3))
        out.append(GridMap(small, name="Boston_1_1024 at 512"))
    return out


def bucket_queries(grid: GridMap, per_bucket: int, astar) -> dict[int, list[tuple[int, int, int, int]]]:
    rng = np.random.default_rng(SEED)
    free = np.argwhere(~grid.occupied)
    buckets: dict[int, list[tuple[int, int, int, int]]] = {b: [] for b in range(BUCKETS)}
    tries = 0
    while any(len(v) < per_bucket for v in buckets.values()) and tries < 20000:
        tries += 1
        a, b = free[rng.integers(len(free), size=2)]
        q = (int(a[1]), int(a[0]), int(b[1]), int(b[0]))
        length, _ = astar(q)
        k = min(int(length // WIDTH), BUCKETS - 1) if math.isfinite(length) else -1
        if k >= 0 and len(buckets[k]) < per_bucket:
            buckets[k].append(q)
    return buckets


def best(fn, q):
    out = math.inf
    for _ in range(REPEATS):
        t0 = time.thread_time()
        res = fn(q)
        out = min(out, time.thread_time() - t0)
    return out, res


def one_map(grid: GridMap, per_bucket: int) -> float:
    ws = kernels.Workspace.for_shape(grid.height, grid.width)
    occ, cut, mask, w = grid.occupied, grid.cut, grid.move_mask, grid.width
    stats = np.zeros(kernels.ST_N + 4 * LOG, dtype=np.int64)

    def astar(q):
        length, expanded, ws.heap = kernels.astar(mask, w, *q, kernels.H_OCTILE, ws.g, ws.parent, ws.heap)
        return length, expanded

    def theta(q, counters=kernels.NO_STATS):
        length, expanded, ws.heap = kernels.thetastar(occ, cut, mask, *q, ws.g, ws.parent, ws.heap, 0.0, counters)
        return length, expanded

    buckets = bucket_queries(grid, per_bucket, astar)
    q0 = buckets[0][0]
    astar(q0), theta(q0), theta(q0, stats), _replay(occ, stats, 1, not cut), _roots(10, 7)  # compile / load
    t0 = time.thread_time()
    _roots(1_000_000, w)
    root_s = (time.thread_time() - t0) / 1_000_000
    print(f"{grid.name}: {grid.width}x{grid.height}, {grid.obstacle_ratio:.1%} occupied; "
          f"load average {os.getloadavg()[0]:.1f}")
    worst = 0.0
    for b, qs in buckets.items():
        if not qs:
            continue
        ta, tt, ea, et = [], [], 0, 0
        c = np.zeros(kernels.ST_N)
        sight_s, sight_share, root_share, cells = [], [], [], 0
        for q in qs:
            t, (la, e) = best(astar, q)
            ta.append(t)
            ea += e
            t, (lt, e) = best(theta, q)
            tt.append(t)
            et += e
            if lt > la + 1e-9:
                sys.exit(f"Theta* longer than A* on {q}")
            theta(q, stats)
            c += stats[: kernels.ST_N]
            n = min(int(stats[kernels.ST_SIGHT]), LOG)
            t0 = time.thread_time()
            _replay(occ, stats, n, not cut)
            sight_share.append((time.thread_time() - t0) / t)
            root_share.append(stats[kernels.ST_VIA] * root_s / t)
            log = stats[kernels.ST_N : kernels.ST_N + 4 * n].reshape(n, 4)
            cells += int(np.maximum(np.abs(log[:, 2] - log[:, 0]), np.abs(log[:, 3] - log[:, 1])).sum())
        ratio = statistics.median(tt) / statistics.median(ta)
        worst = max(worst, ratio)
        label = f"{b * WIDTH}-{(b + 1) * WIDTH}" if b < BUCKETS - 1 else f">= {b * WIDTH}"
        exp = c[kernels.ST_EXPANDED]
        print(f"  length {label:>9}: {len(qs):3d} queries, A* {statistics.median(ta) * 1e3:6.2f} ms, Theta* "
              f"{statistics.median(tt) * 1e3:6.2f} ms = {ratio:4.2f}x; Theta* expands {et / ea:4.2f}x A*'s "
              f"({c[kernels.ST_REEXPANDED] / exp:5.1%} re-expansions, {c[kernels.ST_STALE] / exp:4.2f} stale pops and "
              f"{c[kernels.ST_PUSHES] / exp:4.2f} pushes per expansion)")
        print(f"  {'':>16}  per expansion {c[kernels.ST_VIA] / exp:4.2f} square roots ({statistics.median(root_share):5.1%}"
              f" of the time) and {c[kernels.ST_SIGHT] / exp:4.2f} sight tests ({c[kernels.ST_BLOCKED] / max(c[kernels.ST_SIGHT], 1):5.1%}"
              f" blocked, {cells / max(c[kernels.ST_SIGHT], 1):5.1f} cells long; {statistics.median(sight_share):5.1%} of the"
              f" time); heap and relaxation the rest")
    print(f"  worst bucket {worst:.2f}x (target <= {TARGET:g}x: {'met' if worst <= TARGET else 'MISSED'})")
    return worst


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--per-bucket", type=int, default=40, help="queries per length bucket")
    args = ap.parse_args()
    worst = max(one_map(grid, args.per_bucket) for grid in maps())
    print(f"worst bucket over all maps {worst:.2f}x (target <= {TARGET:g}x: {'met' if worst <= TARGET else 'MISSED'})")


if __name__ == "__main__":
    main()
