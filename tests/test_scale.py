"""Issue 11, item 7 (scale): the faster clearance, line of sight and per-map caches give the same numbers as before."""
from __future__ import annotations

import math

import numpy as np
import pytest

from planbench import GridMap, Path, Problem, check_path
from planbench.core.raycast import clearance_at, segment_collides
from planbench.harness.tasks import GRID_CACHE, grid_of, pack
from planbench.metrics import CLEARANCE_STEP, min_clearance, sample_polyline
from planbench_search import kernels


def brute_clearance(occ: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """The definition itself: distance from each point to every occupied square and to the map edge."""
    h, w = occ.shape
    ys, xs = np.nonzero(occ)
    out = np.minimum(np.minimum(pts[:, 0], w - pts[:, 0]), np.minimum(pts[:, 1], h - pts[:, 1]))
    if len(xs):
        gx = np.maximum.reduce([xs[None, :] - pts[:, :1], np.zeros((len(pts), len(xs))), pts[:, :1] - (xs[None, :] + 1)])
        gy = np.maximum.reduce([ys[None, :] - pts[:, 1:], np.zeros((len(pts), len(xs))), pts[:, 1:] - (ys[None, :] + 1)])
        out = np.minimum(out, np.sqrt(gx * gx + gy * gy).min(axis=1))
    return np.maximum(out, 0.0)


def _random_map(rng, h=None, w=None) -> np.ndarray:
    h = h or int(rng.integers(3, 40))
    w = w or int(rng.integers(3, 40))
    return rng.random((h, w)) < rng.choice([0.0, 0.02, 0.1, 0.3, 0.6, 1.0])


def _random_points(rng, occ: np.ndarray, n: int) -> np.ndarray:
    h, w = occ.shape
    pts = rng.uniform([0, 0], [w, h], size=(n, 2))
    k = n // 4  # on cell corners, edges and centres too, where bounds and ties are tight
    pts[:k] = np.round(pts[:k] * 2) / 2
    return pts


def test_min_clearance_equals_the_definition_on_random_maps_and_paths():
    rng = np.random.default_rng(11)
    for _ in range(150):
        occ = _random_map(rng)
        grid = GridMap(occ)
        pts = _random_points(rng, occ, int(rng.integers(1, 60)))
        ref = brute_clearance(occ, pts)
        assert np.abs(clearance_at(occ, pts) - ref).max() <= 1e-12
        assert grid.min_clearance(pts) == clearance_at(occ, pts).min()  # bit for bit: the same exact values
        assert abs(grid.min_clearance(pts) - ref.min()) <= 1e-12


def test_min_clearance_metric_on_paths_through_open_ground():
    """Long polylines far from obstacles, where the distance field prunes most samples, against the definition."""
    rng = np.random.default_rng(5)
    occ = np.zeros((120, 150), dtype=bool)
    occ[30:34, 20:130] = True
    occ[70:100, 60:64] = True
    occ[rng.integers(0, 120, 12), rng.integers(0, 150, 12)] = True
    grid = GridMap(occ)
    for _ in range(12):
        pts = rng.uniform([1, 1], [149, 119], size=(int(rng.integers(2, 8)), 2))
        path = Path(pts)
        samples = sample_polyline(pts, CLEARANCE_STEP)
        got = min_clearance(path, Problem(grid, (0, 0), (1, 0)))
        assert got == clearance_at(occ, samples).min()
        assert abs(got - brute_clearance(occ, samples).min()) <= 1e-12


def test_min_clearance_edge_cases():
    empty = GridMap(np.zeros((6, 9), dtype=bool))
    assert np.isinf(empty.centre_distance).all()
    assert empty.min_clearance([[4.5, 3.0], [2.0, 2.5]]) == 2.0  # only the map edge is near
    full = GridMap(np.ones((4, 4), dtype=bool))
    assert full.min_clearance([[1.5, 1.5]]) == 0.0
    grid = GridMap(np.eye(5, dtype=bool))
    assert grid.min_clearance([[0.0, 3.0]]) == 0.0  # on the edge
    assert grid.min_clearance([[-1.0, 3.0], [2.5, 0.5]]) == 0.0  # outside counts as touching, like clearance()
    assert grid.min_clearance(np.zeros((0, 2))) == math.inf


def test_centre_line_of_sight_equals_the_exact_segment_test():
    rng = np.random.default_rng(3)
    checked = 0
    for _ in range(120):
        occ = _random_map(rng)
        h, w = occ.shape
        for _ in range(60):
            x0, x1 = (int(v) for v in rng.integers(0, w, 2))
            y0, y1 = (int(v) for v in rng.integers(0, h, 2))
            for closed in (True, False):
                ref = segment_collides(occ, x0 + 0.5, y0 + 0.5, x1 + 0.5, y1 + 0.5, closed)
                assert kernels.centres_collide(occ, x0, y0, x1, y1, closed) == ref, (occ.tolist(), x0, y0, x1, y1, closed)
                checked += 1
    assert checked == 120 * 60 * 2


def reference_thetastar(grid: GridMap, start, goal):
    """The Theta* kernel as it was before the speed-up: a float line-of-sight test for every neighbour."""
    occ, mask, h, w = grid.occupied, grid.move_mask, grid.height, grid.width
    (sx, sy), (gx, gy) = start, goal
    g = np.full(h * w, np.inf)
    parent = np.zeros(h * w, dtype=np.int64)
    heap = np.empty((8 * h * w + 1, 3))
    s, goal_id = sy * w + sx, gy * w + gx
    g[s] = 0.0
    parent[s] = s
    n = kernels._push(heap, 0, math.hypot(gx - sx, gy - sy), 0.0, s)
    expanded = 0
    while n > 0:
        f_min, gu, u = heap[0, 0], heap[0, 1], int(heap[0, 2])
        n = kernels._pop(heap, n)
        if gu > g[u]:
            continue
        if f_min >= g[goal_id] - 1e-12:
            break
        expanded += 1
        ux, uy, p = u % w, u // w, parent[u]
        px, py = p % w, p // w
        for d in range(8):
            if not (mask[u] >> d) & 1:
                continue
            vx, vy = ux + kernels.DX[d], uy + kernels.DY[d]
            v = vy * w + vx
            cand, par = gu + kernels.COST[d], u
            if p != u:
                via = g[p] + math.hypot(vx - px, vy - py)
                if via < cand and not segment_collides(occ, px + 0.5, py + 0.5, vx + 0.5, vy + 0.5, not grid.cut):
                    cand, par = via, p
            if cand < g[v] - 1e-12:
                g[v], parent[v] = cand, par
                n = kernels._push(heap, n, cand + math.hypot(gx - vx, gy - vy), cand, v)
    cells = kernels.trace(parent, w, sx, sy, gx, gy) if np.isfinite(g[goal_id]) else None
    return g[goal_id], expanded, cells


def test_thetastar_same_as_before_never_longer_than_astar_and_refereed(reg):
    rng = np.random.default_rng(8)
    theta, astar = reg.planner("thetastar")(), reg.planner("astar")()
    compared = 0
    for i in range(40):
        occ = rng.random((int(rng.integers(4, 24)), int(rng.integers(4, 24)))) < 0.25
        grid = GridMap(occ, diagonal="cut" if i % 2 else "no-cut")
        free = np.argwhere(~occ)
        if len(free) < 2:
            continue
        a, b = free[rng.choice(len(free), 2, replace=False)]
        problem = Problem(grid, (int(a[1]), int(a[0])), (int(b[1]), int(b[0])))
        length, expanded, cells = reference_thetastar(grid, problem.start, problem.goal)
        t, opt = theta.plan(problem), astar.plan(problem)
        assert t.info["expanded"] == expanded
        if cells is None:
            assert t.path is None and opt.path is None
            continue
        assert np.array_equal(t.path.points, cells + 0.5) and t.path.length == pytest.approx(length, abs=1e-12)
        assert t.path.length <= opt.path.length + 1e-9
        assert check_path(t.path, problem).valid
        compared += 1
    assert compared >= 30


def test_grid_of_keeps_one_map_per_content_and_rule():
    occ = np.zeros((5, 5), dtype=bool)
    occ[1, 2] = occ[2, 1] = True
    packed = pack(GridMap(occ))
    nocut = grid_of(packed, (5, 5), "m", "no-cut")
    assert grid_of(packed, (5, 5), "m", "no-cut") is nocut
    cut = grid_of(packed, (5, 5), "m", "cut")
    assert cut is not nocut and cut.diagonal == "cut" and np.array_equal(cut.occupied, occ)
    other = occ.copy()
    other[4, 4] = True
    assert grid_of(pack(GridMap(other)), (5, 5), "m", "no-cut").occupied[4, 4]
    # The referee's verdicts on a cached map are those on a fresh one, valid and invalid paths alike.
    diagonal = Path.from_cells([[1, 1], [2, 2]])  # between the two obstacles' corners
    straight = Path.from_cells([[0, 0], [1, 0], [1, 1]])
    into = Path.from_cells([[1, 1], [2, 1], [3, 1]])  # through an obstacle
    for path in (diagonal, straight, into):
        for grid in (nocut, cut):
            fresh = GridMap(occ, diagonal=grid.diagonal)
            start, goal = tuple(path.cells[0]), tuple(path.cells[-1])
            assert check_path(path, Problem(grid, start, goal)) == check_path(path, Problem(fresh, start, goal))
    assert not check_path(diagonal, Problem(nocut, (1, 1), (2, 2))) and check_path(diagonal, Problem(cut, (1, 1), (2, 2)))
    for k in range(GRID_CACHE + 2):  # the cache stays bounded
        grid_of(packed, (5, 5), f"name{k}", "cut")
    assert grid_of(packed, (5, 5), "m", "no-cut") is not nocut
