"""The one compiled ACO engine: every variant is a configuration of ``run_colony``.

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

Parameters travel as two flat arrays (floats ``P``, ints ``S``) indexed by the constants below, so
adding a strategy never changes the kernel's signature.

Eq. 6's u (``S_UMODE``) is part of the A*-guided heuristic: colony.py sets ``U_NONE`` for every planner
without it. Extended ants (nf-aco, ``S_EXTENDED``) walk by their own rule: eta^P_EXT_BETA with no trail,
optionally from a random cell of the best path so far (``S_EXT_PREFIX``), backing out of dead ends
instead of deadlocking; every run reports ants launched and deadlocked (colony.run's info).
"""
from __future__ import annotations

import math

import numba
import numpy as np

from planbench_search.kernels import COST, DX, DY

# ---- float parameters P[...]
(P_ALPHA, P_BETA, P_RHO, P_Q, P_TAU0, P_EPS, P_GAMMA_TURN, P_Q0, P_XI, P_TAU_MIN, P_TAU_MAX, P_SIGMA, P_EXT_FRACTION,
 P_NEG_FLOOR, P_KAPPA, P_LSG, P_PBEST, P_AVG, P_DISC_STRAIGHT, P_DISC_DIAG, P_EXT_START, P_EXT_BETA, P_EXT_WEIGHT) = range(23)
N_P = 24
# ---- int parameters S[...]
(S_ANTS, S_ITERS, S_HEUR, S_UMODE, S_EPSMODE, S_UPDATE, S_DEPOSIT, S_GOAL_TAKE, S_REINIT, S_NEG_FEEDBACK, S_EXTENDED,
 S_Q0MODE, S_CLAMP, S_TOPK, S_RULE, S_EXT_PREFIX, S_STOP, S_DONE) = range(18)
N_S = 18
# S_STOP: set to 1 by another thread when the run's budget is spent (the kernel releases the GIL and checks it
# between generations); S_DONE: generations completed, written by the kernel.
# S_ITERS = 0 is an open run ("until the budget"): generations go on until S_STOP (at most OPEN_MAX), the history
# grows as they do, and the schedules over N_max (Eqs. 5-7, q0, extended ants, negative feedback) run over
# OPEN_HORIZON generations (Table 1's N_max) and hold their end value after it, so an open run is the same run as
# an `iterations = 50` one for its first 50 generations, and then keeps refining.
OPEN_HORIZON = 50
OPEN_MAX = 1_000_000
HISTORY_START = 64  # history slots of an open run before the first doubling

# heuristic modes (S_HEUR): built-in 1/d_jE, 1/d_ij, Eq. 5, or a per-edge table computed by the variant
HEUR_GOAL_INV, HEUR_STEP_INV, HEUR_EQ5, HEUR_TABLE = 0, 1, 2, 3
# how u of Eq. 6 enters Eq. 5 (S_UMODE)
U_FACTOR, U_EXPONENT, U_IAACO, U_NONE = 0, 1, 2, 3  # IAACO: eps(t) = exp(-2 (t / NC)^2) scales the exponent
# U_NONE: no Eq. 6 at all (every planner without the A*-guided heuristic); like U_FACTOR, beta stays fixed
# epsilon of Eq. 5 (S_EPSMODE)
EPS_CONST, EPS_RISING = 0, 1
# pheromone update rules (S_UPDATE)
UPD_AS, UPD_NMS, UPD_ACS, UPD_MMAS, UPD_IAACO, UPD_QBACK = 0, 1, 2, 3, 4, 5
# which ants deposit (S_DEPOSIT)
DEP_ALL, DEP_ITER_BEST, DEP_BEST_SO_FAR = 0, 1, 2
# exploitation probability schedules (S_Q0MODE): constant, IAACO's Gaussian decay, MAACO's V shape
Q0_CONST, Q0_IAACO, Q0_MAACO = 0, 1, 2
# pheromone bounds (S_CLAMP): none, static [tau_min, tau_max], MMAS's bounds from the best length
CLAMP_NONE, CLAMP_STATIC, CLAMP_MMAS = 0, 1, 2
# transition rules (S_RULE): pheromone roulette (Eqs. 1, 11, 13) or IQACO's node-value scores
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
def _fill_row(i, w, mask, dist_goal, log_eta, log_eta_turn, log_static, S, beta_eff, eps, H, H2, lw, lw2):
    """Cache H[i*8 + d] = eta^beta (times a variant's fixed factors) for the legal moves of cell i.

    The transition weight of a move is then tau^alpha * H (Eqs. 1-2, 5, 11, 13), so pheromone
    changes (evaporation, ACS's local update) never invalidate the cache; a row is recomputed only
    when beta changes (Eq. 6's u makes it change every iteration). Rows are scaled so their largest
    entry is 1, which leaves a roulette over the cell's moves unchanged and keeps Eq. 5's
    exponentials in range. With a turn table (MAACO) H2 holds the turning moves' values, scaled by
    the same factor so the two can meet in one roulette. ``log_static`` adds fixed per-edge factors
    (IAACO's angle guidance and obstacle exclusion) outside beta.
    """
    mode = S[S_HEUR]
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
def _q0_at(S, P, n_it, iters):
    """Exploitation probability for iteration n_it (ACS constant, IAACO decay, MAACO V shape)."""
    q0 = P[P_Q0]
    mode = S[S_Q0MODE]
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


