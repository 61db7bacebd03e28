"""The continuous optimum (planbench.visibility): exact for a point robot, a proven lower bound for a disc, and never
above a path the referee accepts."""
from __future__ import annotations

import itertools
import math
from fractions import Fraction as F
from pathlib import Path as FsPath

import networkx as nx
import numpy as np
import pytest

from planbench import metrics
from planbench.core.gridmap import GridMap
from planbench.core.model import Path, Problem
from planbench.referee import CLEARANCE_TOL, check_path
from planbench.visibility import (CLEARANCE_STEP, ENDPOINT_SLACK, continuous_optimum, disc_growth, solve)

ROOT = FsPath(__file__).resolve().parents[1]


# ---- an independent computation: every lattice point a vertex, exact rational geometry, networkx Dijkstra ----------

def _blocked(occ, x, y) -> bool:
    h, w = occ.shape
    return not (0 <= x < w and 0 <= y < h) or bool(occ[y, x])


def _enters_open_square(a, b, X, Y) -> bool:
    """Segment a-b meets the open square (X, X+1) x (Y, Y+1): a Liang-Barsky clip with strict bounds, in fractions."""
    lo, hi = F(0), F(1)
    for p, q, low, high in ((a[0], b[0], X, X + 1), (a[1], b[1], Y, Y + 1)):
        d = q - p
        if d == 0:
            if not (low < p < high):
                return False
            continue
        t1, t2 = (low - p) / d, (high - p) / d
        if t1 > t2:
            t1, t2 = t2, t1
        lo, hi = max(lo, t1), min(hi, t2)
    return lo < hi


def _pinch(occ, X, Y) -> bool:
    """Two squares touch only at the corner (X, Y): under no-cut a path cannot pass it, so it is no vertex either."""
    quad = [_blocked(occ, X - 1, Y - 1), _blocked(occ, X, Y - 1), _blocked(occ, X - 1, Y), _blocked(occ, X, Y)]
    return quad in ([True, False, False, True], [False, True, True, False])


def _visible(occ, a, b, cut: bool) -> bool:
    h, w = occ.shape
    xs = range(math.floor(min(a[0], b[0])) - 1, math.ceil(max(a[0], b[0])) + 1)
    ys = range(math.floor(min(a[1], b[1])) - 1, math.ceil(max(a[1], b[1])) + 1)
    for X in xs:
        for Y in ys:
            if _blocked(occ, X, Y) and _enters_open_square(a, b, X, Y):
                return False
    # along a grid line between two obstacle squares: no free side to run along
    for k in (0, 1):
        if a[k] == b[k] and a[k].denominator == 1:
            L = int(a[k])
            lo, hi = sorted((a[1 - k], b[1 - k]))
            for c in range(math.floor(lo), math.ceil(hi)):
                cells = [(L - 1, c), (L, c)] if k == 0 else [(c, L - 1), (c, L)]
                if all(_blocked(occ, *cell) for cell in cells):
                    return False
    if not cut:  # no-cut: never through a corner where two squares touch diagonally
        for X in xs:
            for Y in ys:
                if not _pinch(occ, X, Y):
                    continue
                cross = (b[0] - a[0]) * (Y - a[1]) - (b[1] - a[1]) * (X - a[0])
                dot = (X - a[0]) * (b[0] - a[0]) + (Y - a[1]) * (b[1] - a[1])
                n = (b[0] - a[0]) ** 2 + (b[1] - a[1]) ** 2
                if cross == 0 and 0 < dot < n:
                    return False
    return True


def brute_force(occ, start, goal, cut: bool) -> float:
    h, w = occ.shape
    pts = [(F(x), F(y)) for x in range(w + 1) for y in range(h + 1) if cut or not _pinch(occ, x, y)]
    s = (F(2 * start[0] + 1, 2), F(2 * start[1] + 1, 2))
    g = (F(2 * goal[0] + 1, 2), F(2 * goal[1] + 1, 2))
    pts += [s, g]
    G = nx.Graph()
    for a, b in itertools.combinations(pts, 2):
        if _visible(occ, a, b, cut):
            G.add_edge(a, b, weight=math.hypot(float(a[0] - b[0]), float(a[1] - b[1])))
    try:
        return nx.dijkstra_path_length(G, s, g)
    except (nx.NetworkXNoPath, nx.NodeNotFound):
        return math.inf


def _random_problem(rng, size, density, rule):
    while True:
        occ = rng.random((size, size)) < density
        free = np.argwhere(~occ)
        if len(free) < 2:
            continue
        i, j = rng.choice(len(free), 2, replace=False)
        (sy, sx), (gy, gx) = free[i], free[j]
        return occ, Problem(GridMap(occ, diagonal=rule), (int(sx), int(sy)), (int(gx), int(gy)))


