"""The one ACO engine, compiled once per combination of a variant's switches: every variant is a configuration.

Pheromone lives on directed edges (cell x 8 directions, index cell * 8 + d). All ants of every
iteration walk inside compiled code and the pheromone update runs there too, so a whole run is one
call; the random stream is numba's, seeded at the start of the call, so a seed gives the same run
bit for bit. The transition weight of move d from cell i is

    W[i, d] * F[turn]                                        (Eqs. 1, 11, 13)

with W = tau^alpha * H, where H = eta^beta is cached per cell (per iteration when beta varies;
normalised per cell, which does not change a roulette over that cell's moves and keeps Eq. 5's
exponentials in range),
and F is the turn-dependent product mu^nu * phi^gamma of Eqs. 12 and 14, looked up by the turn
between the previous and the candidate move (0, 45, 90, 135 or 180 degrees).

A run's numbers travel as a typed structure (``Params``, read by field name in compiled code) and its
strategies as ``Switches``: the switches are decided once per run and select a kernel compiled for
exactly that combination (``kernel``), so the ant loop never tests a strategy that is off; the
kernels are cached on disk like every other, one per combination in use.

Eq. 6's u (``umode``) is part of the A*-guided heuristic: colony.py sets ``U_NONE`` for every planner
without it. Extended ants (nf-aco, ``extended``) walk by their own rule: eta^ext_beta with no trail,
optionally from a random cell of the best path so far (``ext_prefix``), backing out of dead ends
instead of deadlocking; every run reports ants launched and deadlocked (colony.run's info).
"""
from __future__ import annotations

import hashlib

import math
from functools import lru_cache
from typing import NamedTuple

import numba
import numpy as np

from planbench_search.kernels import COST, DX, DY

class Params(NamedTuple):
    """A run's numbers (Table 1 and each variant's own); compiled code reads them by name."""

    ants: int = 50
    iters: int = 50  # 0: an open run, generations until the stop flag
    reinit: int = 0  # MMAS: re-initialise after this many generations without improvement (0: never)
    topk: int = 0  # MAACO: candidates kept per step (0: all)
    alpha: float = 0.0
    beta: float = 0.0
    rho: float = 0.0
    Q: float = 0.0
    tau0: float = 0.0
    eps: float = 0.0
    gamma_turn: float = 0.0
    q0: float = 0.0
    xi: float = 0.0
    tau_min: float = 0.0
    tau_max: float = 0.0
    sigma: float = 0.0
    ext_fraction: float = 0.0
    neg_floor: float = 0.0
    kappa: float = 0.0
    lsg: float = 0.0
    pbest: float = 0.0
    avg: float = 0.0
    disc_straight: float = 0.0
    disc_diag: float = 0.0
    ext_start: float = 0.0
    ext_beta: float = 0.0
    ext_weight: float = 0.0

    @classmethod
    def of(cls, **values) -> "Params":
        """Fields cast to their declared types: an int where a float belongs would be a second compilation."""
        return cls(**_cast(values))

    def but(self, **values) -> "Params":
        """A copy with ``values`` replaced (cast as in ``of``)."""
        return self._replace(**_cast(values))


def _cast(values: dict) -> dict:
    return {k: int(v) if k in _INTS else float(v) for k, v in values.items()}


_INTS = frozenset(k for k, v in Params._field_defaults.items() if isinstance(v, int))


class Switches(NamedTuple):
    """A run's strategies, each a small code; one kernel is compiled per combination."""

    heur: int = 0  # HEUR_*
    umode: int = 0  # U_*
    epsmode: int = 0  # EPS_*
    update: int = 0  # UPD_*
    deposit: int = 0  # DEP_*
    goal_take: int = 1
    neg_feedback: int = 0
    extended: int = 0
    q0mode: int = 0  # Q0_*
    clamp: int = 0  # CLAMP_*
    rule: int = 0  # RULE_*
    ext_prefix: int = 0


# ctl[STOP]: set to 1 by another thread when the run's budget is spent (the kernel releases the GIL and checks it
# between generations); ctl[DONE]: generations completed, written by the kernel.
STOP, DONE = 0, 1
# iters = 0 is an open run ("until the budget"): generations go on until ctl[STOP] (at most OPEN_MAX), the history
# grows as they do, and the schedules over N_max (Eqs. 5-7, q0, extended ants, negative feedback) run over
# OPEN_HORIZON generations (Table 1's N_max) and hold their end value after it, so an open run is the same run as
# an `iterations = 50` one for its first 50 generations, and then keeps refining.
OPEN_HORIZON = 50
OPEN_MAX = 1_000_000
HISTORY_START = 64  # history slots of an open run before the first doubling

