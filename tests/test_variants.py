"""Each published variant's distinctive rule, pinned with numbers on tiny maps where they can be hand-computed."""
from __future__ import annotations

import math

import numpy as np
import pytest

from planbench import GridMap, Problem
from planbench_aco import colony, engine as E
from tests.test_aco import final_tau

EAST, WEST, SE = 0, 4, 1


def corridor(n=6) -> Problem:
    return Problem(GridMap(np.zeros((1, n), bool)), (0, 0), (n - 1, 0))


def planner(reg, name, **params):
    return reg.planner(name).configure(params)


def test_acs_local_and_global_update(reg):
    p = corridor()
    acs = planner(reg, "acs", ants=1, iterations=1)
    s = acs.setup(p)
    tau0 = s.params.tau0
    assert tau0 == pytest.approx(1 / 25)  # 1 / (K * L_oct), K = 5 moves, L_oct = 5
    t = final_tau(p, s)
    # Local update keeps tau0 (it moves tau towards tau0); the global one: 0.9 tau0 + 0.1 / 5.
    assert t[0, EAST] == pytest.approx(0.9 * 0.04 + 0.02)
    assert t[1, WEST] == pytest.approx(0.04)  # no evaporation off the best tour
    t = final_tau(p, planner(reg, "acs", ants=1, iterations=2).setup(p))
    local = 0.9 * 0.056 + 0.1 * 0.04  # the second walk's local update pulls tau back towards tau0
    assert t[0, EAST] == pytest.approx(0.9 * local + 0.02)


def test_acs_pseudo_random_rule_q0_one_is_greedy(reg):
    occ = np.random.default_rng(2).random((15, 15)) < 0.2
    occ[0, 0] = occ[14, 14] = False
    p = Problem(GridMap(occ, diagonal="cut"), (0, 0), (14, 14))
    greedy = [planner(reg, "acs", q0=1.0, iterations=3).plan(p, seed=s) for s in (1, 2, 3)]
    assert all(np.array_equal(g.info["iteration_mean"], greedy[0].info["iteration_mean"]) for g in greedy)
    mixed = [planner(reg, "acs", iterations=3).plan(p, seed=s).info["iteration_mean"] for s in (1, 2)]
    assert mixed[0] != mixed[1]


def test_mmas_bounds_and_reinit(reg):
    p = corridor()
    t = final_tau(p, planner(reg, "mmas", ants=1, iterations=30, reinit_after=0).setup(p))
    tau_max = 1 / (0.02 * 5)  # 1 / (rho L_best)
    pdec = 0.05 ** (1 / 5)
    tau_min = tau_max * (1 - pdec) / ((2.0 - 1) * pdec)  # avg = 2 (the corridor's mean branching, floored at 2)
    assert t[0, EAST] == pytest.approx(tau_max)
    assert t[1, WEST] == pytest.approx(tau_min)  # evaporated down to the floor and clamped there
    assert t[t > 0].min() >= tau_min - 1e-12 and t.max() <= tau_max + 1e-12
    # Re-initialisation on stagnation puts the whole trail back to tau_max.
    t = final_tau(p, planner(reg, "mmas", ants=1, iterations=30, reinit_after=1).setup(p))
    assert t[1, WEST] == pytest.approx(tau_max)


def test_iaaco_factors_and_adaptive_update(reg):
    occ = np.zeros((5, 5), bool)
    occ[2, 2] = True
    p = Problem(GridMap(occ), (0, 0), (4, 4))
    s = planner(reg, "iaaco").setup(p)
    ls = s.log_static.reshape(25, 8)
    lam = 7.0
    # From (1, 0) east: cos to the goal direction (3, 4) is 0.6; the target (2, 0) lies on the map's
    # edge, a wall 0.5 away (<= Rs), so xi takes its floor 0.1.
    assert ls[1, EAST] == pytest.approx(lam * math.log((1 + 0.6) / 2) + math.log(0.1))
    # (2, 1) is orthogonally next to the obstacle (clearance 0.5 <= Rs): xi = 0.1.
    assert ls[1 * 5 + 1, EAST] == pytest.approx(lam * math.log((1 + (3 * 1 + 3 * 0) / math.hypot(3, 3)) / 2) + math.log(0.1))
    # (1, 1) is diagonally next to it (clearance sqrt 0.5): xi = Rs / d = 0.5 / 0.7071.
    d = math.sqrt(0.5)
    assert ls[0, SE] == pytest.approx(lam * math.log(1.0) + math.log(0.5 / d))
    assert E._q0_at(s.switches.q0mode, s.params.q0, 30, 30) == pytest.approx(0.15 * math.exp(-0.5))
    # Adaptive evaporation on a corridor: r = 0.9 * 5 / 5; tau = 0.1 * 2.5 + r 2.5/5 + r (2.5/5)(5 + 5)/2.
    c = corridor()
    t = final_tau(c, planner(reg, "iaaco", ants=1, iterations=1).setup(c))
    assert t[0, EAST] == pytest.approx(0.25 + 0.45 + 2.25)
    assert t[1, WEST] == pytest.approx(0.25)