@pytest.mark.parametrize("rule", ["cut", "no-cut"])
def test_point_robot_matches_brute_force_on_random_small_maps(rule):
    rng = np.random.default_rng(7 if rule == "cut" else 8)
    finite = 0
    for _ in range(10):
        occ, p = _random_problem(rng, 5, 0.3, rule)
        want = brute_force(occ, p.start, p.goal, rule == "cut")
        got = solve(p).exact
        assert (math.isinf(want) and math.isinf(got)) or abs(got - want) < 1e-9, (occ.astype(int), p.start, p.goal)
        finite += math.isfinite(want)
    assert finite >= 5


def test_corner_rule_decides_the_diagonal_squeeze():
    # squares (2, 1) and (1, 2) touch at the corner (2, 2); start (1, 1), goal (2, 2) sit on either side of it
    occ = np.zeros((5, 5), bool)
    occ[1, 2] = occ[2, 1] = True
    cut = solve(Problem(GridMap(occ, diagonal="cut"), (1, 1), (2, 2))).exact
    nocut = solve(Problem(GridMap(occ, diagonal="no-cut"), (1, 1), (2, 2))).exact
    assert cut == pytest.approx(math.sqrt(2), abs=1e-12)
    # no-cut goes round square (2, 1): (1.5,1.5) -> (3,1) -> (3,2)... the brute force agrees
    assert nocut == pytest.approx(brute_force(occ, (1, 1), (2, 2), cut=False), abs=1e-9)
    assert nocut > cut + 0.5


def test_open_map_is_the_straight_line():
    p = Problem(GridMap(np.zeros((20, 30), bool)), (0, 0), (29, 13))
    r = solve(p)
    assert r.exact == pytest.approx(math.hypot(29, 13), abs=1e-12)
    assert r.length == pytest.approx(r.exact - ENDPOINT_SLACK, abs=1e-15)
    assert continuous_optimum(p) == r.length


def test_one_obstacle_detour_round_its_corner():
    occ = np.zeros((10, 10), bool)
    occ[3:7, 4] = True  # a wall x in [4, 5], y in [3, 7]
    r = solve(Problem(GridMap(occ), (2, 5), (7, 5)))
    want = math.hypot(1.5, 1.5) + 1.0 + math.hypot(2.5, 1.5)  # via the corners (4, 7) and (5, 7)
    assert r.exact == pytest.approx(want, abs=1e-12)
    assert np.allclose(r.points, [[2.5, 5.5], [4, 7], [5, 7], [7.5, 5.5]])


def test_referee_refuses_a_grid_line_through_a_wall():
    """Under cut the referee let a segment run along the grid line between two obstacle squares (it enters neither
    interior): a path through a solid wall, shorter than the continuous optimum."""
    occ = np.zeros((8, 8), bool)
    occ[0:7, 3:5] = True  # squares x 3..4, y 0..6
    grid = GridMap(occ, diagonal="cut")
    assert not grid.segment_free((4.0, 0.2), (4.0, 3.5))  # between columns 3 and 4
    assert not grid.segment_free((3.2, 2.0), (4.8, 2.0))  # between rows 1 and 2
    assert not grid.segment_free((3.2, 0.0), (4.8, 0.0))  # between row 0 and the outside
    assert grid.segment_free((2.0, 7.0), (6.0, 7.0))  # along the wall's free side: allowed under cut
    assert grid.segment_free((3.0, 0.5), (3.0, 6.5))  # along its left side
    p = Problem(grid, (1, 0), (6, 0))
    through = Path([[1.5, 0.5], [3.0, 0.5], [3.0, 3.0], [4.0, 3.0], [4.0, 0.0], [5.0, 0.0], [5.0, 0.5], [6.5, 0.5]])
    assert not check_path(through, p)
    assert through.length < continuous_optimum(p)


def test_no_grid_line_through_a_wall():
    # a wall two squares thick: the grid line between them is no corridor
    occ = np.zeros((8, 8), bool)
    occ[0:7, 3:5] = True
    r = solve(Problem(GridMap(occ, diagonal="cut"), (1, 0), (6, 0)))
    assert r.exact == pytest.approx(brute_force(occ, (1, 0), (6, 0), cut=True), abs=1e-9)
    assert r.exact > 10