@numba.njit(cache=True, nogil=True)
def run_colony(mask, w, start, goal, dist_goal, turn_factor, first_prev, tau_init, log_eta, log_eta_turn, log_static, align,
               P, S, seed):
    """Run all iterations of one colony.

    ``turn_factor[k]`` multiplies a move that turns by k * 45 degrees (0 forbids it); ``first_prev``
    is the heading code assumed before the first move, or -1 for none. ``tau_init`` is the initial
    pheromone per edge; ``log_eta`` / ``log_eta_turn`` a variant's own heuristic per edge (HEUR_TABLE);
    ``log_static`` fixed per-edge log factors;
    ``align`` per-edge goal alignment for MAACO's top-k candidate rule (empty when unused).
    Returns (best cells, best length, best-so-far, iteration best, iteration mean, deadlocks per
    iteration, arrivals per iteration, total ant steps, final trail). The trail is the pheromone per
    edge, or IQACO's node values per cell under UPD_QBACK.
    """
    np.random.seed(seed)
    n_cells = mask.shape[0]
    ants = S[S_ANTS]
    limit = S[S_ITERS] if S[S_ITERS] > 0 else OPEN_MAX
    iters = S[S_ITERS] if S[S_ITERS] > 0 else OPEN_HORIZON  # N_max of the schedules
    alpha = P[P_ALPHA]
    rho = P[P_RHO]
    Q = P[P_Q]
    tau0 = P[P_TAU0]
    xi = P[P_XI]
    upd = S[S_UPDATE]
    rule = S[S_RULE]
    topk = S[S_TOPK]
    turn_table = log_eta_turn.shape[0] > 0
    tau = tau_init.copy()
    H = np.zeros(n_cells * 8)
    H2 = np.zeros(n_cells * 8 if turn_table else 0)
    row_iter = np.full(n_cells, -1, dtype=np.int64)
    beta_varies = (S[S_UMODE] != U_FACTOR and S[S_UMODE] != U_NONE) or S[S_EPSMODE] == EPS_RISING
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
    tau_max = P[P_TAU_MAX]
    tau_min = P[P_TAU_MIN]
    slots = S[S_ITERS] if S[S_ITERS] > 0 else HISTORY_START  # an open run's history follows its generations
    h_best = np.full(slots, np.nan)
    h_iter = np.full(slots, np.nan)
    h_mean = np.full(slots, np.nan)
    h_dead = np.zeros(slots, dtype=np.int64)
    h_ok = np.zeros(slots, dtype=np.int64)
    offs = DY * w + DX
    weights = np.empty(8)
    row_lw = np.empty(8)
    row_lw2 = np.empty(8)
    walk_id = 0
    total_steps = 0
    since_improve = 0
    n_ext = int(round(P[P_EXT_FRACTION] * ants)) if S[S_EXTENDED] == 1 else 0
    for it in range(limit):
        if it > 0 and S[S_STOP] != 0:  # the budget is spent: stop between generations (at least one runs)
            break
        if it == h_best.shape[0]:  # an open run outgrew its history: double it
            h_best = _longer(h_best, np.nan)
            h_iter = _longer(h_iter, np.nan)
            h_mean = _longer(h_mean, np.nan)
            h_dead = _longer(h_dead, 0)
            h_ok = _longer(h_ok, 0)
        S[S_DONE] = it + 1
        n_it = min(it + 1, iters)  # the schedules' generation: held at N_max after it (open runs only)
        u = eq6_u(n_it, iters)  # Eq. 6
        if S[S_UMODE] == U_EXPONENT:
            beta_eff = P[P_BETA] * u
        elif S[S_UMODE] == U_IAACO:
            beta_eff = P[P_BETA] * math.exp(-2.0 * (n_it / iters) ** 2)
        else:
            beta_eff = P[P_BETA]
        eps = P[P_EPS] * n_it / iters if S[S_EPSMODE] == EPS_RISING else P[P_EPS]
        q0 = _q0_at(S, P, n_it, iters)
        ext_on = n_ext > 0 and n_it > P[P_EXT_START] * iters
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
            if is_ext and S[S_EXT_PREFIX] == 1 and best_steps > 0:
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
                stamp = it if beta_varies else 0
                if rule == RULE_ACO and row_iter[cur] != stamp:
                    _fill_row(cur, w, mask, dist_goal, log_eta, log_eta_turn, log_static, S, beta_eff, eps, H, H2,
                              row_lw, row_lw2)
                    row_iter[cur] = stamp
                a_k = 0.0 if is_ext else alpha  # extended ants ignore the trail
                # Extended ants' own rule: eta^beta_ext alone (H is eta^beta_eff, normalised per cell).
                ext_pow = P[P_EXT_BETA] / beta_eff if (is_ext and beta_eff > 0.0 and P[P_EXT_BETA] > 0.0) else 1.0
                moves = mask[cur]
                total = 0.0
                goal_dir = -1
                n_cand = 0
                best_d = -1
                best_wt = 0.0
                for d in range(8):
                    wt = 0.0
                    if (moves >> d) & 1:
                        v = cur + offs[d]
                        if visited[v] != walk_id:
                            e = cur * 8 + d
                            if rule == RULE_IQACO:
                                wt = (1.0 - wk) / max(dist_goal[v], D_MIN) + wk * (1.0 + qv[v])
                            else:
                                wt = H2[e] if (turn_table and prev >= 0 and d != prev) else H[e]
                                if ext_pow != 1.0:
                                    wt = wt ** ext_pow
                                if a_k == 1.0:
                                    wt *= tau[e]
                                elif a_k != 0.0:
                                    wt *= tau[e] ** a_k
                            if prev >= 0:
                                wt *= turn_factor[_turn_index(prev, d)]
                            if wt > 0.0:
                                n_cand += 1
                                total += wt
                                if wt > best_wt:
                                    best_wt = wt
                                    best_d = d
                                if v == goal:
                                    goal_dir = d
                    weights[d] = wt
                if topk > 0 and n_cand > topk:  # MAACO: keep the k candidates best aligned with the goal
                    for _ in range(n_cand - topk):
                        worst = -1
                        for d in range(8):
                            if weights[d] > 0.0 and (worst < 0 or align[cur * 8 + d] < align[cur * 8 + worst]):
                                worst = d
                        weights[worst] = 0.0
                    total = 0.0
                    best_wt = 0.0
                    goal_dir = -1
                    for d in range(8):
                        if weights[d] > 0.0:
                            total += weights[d]
                            if weights[d] > best_wt:
                                best_wt = weights[d]
                                best_d = d
                            if cur + offs[d] == goal:
                                goal_dir = d
                if total <= 0.0:
                    if is_ext and n > 0:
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
                greedy = wk if rule == RULE_IQACO else q0
                if goal_dir >= 0 and S[S_GOAL_TAKE] == 1:
                    d = goal_dir
                elif greedy > 0.0 and np.random.random() < greedy:
                    d = best_d  # pseudo-random proportional rule
                else:
                    r = np.random.random() * total
                    d = -1
                    acc = 0.0
                    for dd in range(8):
                        if weights[dd] > 0.0:
                            acc += weights[dd]
                            d = dd
                            if r < acc:
                                break
                if prev >= 0 and d != prev:
                    z += 1
                dirs[k, n] = d
                if xi > 0.0 and not is_ext:  # ACS local update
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
        if upd == UPD_QBACK:
            # IQACO: back-propagate node values along every successful path, q_j = max(q_j, d q_(j+1)).
            for k in range(ants):
                if lengths[k] == np.inf:
                    continue
                for s in range(steps[k] - 1, -1, -1):
                    disc = P[P_DISC_DIAG] if (dirs[k, s] & 1) == 1 else P[P_DISC_STRAIGHT]
                    c = cells[k, s]
                    cand = disc * qv[cells[k, s + 1]]
                    if cand > qv[c]:
                        qv[c] = cand
            continue
        if upd == UPD_ACS:
            # Only the best-so-far tour: tau <- (1 - rho) tau + rho Q / L_best on its edges.
            for s in range(best_steps if best_steps >= 0 else 0):
                e = best_cells[s] * 8 + best_dirs[s]
                tau[e] = (1.0 - rho) * tau[e] + rho * Q / best_len
        elif upd == UPD_IAACO:
            if best_steps >= 0:
                r = min(1.0, P[P_KAPPA] * P[P_LSG] / best_len)  # adaptive evaporation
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
                        tau[e] = max(tau[e] - r * Q / iw_len, P[P_NEG_FLOOR])
        else:
            tau *= 1.0 - rho  # Eqs. 3 and 8
            dep = S[S_DEPOSIT]
            if dep == DEP_BEST_SO_FAR:
                if best_steps >= 0:
                    for s in range(best_steps):
                        tau[best_cells[s] * 8 + best_dirs[s]] += Q / best_len
            else:
                for k in range(ants):
                    if lengths[k] == np.inf or extended[k] or (dep == DEP_ITER_BEST and k != ib):
                        continue
                    if upd == UPD_NMS:
                        amount = rho * eq9_deposit(Q, lengths[k], P[P_GAMMA_TURN], turns[k])  # Eqs. 8-9
                    else:
                        amount = Q / lengths[k]  # Eq. 4
                    _deposit(tau, cells, dirs, k, steps[k], amount)
            if upd == UPD_NMS and ib >= 0 and ib_len < prev_best:
                amount = eq7_q(n_it, iters, ib_len, prev_best) * eq10_elite(Q, ib_len)  # Eqs. 7, 8, 10
                _deposit(tau, cells, dirs, ib, steps[ib], amount)
        if n_ext > 0:
            # Extended ants walk apart from the trail; a path of theirs that beats the best so far joins it.
            for k in range(ants):
                if extended[k] and lengths[k] < prev_best:
                    _deposit(tau, cells, dirs, k, steps[k], max(P[P_EXT_WEIGHT], 1.0) * Q / lengths[k])
        if S[S_NEG_FEEDBACK] == 1 and n_ok > 1:
            # Negative feedback: every main ant longer than the iteration mean takes sigma (N / N_max) Q / L_k
            # off its edges (after its own positive deposit), so the balancing factor shifts the worse half of
            # the colony from positive to negative feedback as the run goes on; the worst path is one of them.
            sigma = P[P_SIGMA] * n_it / iters
            mean_len = acc_len / n_ok
            for k in range(ants):
                if lengths[k] == np.inf or extended[k] or lengths[k] <= mean_len + 1e-12 or k == ib:
                    continue
                for s in range(steps[k]):
                    e = cells[k, s] * 8 + dirs[k, s]
                    tau[e] = max(tau[e] - sigma * Q / lengths[k], P[P_NEG_FLOOR])
        if S[S_CLAMP] == CLAMP_MMAS and best_steps > 0:
            tau_max = 1.0 / (rho * best_len)
            pdec = P[P_PBEST] ** (1.0 / best_steps)
            tau_min = tau_max * (1.0 - pdec) / ((P[P_AVG] - 1.0) * pdec)
        if S[S_CLAMP] != CLAMP_NONE and tau_max > 0.0:
            for e in range(tau.shape[0]):
                if tau[e] > tau_max:
                    tau[e] = tau_max
                elif tau[e] < tau_min:
                    tau[e] = tau_min
        if S[S_REINIT] > 0 and since_improve >= S[S_REINIT]:
            # Stagnation: start the trail afresh (at tau_max where bounds are kept, as MMAS does).
            if tau_max > 0.0:
                tau[:] = tau_max
            else:
                tau[:] = tau_init
            since_improve = 0
    trail = qv if upd == UPD_QBACK else tau
    if best_steps < 0:
        return np.empty(0, dtype=np.int64), np.inf, h_best, h_iter, h_mean, h_dead, h_ok, total_steps, trail
    return best_cells[: best_steps + 1].astype(np.int64), best_len, h_best, h_iter, h_mean, h_dead, h_ok, total_steps, trail