# heuristic modes (Switches.heur): built-in 1/d_jE, 1/d_ij, Eq. 5, or a per-edge table computed by the variant
HEUR_GOAL_INV, HEUR_STEP_INV, HEUR_EQ5, HEUR_TABLE = 0, 1, 2, 3
# how u of Eq. 6 enters Eq. 5 (Switches.umode)
U_FACTOR, U_EXPONENT, U_IAACO, U_NONE = 0, 1, 2, 3  # IAACO: eps(t) = exp(-2 (t / NC)^2) scales the exponent
# U_NONE: no Eq. 6 at all (every planner without the A*-guided heuristic); like U_FACTOR, beta stays fixed
# epsilon of Eq. 5 (Switches.epsmode)
EPS_CONST, EPS_RISING = 0, 1
# pheromone update rules (Switches.update)
UPD_AS, UPD_NMS, UPD_ACS, UPD_MMAS, UPD_IAACO, UPD_QBACK = 0, 1, 2, 3, 4, 5
# which ants deposit (Switches.deposit)
DEP_ALL, DEP_ITER_BEST, DEP_BEST_SO_FAR = 0, 1, 2
# exploitation probability schedules (Switches.q0mode): constant, IAACO's Gaussian decay, MAACO's V shape
Q0_CONST, Q0_IAACO, Q0_MAACO = 0, 1, 2
# pheromone bounds (Switches.clamp): none, static [tau_min, tau_max], MMAS's bounds from the best length
CLAMP_NONE, CLAMP_STATIC, CLAMP_MMAS = 0, 1, 2
# transition rules (Switches.rule): pheromone roulette (Eqs. 1, 11, 13) or IQACO's node-value scores
RULE_ACO, RULE_IQACO = 0, 1

D_MIN = 0.5  # floor on d_jE in eta = 1/d_jE so the goal cell's eta stays finite


# ---- the paper's equations, one small compiled function each (used by the engine and unit-tested)


@numba.njit(cache=True)
def eq5_log_eta(d_ij: float, d_je: float, eps: float) -> float:
    """log of Eq. 5 without u: -(eps d_ij + (1 - eps) d_je)."""
    return -(eps * d_ij + (1.0 - eps) * d_je)


@numba.njit(cache=True)
def eq5_eta(d_ij: float, d_je: float, eps: float, u: float) -> float:
    """Eq. 5: eta_ij = u / exp(eps d_ij + (1 - eps) d_je)."""
    return u * math.exp(eq5_log_eta(d_ij, d_je, eps))


@numba.njit(cache=True)
def eq6_u(n: int, n_max: int) -> float:
    """Eq. 6: u = exp(-(N / N_max)^2)."""
    return math.exp(-((n / n_max) ** 2))


@numba.njit(cache=True)
def eq7_q(n: int, n_max: int, l_b: float, l_best: float) -> float:
    """Eq. 7: q = exp((N - 1) / N_max) - 1 when the iteration best L_b beats the best so far L, else 0."""
    return math.exp((n - 1) / n_max) - 1.0 if l_b < l_best else 0.0


@numba.njit(cache=True)
def eq9_deposit(Q: float, length: float, gamma: float, turns: int) -> float:
    """Eq. 9: delta tau^k = Q / (L_k + gamma Z_k)."""
    return Q / (length + gamma * turns)


@numba.njit(cache=True)
def eq10_elite(Q: float, l_min: float) -> float:
    """Eq. 10: delta tau^b = Q / L_min."""
    return Q / l_min


@numba.njit(cache=True)
def eq12_mu(theta: float, inclusive: bool) -> float:
    """Eq. 12: mu = exp(-|theta / pi|) for |theta| < pi/2 (or <= with ``inclusive``), else 0."""
    a = abs(theta)
    limit = math.pi / 2
    if a < limit - 1e-12 or (inclusive and a <= limit + 1e-12):
        return math.exp(-a / math.pi)
    return 0.0


@numba.njit(cache=True)
def eq14_phi(same_heading: bool, chi: float) -> float:
    """Eq. 14: phi = chi when the move keeps the previous heading, else 1 - chi."""
    return chi if same_heading else 1.0 - chi


