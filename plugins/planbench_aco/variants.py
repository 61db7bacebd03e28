"""Published ACO variants on the one engine: ACS, MMAS, IAACO, MAACO, IQACO, and Alg. 2 (nf-aco).

Each planner's docstring cites its source and lists what the implementation had to choose. Shared
choices: every variant plans on the same 8-connected grid with the map's corner rule, drops
deadlocked ants (counted), lets an ant next to the goal step into it, and seeds numba's generator.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from planbench.core.model import Problem
from planbench_aco import colony, engine as E
from planbench_aco.edges import Edges, log_or_inf, mean_branching, octile
from planbench_aco.params import AcoParams, _p
from planbench_aco.planners import EnginePlanner




def _apply_preset(params, values: dict) -> None:
    """Give every field still at its source default the preset's value (explicit values stay; the key sees the result)."""
    from dataclasses import fields

    for f in fields(params):
        if f.name in values and getattr(params, f.name) == f.default:
            object.__setattr__(params, f.name, values[f.name])


# preset = "grid": values for 50-iteration runs on 8-connected grids (the source defaults are TSP values).
# ACS: measured on map_base_40 (corner cut, 30 seeds): mean 59.22, 1.0 % deadlocks (source defaults: 59.52, 2.5 %).
ACS_GRID = {"beta": 5.0, "rho": 0.3}
# MMAS: issue 12's review (beta 7, rho 0.2): mean 62.46 (sd 1.8) on map_base_40 against 138.8 at the source defaults,
# whose flat trail loses 99 % of the ants.
MMAS_GRID = {"beta": 7.0, "rho": 0.2}


def _check(pairs) -> None:
    for ok, msg in pairs:
        if not ok:
            raise ValueError(msg)


# ---------------------------------------------------------------- ACS
@dataclass(frozen=True)
class AcsParams:
    ants: int = _p(50, "ants per iteration")
    iterations: int = _p(50, "iterations")
    beta: float = _p(2.0, "heuristic exponent (Dorigo & Gambardella: 2)", tune=(1.0, 12.0))
    rho: float = _p(0.1, "global evaporation on the best-so-far tour", tune=(0.01, 0.9), log=True)
    xi: float = _p(0.1, "local update strength", tune=(0.0, 0.5))
    q0: float = _p(0.9, "probability of the greedy (pseudo-random proportional) choice", tune=(0.0, 0.99))
    preset: Literal["source", "grid"] = _p("source", "source: the values above; grid: ACS_GRID for 50-iteration grid runs")

    def __post_init__(self) -> None:
        if self.preset == "grid":
            _apply_preset(self, ACS_GRID)
        _check([(self.ants >= 1 and self.iterations >= 1, "ants and iterations must be >= 1"),
                (0 < self.rho <= 1 and 0 <= self.xi <= 1, "rho in (0, 1] and xi in [0, 1]"),
                (0 <= self.q0 <= 1, "q0 must lie in [0, 1]")])


class Acs(EnginePlanner):
    """Ant Colony System (Dorigo & Gambardella, IEEE TEC 1(1):53-66, 1997) on the grid.

    Choices: eta = 1/d_jE (straight line to the goal); tau0 = 1 / (K * L_oct), the grid analogue of
    1/(n L_nn), with L_oct the octile start-goal distance and K the number of moves of such a path;
    the global update deposits rho / L_best on the best-so-far path only (Q = 1), with no evaporation
    elsewhere, as in ACS. ``preset = "grid"`` swaps the fields left at their source defaults for ACS_GRID
    (beta 5, rho 0.3: measured for 50-iteration grid runs); the defaults stay the source's.
    """

    name = "acs"
    readings = ()  # its own source's parameters, not the NMS-EACO paper's readings
    Params = AcsParams

    def setup(self, problem: Problem) -> colony.EngineSetup:
        p = self.params
        k = max(abs(problem.goal[0] - problem.start[0]), abs(problem.goal[1] - problem.start[1]), 1)
        prm = E.Params.of(ants=p.ants, iters=p.iterations, alpha=1.0, beta=p.beta, rho=p.rho, Q=1.0,
                          tau0=1.0 / (k * max(octile(problem), 1.0)), xi=p.xi, q0=p.q0)
        sw = E.Switches(heur=E.HEUR_GOAL_INV, update=E.UPD_ACS)
        return colony.EngineSetup(prm, sw, colony.goal_distances(problem, "euclidean"))


