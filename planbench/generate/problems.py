"""Start/goal pairs on a map, connected under its corner rule and spread over Moving AI-style length buckets.

Moving AI numbers a scenario's bucket floor(optimal length / 4); a family's problems are drawn so that
their buckets run from the shortest to the longest the map offers, as its scenario sets do.
"""
from __future__ import annotations

import math

import numpy as np

from planbench.core.gridmap import MOVE_COST, MOVES, GridMap

BUCKET_WIDTH = 4.0


def bucket_of(optimum: float) -> int:
    """Moving AI's bucket of a problem: floor(optimal length / 4)."""
    return int(math.floor(optimum / BUCKET_WIDTH)) if math.isfinite(optimum) else -1


def move_graph(grid: GridMap):
    """The legal 8-connected moves of the map under its corner rule, as a sparse graph over cells y * W + x."""
    from scipy.sparse import csr_matrix  # here, not at import: `plan` and the harness's workers never need scipy

    h, w = grid.occupied.shape
    mask = grid.move_mask
    src, dst, cost = [], [], []
    cells = np.arange(h * w)
    for d, (dx, dy) in enumerate(MOVES):
        ok = cells[(mask >> d) & 1 == 1]
        src.append(ok)
        dst.append(ok + int(dx) + int(dy) * w)
        cost.append(np.full(len(ok), MOVE_COST[d]))
    return csr_matrix((np.concatenate(cost), (np.concatenate(src), np.concatenate(dst))), shape=(h * w, h * w))


def pick_problems(grid: GridMap, count: int, rng: np.random.Generator) -> list[tuple[tuple[int, int], tuple[int, int]]]:
    """``count`` distinct (start, goal) cell pairs, each goal reachable from its start, problem k aimed at the
    (k + 0.5) / count quantile of the bucket range its start offers; [] when no two free cells are connected."""
    from scipy.sparse.csgraph import connected_components, dijkstra

    h, w = grid.occupied.shape
    graph = move_graph(grid)
    _, label = connected_components(graph, directed=False)
    free = np.flatnonzero(~grid.occupied.reshape(-1))
    sizes = np.bincount(label[free], minlength=label.max() + 1)
    starts = free[sizes[label[free]] >= 2]
    if len(starts) == 0 or int((sizes * (sizes - 1)).sum()) < count:  # fewer connected (start, goal) pairs than asked
        return []
    out: list[tuple[tuple[int, int], tuple[int, int]]] = []
    for k in range(count):
        for _attempt in range(64):
            s = int(starts[rng.integers(len(starts))])
            dist = dijkstra(graph, indices=s)
            reach = np.flatnonzero(np.isfinite(dist) & (dist > 0))
            buckets = np.floor(dist[reach] / BUCKET_WIDTH).astype(np.int64)
            levels = np.unique(buckets)
            target = levels[min(int((k + 0.5) / count * len(levels)), len(levels) - 1)]
            choice = reach[buckets == target]
            g = int(choice[rng.integers(len(choice))])
            pair = ((s % w, s // w), (g % w, g // w))
            if pair not in out:
                out.append(pair)
                break
    return out