@pytest.mark.parametrize("rule", ["cut", "no-cut"])
def test_the_exact_path_is_the_limit_of_accepted_paths(rule):
    """Pushed 1e-6 off the corners it grazes, the optimal path is one the referee accepts: the optimum is tight."""
    rng = np.random.default_rng(3)
    checked = 0
    for _ in range(20):
        occ, p = _random_problem(rng, 12, 0.25, rule)
        r = solve(p)
        if not math.isfinite(r.exact) or len(r.points) < 3:
            continue
        pts = r.points.copy()
        for i in range(1, len(pts) - 1):
            X, Y = pts[i]
            quad = [(X + dx, Y + dy) for dx in (-0.5, 0.5) for dy in (-0.5, 0.5)]
            blocked = [d for d in quad if _blocked(occ, math.floor(d[0]), math.floor(d[1]))]
            if len(blocked) == 1:  # a convex corner: step away from its square
                pts[i] = pts[i] - 2e-6 * (np.array(blocked[0]) - pts[i])
        if check_path(Path(pts), p):
            checked += 1
            assert Path(pts).length <= r.exact + 1e-4
    assert checked >= 5


# ---- the disc robot: a lower bound ---------------------------------------------------------------------------------

def test_disc_growth_is_what_sampled_clearance_guarantees():
    """Lemma of planbench.visibility: a chord no longer than the sample step whose ends keep r - tol from a point
    never comes nearer than disc_growth(r). Worst case: the ends exactly at r - tol, the corner below the midpoint."""
    for r in (0.1, 0.3, 0.6, 1.5):
        rho = disc_growth(r)
        half = CLEARANCE_STEP / 2
        worst = math.sqrt((r - CLEARANCE_TOL) ** 2 - half ** 2)
        assert rho == pytest.approx(worst, abs=1e-15)
        rng = np.random.default_rng(0)
        for _ in range(2000):
            c = rng.normal(size=2)
            a = c + (r - CLEARANCE_TOL) * np.array([math.cos(t := rng.uniform(0, 2 * math.pi)), math.sin(t)])
            d = rng.normal(size=2)
            b = a + rng.uniform(0, CLEARANCE_STEP) * d / np.linalg.norm(d)
            if np.linalg.norm(b - c) < r - CLEARANCE_TOL:
                continue
            ts = np.linspace(0, 1, 201)
            near = np.min(np.hypot(*(a + ts[:, None] * (b - a) - c).T))
            assert near >= rho - 1e-12
    assert disc_growth(0.02) == 0.0  # below half a sample step a disc gets the point robot's bound


def _disc_round_one_square(r: float) -> float:
    """Closed form: a disc of radius r from (0.5, 3.5) to (6.5, 3.5) round the square [3, 4] x [3, 4] (shortest side:
    above, y smaller): tangents to the two arcs of radius r round the corners (3, 3) and (4, 3), and the top side."""
    def tangent(p, c):
        d = math.dist(p, c)
        return math.sqrt(d * d - r * r), math.atan2(c[1] - p[1], c[0] - p[0]) - math.asin(r / d)

    la, ang_a = tangent((0.5, 3.5), (3.0, 3.0))
    # leaving the first tangent the heading is ang_a (y down is negative); it turns to 0 along the top
    turn = abs(ang_a)
    return 2 * (la + r * turn) + 1.0


def test_disc_bound_is_below_and_close_to_the_closed_form():
    occ = np.zeros((7, 7), bool)
    occ[3, 3] = True
    for r in (0.3, 0.45):
        p = Problem(GridMap(occ), (0, 3), (6, 3), robot_radius=r)
        bound = solve(p)
        rho = disc_growth(r)
        exact_rho = _disc_round_one_square(rho)
        exact_r = _disc_round_one_square(r)
        assert bound.exact <= exact_rho + 1e-9 <= exact_r + 1e-9
        assert bound.exact >= exact_rho * (1 - 0.008)
        assert bound.exact > solve(Problem(GridMap(occ), (0, 3), (6, 3))).exact + 0.1  # tighter than the point's


# ---- never above a valid path ------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def scen_problems():
    from planbench.formats import read_map
    from planbench.registry import registry

    path = ROOT / "maps" / "movingai" / "map3.scen"
    grid = read_map(path)
    fmt = next(f for f in registry().formats.values() if path.suffix in f.suffixes)
    return [Problem(grid, ln.start, ln.goal) for ln in fmt.scenarios(path)]


def _valid_lengths(problems, planner, smoother=None):
    out = []
    for p in problems:
        res = planner.plan(p, seed=0)
        if res.path is None:
            continue
        path = smoother.smooth(res.path, p) if smoother is not None else res.path
        if check_path(path, p):
            out.append((p, path.length))
    return out