# ---------------------------------------------------------------- MMAS
@dataclass(frozen=True)
class MmasParams:
    ants: int = _p(50, "ants per iteration")
    iterations: int = _p(50, "iterations")
    alpha: float = _p(1.0, "pheromone exponent", tune=(0.5, 3.0))
    beta: float = _p(2.0, "heuristic exponent", tune=(1.0, 12.0))
    rho: float = _p(0.02, "evaporation (Stuetzle & Hoos: 0.02)", tune=(0.01, 0.9), log=True)
    p_best: float = _p(0.05, "probability of building the best path at convergence, sets tau_min", tune=(0.001, 0.5), log=True)
    reinit_after: int = _p(20, "re-initialise the trail at tau_max after this many iterations without improvement (0: never)",
                           tune=(0, 50))
    deposit: str = _p("iteration-best", "which ant deposits: iteration-best or best-so-far",
                      choices=("iteration-best", "best-so-far"))
    preset: Literal["source", "grid"] = _p("source", "source: the values above; grid: MMAS_GRID for 50-iteration grid runs")

    def __post_init__(self) -> None:
        if self.preset == "grid":
            _apply_preset(self, MMAS_GRID)
        _check([(self.ants >= 1 and self.iterations >= 1, "ants and iterations must be >= 1"),
                (0 < self.rho <= 1, "rho must lie in (0, 1]"), (0 < self.p_best < 1, "p_best must lie in (0, 1)"),
                (self.reinit_after >= 0, "reinit_after must be >= 0"),
                (self.deposit in ("iteration-best", "best-so-far"), "deposit must be iteration-best or best-so-far")])


class Mmas(EnginePlanner):
    """MAX-MIN Ant System (Stuetzle & Hoos, FGCS 16(8):889-914, 2000) on the grid.

    Choices: eta = 1/d_jE; only the iteration-best ant deposits 1/L; after each update tau is clamped
    to [tau_min, tau_max] with tau_max = 1/(rho L_best) and tau_min = tau_max (1 - p^(1/n)) /
    ((avg - 1) p^(1/n)), n = moves of the best path, avg = the map's mean number of legal moves per
    free cell; the trail starts at 1/(rho L_oct) (tau_max for the octile lower bound); stagnation is
    read as `reinit_after` iterations without improvement, which resets the trail to tau_max.
    At the source's TSP defaults (beta 2, rho 0.02) the trail stays almost flat for 50 iterations and
    nearly every ant deadlocks; ``preset = "grid"`` swaps the fields left at their source defaults for
    MMAS_GRID (beta 7, rho 0.2, from issue 12's review), the defaults stay the source's.
    """

    name = "mmas"
    readings = ()  # its own source's parameters, not the NMS-EACO paper's readings
    Params = MmasParams

    def setup(self, problem: Problem) -> colony.EngineSetup:
        p = self.params
        prm = E.Params.of(ants=p.ants, iters=p.iterations, alpha=p.alpha, beta=p.beta, rho=p.rho, Q=1.0,
                          tau0=1.0 / (p.rho * max(octile(problem), 1.0)), pbest=p.p_best,
                          avg=max(mean_branching(problem), 2.0), reinit=p.reinit_after)
        sw = E.Switches(heur=E.HEUR_GOAL_INV, update=E.UPD_MMAS, deposit=colony.DEPOSIT[p.deposit], clamp=E.CLAMP_MMAS)
        return colony.EngineSetup(prm, sw, colony.goal_distances(problem, "euclidean"))


# ---------------------------------------------------------------- IAACO
@dataclass(frozen=True)
class IaacoParams:
    ants: int = _p(50, "ants per iteration (m)")
    iterations: int = _p(30, "iterations (NC = 30 in the source)")
    alpha: float = _p(1.0, "pheromone exponent", tune=(0.5, 3.0))
    beta: float = _p(7.0, "heuristic exponent", tune=(1.0, 12.0))
    lam: float = _p(7.0, "angle-guidance exponent (lambda)", tune=(0.0, 10.0))
    kappa: float = _p(0.9, "adaptive evaporation rho = kappa L_SG / J_best", tune=(0.1, 1.0))
    sigma1: float = _p(0.1, "weight of d_ij in eta")
    sigma2: float = _p(0.9, "weight of d_jG in eta")
    delta0: float = _p(0.15, "q0(t) = delta0 exp(-0.5 (t/NC)^2)", tune=(0.0, 0.9))
    Q: float = _p(2.5, "deposit constant (also tau0)", tune=(0.5, 20.0), log=True)
    rs: float = _p(0.5, "obstacle-exclusion radius Rs, cells")
    xi_floor: float = _p(0.1, "obstacle-exclusion factor next to an obstacle (the source's 0 would seal corridors)")
    angle_floor: float = _p(0.05, "smallest angle-guidance factor, so moves away from the goal stay possible")

    def __post_init__(self) -> None:
        _check([(self.ants >= 1 and self.iterations >= 1, "ants and iterations must be >= 1"),
                (self.sigma1 >= 0 and self.sigma2 >= 0 and self.sigma1 + self.sigma2 > 0, "sigma1, sigma2 >= 0, not both 0"),
                (0 < self.xi_floor <= 1 and 0 < self.angle_floor <= 1, "floors must lie in (0, 1]"),
                (self.rs > 0 and self.Q > 0, "rs and Q must be > 0")])


