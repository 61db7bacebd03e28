"""The ACO engine: each equation with hand-computed values, determinism, deadlocks, deposits, smoothers."""
from __future__ import annotations

import math

import numpy as np
import pytest

from planbench import GridMap, Path, Problem, check_path, run_once
from planbench_aco import colony, engine as E
from planbench_aco.params import AcoParams
from planbench_smooth import bezier_curve


# ---- equations (Eqs. 5, 6, 7, 9, 10, 12, 14, 15)

def test_eq6_u():
    assert E.eq6_u(25, 50) == pytest.approx(0.7788007830714049)  # exp(-(1/2)^2)
    assert E.eq6_u(50, 50) == pytest.approx(math.exp(-1))
    assert E.eq6_u(0, 50) == 1.0


def test_eq5_eta():
    # u = exp(-0.25); eps = 0.3; d_ij = sqrt2 (diagonal); d_je = 10: u * exp(-(0.3 sqrt2 + 7))
    assert E.eq5_eta(math.sqrt(2), 10.0, 0.3, 0.7788007830714049) == pytest.approx(0.00046463236930594485)
    assert E.eq5_log_eta(1.0, 4.0, 0.5) == -2.5
    # Closer to the goal is more attractive; eps = 1 ignores the goal.
    assert E.eq5_eta(1.0, 3.0, 0.3, 1.0) > E.eq5_eta(1.0, 4.0, 0.3, 1.0)
    assert E.eq5_eta(1.0, 3.0, 1.0, 1.0) == E.eq5_eta(1.0, 9.0, 1.0, 1.0)


def test_eq7_q():
    assert E.eq7_q(11, 50, 60.0, 62.0) == pytest.approx(0.22140275816016985)  # exp(10/50) - 1
    assert E.eq7_q(11, 50, 62.0, 60.0) == 0.0  # no improvement, no bonus
    assert E.eq7_q(1, 50, 60.0, math.inf) == 0.0  # exp(0) - 1


def test_eq9_eq10_deposits():
    assert E.eq9_deposit(20.0, 60.0, 0.6, 10) == pytest.approx(0.30303030303030304)  # 20 / 66
    assert E.eq10_elite(20.0, 58.669) == pytest.approx(0.34089553256404576)


def test_eq12_mu_and_eq14_phi():
    assert E.eq12_mu(0.0, False) == 1.0
    assert E.eq12_mu(math.pi / 4, False) == pytest.approx(math.exp(-0.25))
    assert E.eq12_mu(-math.pi / 4, False) == pytest.approx(math.exp(-0.25))
    assert E.eq12_mu(math.pi / 2, False) == 0.0  # strict: |theta| < pi/2
    assert E.eq12_mu(math.pi / 2, True) == pytest.approx(math.exp(-0.5))
    assert E.eq12_mu(3 * math.pi / 4, True) == 0.0
    assert E.eq14_phi(True, 0.7) == 0.7 and E.eq14_phi(False, 0.7) == pytest.approx(0.3)


def test_turn_factor_table_for_nms_eaco():
    f = colony.turn_factors(AcoParams(nonholonomic=True, smoothing_factor=True))
    assert f[0] == pytest.approx(0.8073443754472972)  # mu(0)^0.6 * 0.7^0.6
    assert f[1] == pytest.approx(0.41795409101551934)  # exp(-1/4)^0.6 * 0.3^0.6
    assert list(f[2:]) == [0.0, 0.0, 0.0]
    assert list(colony.turn_factors(AcoParams())) == [1.0] * 5


def test_eq15_bezier():
    ctrl = np.array([[0.0, 0.0], [1.0, 2.0], [3.0, 2.0], [4.0, 0.0]])
    pts = bezier_curve(ctrl, np.array([0.0, 0.5, 1.0]))
    assert pts.tolist() == [[0.0, 0.0], [2.0, 1.5], [4.0, 0.0]]  # 1/8 p0 + 3/8 p1 + 3/8 p2 + 1/8 p3


# ---- engine behaviour

def final_tau(problem, setup, seed=0):
    """The pheromone [cells, 8] (IQACO: node values [cells]) after a run, straight from the engine."""
    m = problem.map
    tau_init = setup.tau_init if setup.tau_init is not None else np.full(m.width * m.height * 8, setup.params.tau0)
    (sx, sy), (gx, gy) = problem.start, problem.goal
    out = E.run_colony(m.move_mask, m.width, sy * m.width + sx, gy * m.width + gx, setup.dist_goal, setup.turn_factor,
                       setup.first_prev, tau_init, setup.log_eta, setup.log_eta_turn, setup.log_static, setup.align,
                       setup.params, setup.switches, np.zeros(2, dtype=np.int64), seed)
    return out[-1].reshape(m.height * m.width, -1)


