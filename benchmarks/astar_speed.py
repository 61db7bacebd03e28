"""A* time per query on a 512x512 map with 20% random obstacles, beside networkx's astar_path.

Prints median milliseconds per query for both and the speed-up. Target: median <= 20 ms, >= 10x networkx.
"""
from __future__ import annotations

import math
import statistics
import time

import networkx as nx
import numpy as np

from planbench import GridMap, Problem
from planbench_search import AStar

SIZE, RATIO, QUERIES, NX_QUERIES, SEED = 512, 0.20, 40, 16, 7


def grid_graph(grid: GridMap) -> nx.Graph:
    g = nx.Graph()
    free = ~grid.occupied
    for y, x in zip(*np.nonzero(free)):
        for nx_, ny_ in grid.neighbours(int(x), int(y)):
            g.add_edge((int(x), int(y)), (nx_, ny_), weight=math.hypot(nx_ - x, ny_ - y))
    return g


def main() -> None:
    rng = np.random.default_rng(SEED)
    occ = rng.random((SIZE, SIZE)) < RATIO
    grid = GridMap(occ, name="random-512")
    free = np.argwhere(~occ)
    pairs = []
    while len(pairs) < QUERIES:
        a, b = free[rng.integers(len(free), size=2)]
        if abs(a - b).sum() > SIZE // 2:
            pairs.append(((int(a[1]), int(a[0])), (int(b[1]), int(b[0]))))
    planner = AStar()
    planner.plan(Problem(grid, *pairs[0]))  # JIT warm-up
    ours, lengths = [], []
    for s, g in pairs:
        t0 = time.perf_counter()
        r = planner.plan(Problem(grid, s, g))
        ours.append(time.perf_counter() - t0)
        lengths.append(r.path.length if r.path is not None else math.inf)
    solvable = [i for i, L in enumerate(lengths) if math.isfinite(L)]
    print(f"{len(solvable)} of {QUERIES} queries reachable; networkx runs on the first {NX_QUERIES} of those")
    graph = grid_graph(grid)

    def octile(a, b):
        dx, dy = abs(a[0] - b[0]), abs(a[1] - b[1])
        return dx + dy + (math.sqrt(2) - 2) * min(dx, dy)

    theirs = []
    same = solvable[:NX_QUERIES]
    for s, g, ref in ((*pairs[i], lengths[i]) for i in same):
        t0 = time.perf_counter()
        path = nx.astar_path(graph, s, g, heuristic=octile, weight="weight")
        theirs.append(time.perf_counter() - t0)
        got = sum(math.hypot(a[0] - b[0], a[1] - b[1]) for a, b in zip(path, path[1:]))
        assert abs(got - ref) < 1e-6, (got, ref)
    m_ours, m_nx = statistics.median(ours) * 1e3, statistics.median(theirs) * 1e3
    m_same = statistics.median(ours[i] for i in same) * 1e3
    ratio = statistics.median(t / ours[i] for t, i in zip(theirs, same))
    print(f"A* on {SIZE}x{SIZE}, {RATIO:.0%} random obstacles, {QUERIES} queries (networkx: the first {NX_QUERIES})")
    print(f"planbench astar : median {m_ours:8.2f} ms/query ({m_same:.2f} ms on networkx's {NX_QUERIES})")
    print(f"networkx astar  : median {m_nx:8.2f} ms/query")
    print(f"speed-up        : {ratio:8.1f}x  median per query on the same queries (same lengths, checked)")


if __name__ == "__main__":
    main()