class Iaaco(EnginePlanner):
    """IAACO (Miao et al., Computers & Industrial Engineering 156:107230, 2021), from a third-party description.

    P ~ tau^alpha eta^beta mu^lambda xi with eta = 1/(sigma1 d_ij + sigma2 d_jG), pseudo-random
    choice with q0(t) = delta0 exp(-0.5 (t/NC)^2), adaptive evaporation rho = kappa L_SG / J_best,
    all valid ants deposit rho Q/L_k, the best path gets rho (Q/J_best)(J_best + J_worst)/2, the worst
    loses rho Q/J_worst (floor 0.1). Choices: eps(t) = exp(-2 (t/NC)^2) scales beta (as a plain
    factor it would cancel in the normalisation); mu = (1 + cos phi)/2 with phi the angle between the
    move and the direction to the goal, floored at ``angle_floor``; xi uses the exact clearance d of
    the target cell's centre: 1 if d > 2 Rs, Rs/d if Rs < d <= 2 Rs, ``xi_floor`` if d <= Rs; rho is
    capped at 1; J_best is the best-so-far length and the bonus goes to its path.
    """

    name = "iaaco"
    readings = ()  # its own source's parameters, not the NMS-EACO paper's readings
    Params = IaacoParams

    def setup(self, problem: Problem) -> colony.EngineSetup:
        p = self.params
        ed = Edges.of(problem)
        (sx, sy), (gx, gy) = problem.start, problem.goal
        prm = E.Params.of(ants=p.ants, iters=p.iterations, alpha=p.alpha, beta=p.beta, rho=0.0, Q=p.Q, tau0=p.Q,
                          q0=p.delta0, kappa=p.kappa, neg_floor=0.1, lsg=math.hypot(gx - sx, gy - sy))
        sw = E.Switches(heur=E.HEUR_TABLE, update=E.UPD_IAACO, q0mode=E.Q0_IAACO, umode=E.U_IAACO)
        log_eta = log_or_inf(1.0 / (p.sigma1 * ed.step + p.sigma2 * ed.d_goal[ed.target] + 1e-9), ed.valid)
        mu = np.maximum((1.0 + ed.goal_cos) / 2.0, p.angle_floor)
        m = problem.map
        centres = np.column_stack([np.arange(m.width * m.height) % m.width, np.arange(m.width * m.height) // m.width]) + 0.5
        d = m.clearance(centres)
        xi = np.where(d > 2 * p.rs, 1.0, np.where(d > p.rs, p.rs / np.maximum(d, 1e-12), p.xi_floor))
        log_static = np.where(ed.valid, p.lam * np.log(mu) + np.log(xi[ed.target]), -np.inf)
        return colony.EngineSetup(prm, sw, colony.goal_distances(problem, "euclidean"), log_eta=log_eta,
                                  log_static=log_static)


# ---------------------------------------------------------------- MAACO
@dataclass(frozen=True)
class MaacoParams:
    ants: int = _p(50, "ants per iteration (m)")
    iterations: int = _p(30, "iterations (NC = 30 in the source)")
    alpha: float = _p(1.0, "pheromone exponent", tune=(0.5, 3.0))
    beta: float = _p(7.0, "heuristic exponent", tune=(1.0, 12.0))
    rho: float = _p(0.2, "evaporation", tune=(0.02, 0.9), log=True)
    Q: float = _p(2.5, "deposit constant", tune=(0.5, 20.0), log=True)
    t0: float = _p(1.0, "scale of the initial pheromone tau0(i) = t0 d_SG / (d_Si + d_iG)")
    q0: float = _p(0.5, "start value of the V-shaped exploitation schedule", tune=(0.0, 0.9))
    a: float = _p(1.0, "weight of the turn indicator c_j in eta")
    wh_max: float = _p(0.9, "largest weight h of d_jT")
    wh_min: float = _p(0.2, "smallest weight h of d_jT")
    k: float = _p(1.0, "decay rate of h with the distance to the target")
    candidates: int = _p(3, "unvisited neighbours best aligned with the goal that may be chosen")
    p_best: float = _p(0.05, "MMAS-style bounds: p_best")

    def __post_init__(self) -> None:
        _check([(self.ants >= 1 and self.iterations >= 1, "ants and iterations must be >= 1"),
                (0 < self.rho <= 1, "rho must lie in (0, 1]"), (0 <= self.wh_min <= self.wh_max <= 1, "0 <= wh_min <= wh_max <= 1"),
                (1 <= self.candidates <= 8, "candidates must lie in 1..8"), (0 < self.p_best < 1, "p_best in (0, 1)")])


class Maaco(EnginePlanner):
    """MAACO (Wu et al., Expert Systems with Applications 215:119410, 2023), from a third-party description.

    Non-uniform initial pheromone tau0(j) = t0 d_SG / (d_Sj + d_jG); only the `candidates` unvisited
    neighbours best aligned with the goal direction may be chosen; q0 falls linearly to 0 at 0.7 NC,
    then rises back to its start value at NC; eta = 1/(g d_sj + h d_jT + a c_j) with g = 1 - h;
    MMAS-style bounds on tau. Choices: d_sj is read as the step length from the current node s (a
    distance from the start would pull ants back); h = wh_max - (wh_max - wh_min) exp(-k d_jT / d_ST),
    the dimensionless reading of the published formula; c_j = 1 when the move changes heading; all
    successful ants deposit Q/L (the source does not say who deposits); bounds as in MMAS.
    """

    name = "maaco"
    readings = ()  # its own source's parameters, not the NMS-EACO paper's readings
    Params = MaacoParams

    def setup(self, problem: Problem) -> colony.EngineSetup:
        p = self.params
        ed = Edges.of(problem)
        prm = E.Params.of(ants=p.ants, iters=p.iterations, alpha=p.alpha, beta=p.beta, rho=p.rho, Q=p.Q, q0=p.q0,
                          pbest=p.p_best, avg=max(mean_branching(problem), 2.0), topk=p.candidates)
        sw = E.Switches(heur=E.HEUR_TABLE, update=E.UPD_AS, q0mode=E.Q0_MAACO, clamp=E.CLAMP_MMAS)
        d_sg = max(float(ed.d_start[problem.goal[1] * problem.map.width + problem.goal[0]]), 1.0)
        d_jt = ed.d_goal[ed.target]
        h = p.wh_max - (p.wh_max - p.wh_min) * np.exp(-p.k * d_jt / d_sg)
        base = (1.0 - h) * ed.step + h * d_jt
        log_eta = log_or_inf(1.0 / (base + 1e-9), ed.valid)
        log_eta_turn = log_or_inf(1.0 / (base + p.a), ed.valid)
        tau_cell = p.t0 * d_sg / np.maximum(ed.d_start + ed.d_goal, 1e-9)
        tau_init = np.ascontiguousarray(tau_cell[ed.target])
        return colony.EngineSetup(prm, sw, colony.goal_distances(problem, "euclidean"), tau_init=tau_init, log_eta=log_eta,
                                  log_eta_turn=log_eta_turn, align=np.ascontiguousarray(ed.goal_cos))


# ---------------------------------------------------------------- IQACO
@dataclass(frozen=True)
class IqacoParams:
    ants: int = _p(50, "ants per iteration (m)")
    iterations: int = _p(50, "iterations")
    d_straight: float = _p(0.9, "discount of a straight move in the Q back-propagation", tune=(0.5, 0.99))
    d_diagonal: float = _p(0.85, "discount of a diagonal move", tune=(0.5, 0.99))

    def __post_init__(self) -> None:
        _check([(self.ants >= 1 and self.iterations >= 1, "ants and iterations must be >= 1"),
                (0 < self.d_straight < 1 and 0 < self.d_diagonal < 1, "discounts must lie in (0, 1)")])


class Iqaco(EnginePlanner):
    """IQACO (Li & Wang, Engineering Applications of Artificial Intelligence, 2025): a node Q-matrix replaces pheromone.

    q = 1 at the goal; each successful path back-propagates q_j <- max(q_j, d q_(j+1)) with d = 0.9
    for straight and 0.85 for diagonal moves; ant j of m uses w = (j+1)/m, scores each candidate
    p = (1 - w)/d_goal + w (1 + q), and with probability 1 - w picks by roulette, else the argmax.
    Choices: d_goal is the straight-line distance to the goal, floored at 0.5 cells; 50 iterations,
    the comparison's budget (the source's code sets its own per map).
    """

    name = "iqaco"
    readings = ()  # its own source's parameters, not the NMS-EACO paper's readings
    Params = IqacoParams

    def setup(self, problem: Problem) -> colony.EngineSetup:
        p = self.params
        prm = E.Params.of(ants=p.ants, iters=p.iterations, tau0=1.0, disc_straight=p.d_straight, disc_diag=p.d_diagonal)
        sw = E.Switches(rule=E.RULE_IQACO, update=E.UPD_QBACK)
        return colony.EngineSetup(prm, sw, colony.goal_distances(problem, "euclidean"))


# ---------------------------------------------------------------- Alg. 2: nf-aco
@dataclass(frozen=True)
class NfAcoParams(AcoParams):
    """Basic ACO (Table 1) plus negative feedback and extended ants."""

    sigma: float = _p(1.0, "balancing factor: main ants longer than the iteration mean lose sigma (N/N_max) Q / L_k",
                       tune=(0.0, 3.0))
    tau_floor: float = _p(0.01, "pheromone never drops below this under negative feedback")
    extended_fraction: float = _p(0.2, "share of the colony that walks as extended ants", tune=(0.0, 0.5))
    extended_from: float = _p(0.5, "extended ants walk after this fraction of the iterations")
    extended_beta: float = _p(12.0, "extended ants' own heuristic exponent: they walk on eta^extended_beta alone (no trail)",
                               tune=(1.0, 20.0))
    extended_start: Literal["start", "best-path"] = _p(
        "best-path", "extended ants set out from the start, or from a random cell of the best path so far (keeping its prefix)")
    extended_weight: float = _p(10.0, "a path of an extended ant that beats the best so far deposits extended_weight Q / L")

    def __post_init__(self) -> None:
        super().__post_init__()
        _check([(self.sigma >= 0 and self.tau_floor > 0, "sigma >= 0 and tau_floor > 0"),
                (0 <= self.extended_fraction < 1 and 0 <= self.extended_from <= 1, "fractions must lie in [0, 1)"),
                (self.extended_beta > 0 and self.extended_weight >= 1, "extended_beta > 0 and extended_weight >= 1")])


class NfAco(EnginePlanner):
    """Alg. 2, an INTERPRETATION of [18] built from the NMS-EACO paper's one sentence about it.

    "A negative feedback balancing factor ... along with extended ants independent of the main
    pheromone trail, helping to escape local optima in later stages." Choices: basic ACO with Table 1
    parameters. Negative feedback: each iteration every main ant longer than the iteration mean takes
    sigma (N/N_max) Q / L_k back off its edges (floor ``tau_floor``), so the balancing factor moves the
    worse half of the colony from positive to negative feedback as the run goes on. Extended ants:
    after ``extended_from`` of the iterations, ``extended_fraction`` of the ants walk by their own
    rule, eta^extended_beta with no trail (alpha = 0, no local or global deposit of their own), set
    out from a random cell of the best path so far (``extended_start = "best-path"``: a late-stage
    local search around the incumbent) and back out of dead ends: a stuck extended ant steps back
    one cell and keeps the dead end taboo, so it never deadlocks unless the start is walled in. A path
    of theirs that beats the best so far is deposited on the main trail, extended_weight Q / L.
    Measured on map_base_40 (corner cut, 30 seeds): mean 78.3 against 88.5 with extended_fraction = 0
    (Mann-Whitney p = 0.001, tests/test_fair_baselines.py); the version whose extended ants walked from the
    start with alpha = 0 and no backing out lost all of them to deadlocks (p = 0.94).
    """

    name = "nf-aco"
    readings = ()  # its own source's parameters, not the NMS-EACO paper's readings
    Params = NfAcoParams

    def setup(self, problem: Problem) -> colony.EngineSetup:
        p = self.params
        s = colony.aco_setup(problem, p)
        s.params = s.params.but(sigma=p.sigma, neg_floor=p.tau_floor, ext_fraction=p.extended_fraction,
                                ext_start=p.extended_from, ext_beta=p.extended_beta, ext_weight=p.extended_weight)
        s.switches = s.switches._replace(neg_feedback=1, extended=1, ext_prefix=int(p.extended_start == "best-path"))
        return s


VARIANTS = (NfAco, Acs, Mmas, Iaaco, Maaco, Iqaco)