@numba.njit(cache=True, inline="always")
def _turn_index(prev: int, d: int) -> int:
    k = (d - prev) & 7
    return 8 - k if k > 4 else k


@numba.njit(cache=True)
def _fill_row(i, w, mask, dist_goal, log_eta, log_eta_turn, log_static, mode, beta_eff, eps, H, H2, lw, lw2):
    """Cache H[i*8 + d] = eta^beta (times a variant's fixed factors) for the legal moves of cell i.

    The transition weight of a move is then tau^alpha * H (Eqs. 1-2, 5, 11, 13), so pheromone
    changes (evaporation, ACS's local update) never invalidate the cache; a row is recomputed only
    when beta changes (Eq. 6's u makes it change every iteration). Rows are scaled so their largest
    entry is 1, which leaves a roulette over the cell's moves unchanged and keeps Eq. 5's
    exponentials in range. With a turn table (MAACO) H2 holds the turning moves' values, scaled by
    the same factor so the two can meet in one roulette. ``log_static`` adds fixed per-edge factors
    (IAACO's angle guidance and obstacle exclusion) outside beta.
    """
    turn_table = log_eta_turn.shape[0] > 0
    static = log_static.shape[0] > 0
    moves = mask[i]
    lw[:] = -np.inf  # scratch rows of the caller's: an allocation per call was a fifth of a colony's time
    lw2[:] = -np.inf
    top = -np.inf
    for d in range(8):
        if not (moves >> d) & 1:
            continue
        e = i * 8 + d
        j = i + DY[d] * w + DX[d]
        dj = dist_goal[j]
        if not math.isfinite(dj):
            continue  # cut off from the goal (obstacle-aware distances only)
        if mode == HEUR_GOAL_INV:
            le = -math.log(max(dj, D_MIN))
        elif mode == HEUR_STEP_INV:
            le = -math.log(COST[d])  # Eq. 2
        elif mode == HEUR_EQ5:
            le = eq5_log_eta(COST[d], dj, eps)  # Eq. 5; u is folded into beta_eff or cancels
        else:
            le = log_eta[e]
        extra = log_static[e] if static else 0.0
        if le > -np.inf:
            lw[d] = beta_eff * le + extra
            top = max(top, lw[d])
        if turn_table and log_eta_turn[e] > -np.inf:
            lw2[d] = beta_eff * log_eta_turn[e] + extra
            top = max(top, lw2[d])
    for d in range(8):
        H[i * 8 + d] = math.exp(lw[d] - top) if lw[d] > -np.inf else 0.0
        if turn_table:
            H2[i * 8 + d] = math.exp(lw2[d] - top) if lw2[d] > -np.inf else 0.0


@numba.njit(cache=True)
def _q0_at(mode, q0, n_it, iters):
    """Exploitation probability for iteration n_it (ACS constant, IAACO decay, MAACO V shape)."""
    if mode == Q0_IAACO:
        return q0 * math.exp(-0.5 * (n_it / iters) ** 2)
    if mode == Q0_MAACO:
        turn = 0.7 * iters
        if n_it <= turn:
            return q0 * (1.0 - n_it / turn)
        return q0 * (n_it - turn) / (iters - turn)
    return q0


@numba.njit(cache=True)
def _longer(a, fill):
    """``a`` with twice the slots, the new ones set to ``fill``."""
    out = np.full(2 * a.shape[0], fill, dtype=a.dtype)
    out[: a.shape[0]] = a
    return out


@numba.njit(cache=True)
def _deposit(tau, cells, dirs, k, steps, amount):
    for s in range(steps):
        tau[cells[k, s] * 8 + dirs[k, s]] += amount



def _move_tables() -> tuple[np.ndarray, np.ndarray]:
    """For every 8-bit move mask, its number of set bits and their directions in increasing order."""
    count = np.zeros(256, dtype=np.int64)
    dirs = np.zeros((256, 8), dtype=np.int64)
    for m in range(256):
        for d in range(8):
            if (m >> d) & 1:
                dirs[m, count[m]] = d
                count[m] += 1
    return count, dirs


MOVE_COUNT, MOVE_DIRS = _move_tables()