def _open(n=20, rule="cut"):
    return Problem(GridMap(np.zeros((n, n), bool), diagonal=rule), (0, 0), (n - 1, n - 1))


def _run(problem, seed=0, **kw):
    return colony.run(problem, colony.aco_setup(problem, AcoParams(**kw)), seed)


def test_same_seed_same_run_bit_for_bit_other_seed_differs():
    grid = GridMap(np.random.default_rng(1).random((30, 30)) < 0.2, diagonal="cut")
    occ = grid.occupied.copy()
    occ[0, 0] = occ[29, 29] = False
    p = Problem(GridMap(occ, diagonal="cut"), (0, 0), (29, 29))
    kw = dict(astar_heuristic=True, enhanced_update=True, nonholonomic=True, smoothing_factor=True)
    a, b, c = _run(p, 5, **kw), _run(p, 5, **kw), _run(p, 6, **kw)
    assert np.array_equal(a.history, b.history, equal_nan=True)
    assert np.array_equal(a.path.cells, b.path.cells)
    assert a.info["iteration_mean"] == b.info["iteration_mean"]
    assert a.info["iteration_mean"] != c.info["iteration_mean"]


def test_open_map_every_ant_reaches_goal():
    # With the A*-guided heuristic (eps = 0: pure goal distance) no ant boxes itself in: all 500 walks arrive.
    res = _run(_open(), iterations=10, astar_heuristic=True, epsilon=0.0)
    assert res.info["deadlocks"] == 0 and res.info["arrivals_per_iteration"] == [50] * 10
    assert res.info["ant_steps"] >= 500 * 19  # every walk is at least the 19 diagonal steps long
    assert res.path.length == pytest.approx(19 * math.sqrt(2))  # the straight diagonal
    assert check_path(res.path, _open()).valid
    # Basic ACO's weak heuristic lets some ants wall themselves in; those are counted, the rest arrive.
    basic = _run(_open(), iterations=10)
    dead = basic.info["deadlocks_per_iteration"]
    arrived = basic.info["arrivals_per_iteration"]
    assert 0 < sum(dead) < 500 and all(a + d == 50 and a > 0 for a, d in zip(arrived, dead))
    assert all(math.isfinite(v) for v in basic.info["iteration_mean"])


def test_deadlocks_counted_not_hidden():
    # East along row 0, then the corridor turns south by 90 degrees: Eq. 12 (strict) forbids that turn.
    occ = np.ones((4, 4), bool)
    occ[0, :] = False
    occ[:, 3] = False
    p = Problem(GridMap(occ, diagonal="no-cut"), (0, 0), (3, 3))
    strict = _run(p, nonholonomic=True, ants=7, iterations=3, first_heading="goal")
    # Facing the goal (south-east) the first move east is a 45 degree turn; the corner needs 90 degrees.
    assert strict.status == "failed" and strict.path is None
    assert strict.info["deadlocks"] == 21 and strict.info["deadlocks_per_iteration"] == [7, 7, 7]
    assert "21 deadlocks" in strict.info["reason"]
    ok = _run(p, nonholonomic=True, ants=7, iterations=3, max_turn="right-angle")
    assert ok.solved and ok.info["deadlocks"] == 0 and ok.path.length == 6.0


def test_pheromone_deposits_follow_eqs_3_4_and_8_10():
    occ = np.ones((1, 6), bool)
    occ[0, :] = False
    p = Problem(GridMap(occ), (0, 0), (5, 0))
    def tau_after(iterations, **kw):
        return final_tau(p, colony.aco_setup(p, AcoParams(ants=1, iterations=iterations, **kw)))

    east = 0
    t = tau_after(1)  # Eq. 3-4: 0.5 * 1 + 20 / 5
    assert t[0, east] == pytest.approx(4.5) and t[4, east] == pytest.approx(4.5) and t[5, east] == pytest.approx(0.5)
    t = tau_after(1, enhanced_update=True)  # Eq. 8: 0.5 * 1 + 0.5 * 20 / (5 + 0.6 * 0) + q(1) = 0
    assert t[0, east] == pytest.approx(2.5)
    t = tau_after(2, enhanced_update=True)  # no improvement in iteration 2: no elite bonus
    assert t[0, east] == pytest.approx(0.5 * 2.5 + 2.0)