def test_below_astar_thetastar_and_bspline_on_map3_scen(scen_problems):
    from planbench.registry import registry

    reg = registry()
    refs = {id(p): continuous_optimum(p) for p in scen_problems}
    assert len(refs) == 12 and all(math.isfinite(v) for v in refs.values())
    seen = 0
    for planner, smoother in ((reg.planner("astar")(), None), (reg.planner("thetastar")(), None),
                              (reg.planner("astar")(), reg.smoother("bspline")())):
        for p, length in _valid_lengths(scen_problems, planner, smoother):
            assert length >= refs[id(p)] - 1e-9
            seen += 1
    assert seen >= 30


def _rrtstar_lengths(problems, iterations):
    from planbench.registry import registry

    pl = registry().planner("ompl-rrtstar").configure({"space": "r2", "max_iterations": iterations, "time_limit": 60})
    return _valid_lengths(problems, pl)


def test_below_rrtstar_on_two_map3_scen_problems(scen_problems):
    got = _rrtstar_lengths(scen_problems[-2:], 500)
    assert len(got) == 2
    for p, length in got:
        assert length >= continuous_optimum(p) - 1e-9


@pytest.mark.slow
def test_below_rrtstar_on_map3_scen(scen_problems):
    got = _rrtstar_lengths(scen_problems, 2000)
    assert len(got) >= 8
    for p, length in got:
        assert length >= continuous_optimum(p) - 1e-9


def test_disc_bound_below_disc_planners(scen_problems):
    from planbench.registry import registry

    reg = registry()
    problems = [Problem(p.map, p.start, p.goal, robot_radius=0.3) for p in scen_problems]
    seen = 0
    for planner in (reg.planner("astar")(), reg.planner("thetastar")()):
        for p, length in _valid_lengths(problems, planner):
            assert length >= continuous_optimum(p) - 1e-9
            seen += 1
    assert seen >= 12


def test_sample_step_matches_the_referee():
    assert CLEARANCE_STEP == metrics.CLEARANCE_STEP


# ---- recorded per run ------------------------------------------------------------------------------------------------

def test_campaign_records_continuous_optimum_and_old_stores_load_nan(tmp_path):
    import sqlite3

    from planbench.harness import SerialExecutor, load_runs, load_spec, run_campaign
    from planbench.registry import registry

    reg = registry()
    scen = ROOT / "maps" / "movingai" / "map3.scen"
    spec = tmp_path / "spec.toml"
    spec.write_text(f"""
[campaign]
name = "co"
runs = 1
seed = 1

[[maps]]
scen = "{scen}"
limit = 3

[[planners]]
name = "thetastar"
label = "Theta*"
""")
    store = tmp_path / "s.sqlite"
    run_campaign(load_spec(spec, reg), store, SerialExecutor(), reg, quiet=True)
    runs = load_runs(store)
    assert len(runs) >= 1
    for r in runs.itertuples():
        p = Problem(_scen_grid(), (r.start_x, r.start_y), (r.goal_x, r.goal_y))
        assert r.continuous_optimum == continuous_optimum(p)
        assert r.continuous_optimum <= r.optimum
        assert r.length >= r.continuous_optimum - 1e-9
    con = sqlite3.connect(store)  # a store from before the column: it reads as NaN
    con.execute("ALTER TABLE runs DROP COLUMN continuous_optimum")
    con.commit()
    con.close()
    old = load_runs(store)
    assert old["continuous_optimum"].isna().all() and len(old) == len(runs)


def _scen_grid():
    from planbench.formats import read_map

    return read_map(ROOT / "maps" / "movingai" / "map3.scen")


def test_check_map_and_plan_json_print_it():
    import json
    import subprocess
    import sys

    exe = FsPath(sys.executable).parent / "planbench"
    m = str(ROOT / "maps" / "map1.txt")
    want = {rule: continuous_optimum(Problem(_map1().with_diagonal(rule), (0, 0), (29, 29))) for rule in ("cut", "no-cut")}
    chk = subprocess.run([exe, "check-map", m, "--start", "0,0", "--goal", "29,29"], capture_output=True, text=True)
    assert chk.returncode == 0, chk.stderr
    lines = chk.stdout.splitlines()
    assert f"continuous optimum {want['cut']:.6f}" in lines[1] and f"continuous optimum {want['no-cut']:.6f}" in lines[2]
    out = subprocess.run([exe, "plan", m, "--start", "0,0", "--goal", "29,29", "--planner", "thetastar", "--json"],
                         capture_output=True, text=True)
    d = json.loads(out.stdout)
    assert d["continuous_optimum"] == want["no-cut"] and d["length"] >= d["continuous_optimum"]


def _map1():
    from planbench.formats import read_map

    return read_map(ROOT / "maps" / "map1.txt")