class Kernel(NamedTuple):
    """What selects a compiled kernel: the variant's switches plus what its inputs switch on or off."""

    sw: Switches
    turn_table: bool  # MAACO's own eta for turning moves
    static: bool  # fixed per-edge factors (IAACO)
    turns: bool  # a turn factor other than 1 (Eqs. 11-14)
    xi: bool  # ACS's local update: the trail changes within a generation
    alpha: int  # 0: no trail, 1: tau itself, 2: tau^alpha
    topk: bool  # MAACO's candidate rule


def specialisation(sw: Switches, prm: Params, turn_factor: np.ndarray, log_eta_turn: np.ndarray,
                   log_static: np.ndarray) -> Kernel:
    """The kernel a run needs, decided once per run from its switches and inputs."""
    alpha = 1 if prm.alpha == 1.0 else (0 if prm.alpha == 0.0 else 2)
    return Kernel(sw, log_eta_turn.shape[0] > 0, log_static.shape[0] > 0, bool(np.any(turn_factor != 1.0)),
                  prm.xi > 0.0, alpha, prm.topk > 0)


@lru_cache(maxsize=None)
def kernel(spec: Kernel):
    """The colony kernel compiled for one combination of switches (each a constant in it: no per-step tests).

    Every branch below on an upper-case name is decided at compile time; the walks are those of the one generic
    kernel this replaced, step for step and bit for bit (tests/test_aco_specialised.py).
    """
    sw = spec.sw
    HEUR, UMODE, EPSMODE, UPD, DEP = sw.heur, sw.umode, sw.epsmode, sw.update, sw.deposit
    GOAL_TAKE, NEG_FEEDBACK, EXTENDED, Q0MODE, CLAMP = sw.goal_take == 1, sw.neg_feedback == 1, sw.extended == 1, sw.q0mode, sw.clamp
    IQACO, EXT_PREFIX = sw.rule == RULE_IQACO, sw.ext_prefix == 1
    TURN_TABLE, STATIC, TURNS, XI, ALPHA, TOPK = spec.turn_table, spec.static, spec.turns, spec.xi, spec.alpha, spec.topk
    BETA_VARIES = (UMODE != U_FACTOR and UMODE != U_NONE) or EPSMODE == EPS_RISING
    # Trail times heuristic per edge, cached per cell and generation: the trail is fixed within a generation
    # unless ACS's local update moves it (the same products in the same order as computing them per step).
    CACHE = not IQACO and not XI
    GREEDY = IQACO or Q0MODE != Q0_CONST

    def run(mask, w, start, goal, dist_goal, turn_factor, first_prev, tau_init, log_eta, log_eta_turn, log_static, align,
            prm, ctl, seed):
        np.random.seed(seed)
        n_cells = mask.shape[0]
        ants = prm.ants
        limit = prm.iters if prm.iters > 0 else OPEN_MAX
        iters = prm.iters if prm.iters > 0 else OPEN_HORIZON  # N_max of the schedules
        alpha = prm.alpha
        rho = prm.rho
        Q = prm.Q
        tau0 = prm.tau0
        xi = prm.xi
        topk = prm.topk
        tau = tau_init.copy()
        H = np.zeros(n_cells * 8)
        H2 = np.zeros(n_cells * 8 if TURN_TABLE else 0)
        HT = np.zeros(n_cells * 8 if CACHE else 0)
        HT2 = np.zeros(n_cells * 8 if CACHE and TURN_TABLE else 0)
        row_iter = np.full(n_cells, -1, dtype=np.int64)
        ht_iter = np.full(n_cells, -1, dtype=np.int64)
        qv = np.zeros(n_cells)  # IQACO's node values
        qv[goal] = 1.0
        visited = np.zeros(n_cells, dtype=np.int32)
        max_len = n_cells + 1
        # Walk buffers in narrow types: a wandering ant writes one cell and one direction per step, and
        # int32 + int8 instead of two int64 cut that memory traffic by two thirds (it dominated long walks).
        cells = np.empty((ants, max_len), dtype=np.int32)
        dirs = np.empty((ants, max_len), dtype=np.int8)
        steps = np.zeros(ants, dtype=np.int64)
        lengths = np.full(ants, np.inf)
        turns = np.zeros(ants, dtype=np.int64)
        extended = np.zeros(ants, dtype=np.bool_)
        best_cells = np.empty(max_len, dtype=np.int32)
        best_dirs = np.empty(max_len, dtype=np.int8)
        best_steps = -1
        best_len = np.inf
        tau_max = prm.tau_max
        tau_min = prm.tau_min
        slots = prm.iters if prm.iters > 0 else HISTORY_START  # an open run's history follows its generations
        h_best = np.full(slots, np.nan)
        h_iter = np.full(slots, np.nan)
        h_mean = np.full(slots, np.nan)
        h_dead = np.zeros(slots, dtype=np.int64)
        h_ok = np.zeros(slots, dtype=np.int64)
        offs = DY * w + DX
        # F[prev + 1, d]: the turn factor of move d after move prev (row 0: before the first move, none), and the
        # moves it leaves possible: a move whose factor is 0 is never a candidate, so it is not even looked at.
        F = np.ones((9, 8))
        allowed = np.full(9, 255, dtype=np.int64)
        for p in range(8):
            bits = 0
            for d in range(8):
                F[p + 1, d] = turn_factor[_turn_index(p, d)]
                if F[p + 1, d] != 0.0:
                    bits |= 1 << d
            allowed[p + 1] = bits
        cw = np.empty(8)  # this step's candidates (weight > 0) in increasing direction: the roulette's order
        cd = np.empty(8, dtype=np.int64)
        weights = np.empty(8)
        row_lw = np.empty(8)
        row_lw2 = np.empty(8)
        walk_id = 0
        total_steps = 0
        since_improve = 0
        n_ext = int(round(prm.ext_fraction * ants)) if EXTENDED else 0
        for it in range(limit):
            if it > 0 and ctl[STOP] != 0:  # the budget is spent: stop between generations (at least one runs)
                break
            if it == h_best.shape[0]:  # an open run outgrew its history: double it
                h_best = _longer(h_best, np.nan)
                h_iter = _longer(h_iter, np.nan)
                h_mean = _longer(h_mean, np.nan)
                h_dead = _longer(h_dead, 0)
                h_ok = _longer(h_ok, 0)
            ctl[DONE] = it + 1
            n_it = min(it + 1, iters)  # the schedules' generation: held at N_max after it (open runs only)
            if UMODE == U_EXPONENT:
                beta_eff = prm.beta * eq6_u(n_it, iters)  # Eq. 6
            elif UMODE == U_IAACO:
                beta_eff = prm.beta * math.exp(-2.0 * (n_it / iters) ** 2)
            else:
                beta_eff = prm.beta
            eps = prm.eps * n_it / iters if EPSMODE == EPS_RISING else prm.eps
            q0 = _q0_at(Q0MODE, prm.q0, n_it, iters)
            ext_on = n_ext > 0 and n_it > prm.ext_start * iters
            stamp = it if BETA_VARIES else 0
            dead = 0
            for k in range(ants):
                walk_id += 1
                is_ext = ext_on and k >= ants - n_ext
                extended[k] = is_ext
                wk = (k + 1) / ants  # IQACO: this ant's weight on node values and its greed
                cur = start
                prev = first_prev
                visited[cur] = walk_id
                n = 0
                length = 0.0
                z = 0
                cells[k, 0] = start
                lengths[k] = np.inf
                n_back = 0
                # Extended ants' own rule: eta^ext_beta alone (H is eta^beta_eff, normalised per cell).
                ext_pow = prm.ext_beta / beta_eff if (is_ext and beta_eff > 0.0 and prm.ext_beta > 0.0) else 1.0
                if EXT_PREFIX and is_ext and best_steps > 0:
                    # An extended ant may set out from a random cell of the best path so far (keeping its prefix),
                    # re-walking the rest by its own rule: a late-stage local search around the incumbent.
                    i0 = np.random.randint(0, best_steps)
                    for s in range(i0):
                        dirs[k, s] = best_dirs[s]
                        cells[k, s + 1] = best_cells[s + 1]
                        visited[best_cells[s + 1]] = walk_id
                    n = i0
                    cur = best_cells[i0]
                    prev = best_dirs[i0 - 1] if i0 > 0 else first_prev
                    n_back = 1 if i0 > 0 else 0  # recount length and turns at the end
                while cur != goal:
                    if not IQACO and row_iter[cur] != stamp:
                        _fill_row(cur, w, mask, dist_goal, log_eta, log_eta_turn, log_static, HEUR, beta_eff, eps, H, H2,
                                  row_lw, row_lw2)
                        row_iter[cur] = stamp
                    cached = CACHE and not is_ext
                    if cached and ht_iter[cur] != it:
                        for d in range(8):
                            e = cur * 8 + d
                            if ALPHA == 1:
                                HT[e] = H[e] * tau[e]
                                if TURN_TABLE:
                                    HT2[e] = H2[e] * tau[e]
                            elif ALPHA == 2:
                                HT[e] = H[e] * tau[e] ** alpha
                                if TURN_TABLE:
                                    HT2[e] = H2[e] * tau[e] ** alpha
                            else:
                                HT[e] = H[e]
                                if TURN_TABLE:
                                    HT2[e] = H2[e]
                        ht_iter[cur] = it
                    p1 = prev + 1
                    moves = mask[cur] & allowed[p1] if TURNS else mask[cur]
                    total = 0.0
                    goal_dir = -1
                    nc = 0
                    best_d = -1
                    best_wt = 0.0
                    for j in range(MOVE_COUNT[moves]):
                        d = MOVE_DIRS[moves, j]
                        v = cur + offs[d]
                        if visited[v] == walk_id:
                            continue
                        e = cur * 8 + d
                        if IQACO:
                            wt = (1.0 - wk) / max(dist_goal[v], D_MIN) + wk * (1.0 + qv[v])
                        elif cached:
                            wt = HT2[e] if (TURN_TABLE and prev >= 0 and d != prev) else HT[e]
                        else:
                            wt = H2[e] if (TURN_TABLE and prev >= 0 and d != prev) else H[e]
                            if EXTENDED and ext_pow != 1.0:
                                wt = wt ** ext_pow
                            if not is_ext:  # extended ants ignore the trail
                                if ALPHA == 1:
                                    wt *= tau[e]
                                elif ALPHA == 2:
                                    wt *= tau[e] ** alpha
                        if TURNS:
                            wt *= F[p1, d]  # row 0 is all ones: the same as no factor before the first move
                        if wt > 0.0:
                            cw[nc] = wt
                            cd[nc] = d
                            nc += 1
                            total += wt
                            if wt > best_wt:
                                best_wt = wt
                                best_d = d
                            if v == goal:
                                goal_dir = d
                    if TOPK and topk > 0 and nc > topk:  # MAACO: keep the k candidates best aligned with the goal
                        weights[:] = 0.0
                        for j in range(nc):
                            weights[cd[j]] = cw[j]
                        for _ in range(nc - topk):
                            worst = -1
                            for d in range(8):
                                if weights[d] > 0.0 and (worst < 0 or align[cur * 8 + d] < align[cur * 8 + worst]):
                                    worst = d
                            weights[worst] = 0.0
                        total = 0.0
                        best_wt = 0.0
                        goal_dir = -1
                        nc = 0
                        for d in range(8):
                            if weights[d] > 0.0:
                                cw[nc] = weights[d]
                                cd[nc] = d
                                nc += 1
                                total += weights[d]
                                if weights[d] > best_wt:
                                    best_wt = weights[d]
                                    best_d = d
                                if cur + offs[d] == goal:
                                    goal_dir = d
                    if total <= 0.0:
                        if EXTENDED and is_ext and n > 0:
                            # Extended ants back out of dead ends: step back one cell and keep the dead end
                            # taboo (still marked visited), so the walk stays a simple path and ends, since
                            # every cell is entered at most once. Only a fully walled-in start deadlocks.
                            n -= 1
                            length -= COST[dirs[k, n]]
                            cur = cells[k, n]
                            prev = dirs[k, n - 1] if n > 0 else first_prev
                            n_back += 1
                            continue
                        break  # deadlock: no allowed move
                    greedy = wk if IQACO else q0
                    if GOAL_TAKE and goal_dir >= 0:
                        d = goal_dir
                    elif (GREEDY or q0 > 0.0) and greedy > 0.0 and np.random.random() < greedy:
                        d = best_d  # pseudo-random proportional rule
                    else:
                        r = np.random.random() * total
                        d = -1
                        acc = 0.0
                        for j in range(nc):
                            acc += cw[j]
                            d = cd[j]
                            if r < acc:
                                break
                    if prev >= 0 and d != prev:
                        z += 1
                    dirs[k, n] = d
                    if XI and not is_ext:  # ACS local update
                        e = cur * 8 + d
                        tau[e] = (1.0 - xi) * tau[e] + xi * tau0
                    length += COST[d]
                    cur = cur + offs[d]
                    visited[cur] = walk_id
                    n += 1
                    cells[k, n] = cur
                    prev = d
                total_steps += n + 2 * n_back  # moves made, backing out counted
                steps[k] = n
                if cur == goal:
                    if n_back > 0:  # turns of the path kept, not of the steps backed out of
                        z = 0
                        length = 0.0
                        p_d = first_prev
                        for s in range(n):
                            if p_d >= 0 and dirs[k, s] != p_d:
                                z += 1
                            p_d = dirs[k, s]
                            length += COST[p_d]
                    lengths[k] = length
                    turns[k] = z
                else:
                    dead += 1
            # ---- iteration statistics
            ib = -1
            ib_len = np.inf
            iw = -1
            iw_len = -1.0
            acc_len = 0.0
            n_ok = 0
            for k in range(ants):
                if lengths[k] < np.inf:
                    n_ok += 1
                    acc_len += lengths[k]
                    if lengths[k] < ib_len:
                        ib_len = lengths[k]
                        ib = k
                    if lengths[k] > iw_len:
                        iw_len = lengths[k]
                        iw = k
            prev_best = best_len
            if ib >= 0 and ib_len < best_len - 1e-12:
                best_len = ib_len
                best_steps = steps[ib]
                best_cells[: best_steps + 1] = cells[ib, : best_steps + 1]
                best_dirs[:best_steps] = dirs[ib, :best_steps]
                since_improve = 0
            else:
                since_improve += 1
            h_best[it] = best_len if best_len < np.inf else np.nan
            h_iter[it] = ib_len if ib >= 0 else np.nan
            h_mean[it] = acc_len / n_ok if n_ok > 0 else np.nan
            h_dead[it] = dead
            h_ok[it] = n_ok
            # ---- global update
            if UPD == UPD_QBACK:
                # IQACO: back-propagate node values along every successful path, q_j = max(q_j, d q_(j+1)).
                for k in range(ants):
                    if lengths[k] == np.inf:
                        continue
                    for s in range(steps[k] - 1, -1, -1):
                        disc = prm.disc_diag if (dirs[k, s] & 1) == 1 else prm.disc_straight
                        c = cells[k, s]
                        cand = disc * qv[cells[k, s + 1]]
                        if cand > qv[c]:
                            qv[c] = cand
                continue
            if UPD == UPD_ACS:
                # Only the best-so-far tour: tau <- (1 - rho) tau + rho Q / L_best on its edges.
                for s in range(best_steps if best_steps >= 0 else 0):
                    e = best_cells[s] * 8 + best_dirs[s]
                    tau[e] = (1.0 - rho) * tau[e] + rho * Q / best_len
            elif UPD == UPD_IAACO:
                if best_steps >= 0:
                    r = min(1.0, prm.kappa * prm.lsg / best_len)  # adaptive evaporation
                    tau *= 1.0 - r
                    for k in range(ants):
                        if lengths[k] < np.inf and not extended[k]:
                            _deposit(tau, cells, dirs, k, steps[k], r * Q / lengths[k])
                    bonus = r * (Q / best_len) * (best_len + iw_len) / 2.0
                    for s in range(best_steps):
                        tau[best_cells[s] * 8 + best_dirs[s]] += bonus
                    if iw >= 0 and iw != ib:
                        for s in range(steps[iw]):
                            e = cells[iw, s] * 8 + dirs[iw, s]
                            tau[e] = max(tau[e] - r * Q / iw_len, prm.neg_floor)
            else:
                tau *= 1.0 - rho  # Eqs. 3 and 8
                if DEP == DEP_BEST_SO_FAR:
                    if best_steps >= 0:
                        for s in range(best_steps):
                            tau[best_cells[s] * 8 + best_dirs[s]] += Q / best_len
                else:
                    for k in range(ants):
                        if lengths[k] == np.inf or extended[k] or (DEP == DEP_ITER_BEST and k != ib):
                            continue
                        if UPD == UPD_NMS:
                            amount = rho * eq9_deposit(Q, lengths[k], prm.gamma_turn, turns[k])  # Eqs. 8-9
                        else:
                            amount = Q / lengths[k]  # Eq. 4
                        _deposit(tau, cells, dirs, k, steps[k], amount)
                if UPD == UPD_NMS and ib >= 0 and ib_len < prev_best:
                    amount = eq7_q(n_it, iters, ib_len, prev_best) * eq10_elite(Q, ib_len)  # Eqs. 7, 8, 10
                    _deposit(tau, cells, dirs, ib, steps[ib], amount)
            if EXTENDED and n_ext > 0:
                # Extended ants walk apart from the trail; a path of theirs that beats the best so far joins it.
                for k in range(ants):
                    if extended[k] and lengths[k] < prev_best:
                        _deposit(tau, cells, dirs, k, steps[k], max(prm.ext_weight, 1.0) * Q / lengths[k])
            if NEG_FEEDBACK and n_ok > 1:
                # Negative feedback: every main ant longer than the iteration mean takes sigma (N / N_max) Q / L_k
                # off its edges (after its own positive deposit), so the balancing factor shifts the worse half of
                # the colony from positive to negative feedback as the run goes on; the worst path is one of them.
                sigma = prm.sigma * n_it / iters
                mean_len = acc_len / n_ok
                for k in range(ants):
                    if lengths[k] == np.inf or extended[k] or lengths[k] <= mean_len + 1e-12 or k == ib:
                        continue
                    for s in range(steps[k]):
                        e = cells[k, s] * 8 + dirs[k, s]
                        tau[e] = max(tau[e] - sigma * Q / lengths[k], prm.neg_floor)
            if CLAMP == CLAMP_MMAS and best_steps > 0:
                tau_max = 1.0 / (rho * best_len)
                pdec = prm.pbest ** (1.0 / best_steps)
                tau_min = tau_max * (1.0 - pdec) / ((prm.avg - 1.0) * pdec)
            if CLAMP != CLAMP_NONE and tau_max > 0.0:
                for e in range(tau.shape[0]):  # selects, not branches: the loop vectorises (it runs every generation)
                    t = tau[e]
                    tau[e] = tau_max if t > tau_max else (tau_min if t < tau_min else t)
            if prm.reinit > 0 and since_improve >= prm.reinit:
                # Stagnation: start the trail afresh (at tau_max where bounds are kept, as MMAS does).
                if tau_max > 0.0:
                    tau[:] = tau_max
                else:
                    tau[:] = tau_init
                since_improve = 0
        trail = qv if UPD == UPD_QBACK else tau
        if best_steps < 0:
            return np.empty(0, dtype=np.int64), np.inf, h_best, h_iter, h_mean, h_dead, h_ok, total_steps, trail
        return (best_cells[: best_steps + 1].astype(np.int64), best_len, h_best, h_iter, h_mean, h_dead, h_ok, total_steps,
                trail)

    # Each specialisation under a name of its own: numba names a compiled function's environment (where the
    # returned arrays' dtypes live) after its qualified name, so two cached closures both called
    # `kernel.<locals>.run` in one process shared one, and the second returned arrays with no dtype
    # ("NRT_adapt_ndarray_to_python: 'descr' is NULL", ACS after ACO in one worker).
    run.__name__ = run.__qualname__ = "colony_" + hashlib.sha1(repr(spec).encode()).hexdigest()[:16]
    return numba.njit(cache=True, nogil=True)(run)