def test_maaco_initial_trail_candidates_and_schedule(reg):
    p = Problem(GridMap(np.zeros((9, 9), bool)), (0, 0), (8, 8))
    s = planner(reg, "maaco").setup(p)
    tau = s.tau_init.reshape(81, 8)
    d_sg = math.hypot(8, 8)
    assert tau[0, SE] == pytest.approx(1.0)  # (1, 1) lies on the straight line: d_Sj + d_jG = d_SG
    assert tau[0, EAST] == pytest.approx(d_sg / (1 + math.hypot(7, 8)))
    assert E._q0_at(s.switches.q0mode, s.params.q0, 21, 30) == pytest.approx(0.0)  # V bottom at 0.7 NC
    assert E._q0_at(s.switches.q0mode, s.params.q0, 30, 30) == pytest.approx(0.5)
    assert E._q0_at(s.switches.q0mode, s.params.q0, 0, 30) == pytest.approx(0.5)
    # A turning move's eta has the extra +a in its denominator.
    le, lt = s.log_eta.reshape(81, 8), s.log_eta_turn.reshape(81, 8)
    assert lt[40, EAST] < le[40, EAST]
    # Only 3 candidates: from the middle cell the 3 moves best aligned with the goal are E, SE, S.
    align = s.align.reshape(81, 8)[40]
    assert set(np.argsort(-align)[:3]) == {0, 1, 2}
    res = planner(reg, "maaco", iterations=5).plan(p, seed=0)
    steps = np.diff(res.path.cells, axis=0)
    assert (steps >= 0).all()  # never steps away from the goal quadrant


def test_iqaco_q_back_propagation(reg):
    c = corridor()
    q = final_tau(c, planner(reg, "iqaco", ants=1, iterations=1).setup(c)).reshape(-1)
    assert q.tolist() == pytest.approx([0.9**5, 0.9**4, 0.9**3, 0.9**2, 0.9, 1.0])
    diag = Problem(GridMap(~np.eye(4, dtype=bool), diagonal="cut"), (0, 0), (3, 3))
    q = final_tau(diag, planner(reg, "iqaco", ants=1, iterations=1).setup(diag)).reshape(4, 4)
    assert [q[i, i] for i in range(4)] == pytest.approx([0.85**3, 0.85**2, 0.85, 1.0])


def test_nf_aco_negative_feedback_floor_and_reduction_to_aco(reg):
    occ = np.random.default_rng(7).random((12, 12)) < 0.15
    occ[0, 0] = occ[11, 11] = False
    p = Problem(GridMap(occ, diagonal="cut"), (0, 0), (11, 11))
    off = planner(reg, "nf-aco", sigma=0.0, extended_fraction=0.0, iterations=15).plan(p, seed=4)
    aco = planner(reg, "aco", iterations=15).plan(p, seed=4)
    assert np.array_equal(off.history, aco.history, equal_nan=True) and off.info["iteration_mean"] == aco.info["iteration_mean"]
    strong = final_tau(p, planner(reg, "nf-aco", sigma=1000.0, extended_fraction=0.0, iterations=15).setup(p))
    # The worst path of the last iterations was pushed down to the floor, exactly.
    assert (strong == 0.01).sum() >= 5
    weak = final_tau(p, planner(reg, "nf-aco", sigma=0.0, extended_fraction=0.0, iterations=15).setup(p))
    assert not (weak == 0.01).any()
