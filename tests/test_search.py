"""The exact oracle: A*/Dijkstra against Moving AI optima, the IQACO map optima and networkx; Theta* bounds."""
from __future__ import annotations

import math

import networkx as nx
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from planbench import GridMap, Problem, check_path, read_map
from planbench.formats import format_for
from tests.conftest import shared_map

SQRT2 = math.sqrt(2)


def _plan(reg, name, problem):
    return reg.planner(name)().plan(problem)


@pytest.mark.parametrize("planner", ["astar", "dijkstra"])
def test_scen_optima_every_line(reg, planner):
    scen = shared_map("movingai/random-32-32-20-random-1.scen")
    grid = read_map(scen, reg.formats)
    lines = format_for(scen, reg.formats).scenarios(scen)
    assert len(lines) == 409
    worst = 0.0
    for s in lines:
        res = _plan(reg, planner, Problem(grid, s.start, s.goal))
        assert res.solved
        worst = max(worst, abs(res.path.length - s.optimum))
        assert check_path(res.path, Problem(grid, s.start, s.goal)).valid
    assert worst < 1e-6


def test_iqaco_40_optimum_both_rules(reg):
    grid = read_map(shared_map("iqaco/map_base_40.txt"), reg.formats)
    cut = _plan(reg, "astar", Problem(grid.with_diagonal("cut"), (0, 0), (39, 39)))
    nocut = _plan(reg, "astar", Problem(grid, (0, 0), (39, 39)))
    assert abs(cut.path.length - (12 + 33 * SQRT2)) < 1e-9
    assert round(nocut.path.length, 3) == 65.698
    assert nocut.path.length > cut.path.length


def _nx_graph(grid: GridMap) -> nx.Graph:
    g = nx.Graph()
    for y in range(grid.height):
        for x in range(grid.width):
            if grid.is_free(x, y):
                g.add_node((x, y))
                for nx_, ny_ in grid.neighbours(x, y):
                    g.add_edge((x, y), (nx_, ny_), weight=math.hypot(nx_ - x, ny_ - y))
    return g


maps = st.tuples(st.integers(3, 14), st.integers(3, 14), st.floats(0.0, 0.45), st.integers(0, 2**31 - 1),
                 st.sampled_from(["cut", "no-cut"]))


def _random_problem(h, w, ratio, seed, rule):
    rng = np.random.default_rng(seed)
    occ = rng.random((h, w)) < ratio
    occ[0, 0] = occ[h - 1, w - 1] = False
    return Problem(GridMap(occ, diagonal=rule), (0, 0), (w - 1, h - 1))


@settings(max_examples=150, deadline=None)
@given(maps)
def test_astar_dijkstra_equal_networkx(reg, spec):
    problem = _random_problem(*spec)
    g = _nx_graph(problem.map)
    try:
        ref = nx.shortest_path_length(g, problem.start, problem.goal, weight="weight")
    except nx.NetworkXNoPath:
        ref = math.inf
    for name in ("astar", "dijkstra"):
        res = _plan(reg, name, problem)
        got = res.path.length if res.path is not None else math.inf
        assert got == pytest.approx(ref, abs=1e-9) if math.isfinite(ref) else got == math.inf
        if res.path is not None:
            assert check_path(res.path, problem).valid


@settings(max_examples=150, deadline=None)
@given(maps)
def test_thetastar_never_longer_and_refereed(reg, spec):
    problem = _random_problem(*spec)
    a = _plan(reg, "astar", problem)
    t = _plan(reg, "thetastar", problem)
    assert (a.path is None) == (t.path is None)
    if a.path is not None:
        assert t.path.length <= a.path.length + 1e-9
        v = check_path(t.path, problem)
        assert v.valid, v.reason


def test_thetastar_straight_line_on_open_map(reg):
    problem = Problem(GridMap(np.zeros((20, 30), bool)), (0, 0), (29, 19))
    t = _plan(reg, "thetastar", problem)
    assert t.path.length == pytest.approx(math.hypot(29, 19), abs=1e-9)
    assert len(t.path) == 2


def test_unreachable_goal_fails(reg):
    occ = np.zeros((5, 5), bool)
    occ[:, 2] = True
    res = _plan(reg, "astar", Problem(GridMap(occ), (0, 0), (4, 4)))
    assert res.status == "failed" and res.path is None


def test_searches_resume_exactly_when_the_heap_grows():
    """A one-row heap grows many times mid-search; lengths, expansions and parents equal a roomy heap's."""
    from planbench_search import kernels

    rng = np.random.default_rng(4)  # reachable, and its heap grows nine times from one row
    occ = rng.random((60, 70)) < 0.25
    occ[0, 0] = occ[59, 69] = False
    grid = GridMap(occ)
    n = grid.height * grid.width
    mask, occ = grid.move_mask, grid.occupied
    for search in ("astar", "thetastar"):
        out = []
        for rows in (1, n):
            g, parent = np.empty(n), np.zeros(n, dtype=np.int64)
            if search == "astar":
                L, e, heap = kernels.astar(mask, grid.width, 0, 0, 69, 59, kernels.H_OCTILE, g, parent, np.empty((rows, 3)))
            else:
                L, e, heap = kernels.thetastar(occ, False, mask, 0, 0, 69, 59, g, parent, np.empty((rows, 3)))
            out.append((L, e, parent.copy(), heap.shape[0]))
        (L1, e1, p1, grown), (L2, e2, p2, _) = out
        assert math.isfinite(L1) and L1 == L2 and e1 == e2 and np.array_equal(p1, p2), search
        assert grown >= 16, search  # it did grow
    small = kernels.distance_field(mask, 1, 2, 0, 0)  # a 2-cell map: the heap starts smaller than ROOM
    assert small.shape == (1, 2)