def run_colony(mask, w, start, goal, dist_goal, turn_factor, first_prev, tau_init, log_eta, log_eta_turn, log_static, align,
               prm: Params, sw: Switches, ctl: np.ndarray, seed: int):
    """Run all iterations of one colony on the kernel compiled for its switches.

    ``turn_factor[k]`` multiplies a move that turns by k * 45 degrees (0 forbids it); ``first_prev``
    is the heading code assumed before the first move, or -1 for none. ``tau_init`` is the initial
    pheromone per edge; ``log_eta`` / ``log_eta_turn`` a variant's own heuristic per edge (HEUR_TABLE);
    ``log_static`` fixed per-edge log factors;
    ``align`` per-edge goal alignment for MAACO's top-k candidate rule (empty when unused); ``ctl`` the
    int64 control pair [STOP, DONE].
    Returns (best cells, best length, best-so-far, iteration best, iteration mean, deadlocks per
    iteration, arrivals per iteration, total ant steps, final trail). The trail is the pheromone per
    edge, or IQACO's node values per cell under UPD_QBACK.
    """
    run = kernel(specialisation(sw, prm, turn_factor, log_eta_turn, log_static))
    return run(mask, w, start, goal, dist_goal, turn_factor, first_prev, tau_init, log_eta, log_eta_turn, log_static, align,
               prm, ctl, seed)