def test_every_aco_planner_returns_refereed_paths(reg):
    grid = GridMap(np.random.default_rng(4).random((25, 25)) < 0.22, diagonal="cut")
    occ = grid.occupied.copy()
    occ[0, 0] = occ[24, 24] = False
    p = Problem(GridMap(occ, diagonal="cut"), (0, 0), (24, 24))
    smoother = reg.smoother("bezier")()
    for name in ("aco", "aco1", "aco2", "aco3", "aco4", "nms-eaco"):
        planner = reg.planner(name).configure({"iterations": 10})
        out = run_once(planner, p, reg.metrics, seed=1, smoother=smoother)
        if out.status == "solved":
            assert out.valid, (name, out.reason)
            assert out.smoothed["valid"], (name, out.smoothed["reason"])
            assert out.smoothed["length"] <= out.metrics["length"] + 1e-9


def test_bezier_falls_back_near_obstacles_and_stays_valid(reg):
    occ = np.zeros((6, 6), bool)
    occ[1:5, 2] = True
    p = Problem(GridMap(occ), (0, 5), (5, 5))
    path = Path.from_cells([(0, 5), (1, 5), (2, 5), (3, 5), (3, 4), (3, 3), (3, 2), (3, 1), (3, 0), (4, 0), (5, 1), (5, 2), (5, 3), (5, 4), (5, 5)])
    assert check_path(path, p).valid
    sm = reg.smoother("bezier")()
    out = sm.smooth(path, p)
    assert check_path(out, p).valid
    assert np.allclose(out.points[0], path.points[0]) and np.allclose(out.points[-1], path.points[-1])
    assert out.length < path.length


def test_shortcut_on_open_map_is_the_straight_line(reg):
    p = _open(10, "no-cut")
    path = Path.from_cells([(0, 0)] + [(i, 0) for i in range(1, 10)] + [(9, j) for j in range(1, 10)])
    out = reg.smoother("shortcut")().smooth(path, p)
    assert len(out) == 2 and out.length == pytest.approx(9 * math.sqrt(2))


def test_parameter_errors_name_planner_and_allowed(reg):
    from planbench import ParameterError

    with pytest.raises(ParameterError, match="planner 'nms-eaco': parameter 'ants' expects int"):
        reg.planner("nms-eaco").configure({"ants": "many"})
    with pytest.raises(ParameterError, match="rho must lie in"):
        reg.planner("aco").configure({"rho": "1.5"})
    with pytest.raises(ParameterError, match="one of euclidean|octile|geodesic"):
        reg.planner("aco").configure({"d_je": "manhattan"})


def test_strict_turn_limit_failure_names_the_right_angle_reading():
    """Eq. 12 read strictly (at most 45 degrees a step) traps every NMS-EACO ant on Map-2 without corner cutting;
    the failure's reason says so and names the reading that frees them, which then solves all three seeds."""
    from pathlib import Path as FsPath

    from planbench import read_map, registry

    reg = registry()
    grid = read_map(FsPath(__file__).parent.parent / "maps" / "map2.txt", diagonal="no-cut")
    problem = Problem(grid, (0, 0), (39, 39))
    cls = reg.planner("nms-eaco")
    strict = [cls.configure({}).plan(problem, seed=s) for s in range(3)]
    assert [r.status for r in strict] == ["failed"] * 3
    assert all(r.info["deadlock_rate"] == 1.0 and "max_turn = \"right-angle\"" in r.info["reason"]
               and "without corner cutting" in r.info["reason"] for r in strict)
    square = [cls.configure({"max_turn": "right-angle"}).plan(problem, seed=s) for s in range(3)]
    assert [r.status for r in square] == ["solved"] * 3
    assert all(check_path(r.path, problem).valid for r in square)
    # Behind a wall every ant fails: only a configuration with the strict turn limit names it.
    occ = np.zeros((5, 5), bool)
    occ[:, 2] = True
    walled = Problem(GridMap(occ, diagonal="cut"), (0, 0), (4, 4))
    loose = reg.planner("aco").configure({"iterations": 5}).plan(walled, seed=0)
    tight = cls.configure({"iterations": 5}).plan(walled, seed=0)
    assert loose.status == tight.status == "failed"
    assert "no ant reached the goal" in loose.info["reason"] and "max_turn" not in loose.info["reason"]
    assert "max_turn" in tight.info["reason"] and "without corner cutting" not in tight.info["reason"]
