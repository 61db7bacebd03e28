"""The one compiled ACO engine: every variant is a configuration of ``run_colony``.

Pheromone lives on directed edges (cell x 8 directions, index cell * 8 + d). All ants of every
iteration walk inside compiled code and the pheromone update runs there too, so a whole run is one
call; the random stream is numba's, seeded at the start of the call, so a seed gives the same run
bit for bit. The transition weight of move d from cell i is

    W[i, d] * F[turn]                                        (Eqs. 1, 11, 13)

where W = tau^alpha * eta^beta is cached per cell for the current iteration (normalised per cell,
which does not change a roulette over that cell's moves and keeps Eq. 5's exponentials in range),
and F is the turn-dependent product mu^nu * phi^gamma of Eqs. 12 and 14, looked up by the turn
between the previous and the candidate move (0, 45, 90, 135 or 180 degrees).

Parameters travel as two flat arrays (floats ``P``, ints ``S``) indexed by the constants below, so
adding a strategy never changes the kernel's signature.
"""
from __future__ import annotations

import math

import numba
import numpy as np

from planbench_search.kernels import COST, DX, DY

# ---- float parameters P[...]
P_ALPHA, P_BETA, P_RHO, P_Q, P_TAU0, P_EPS, P_GAMMA_TURN, P_Q0, P_XI, P_TAU_MIN, P_TAU_MAX = range(11)
P_ELITE_WEIGHT, P_SIGMA, P_EXT_FRACTION, P_NEG_FLOOR = range(11, 15)
N_P = 16
# ---- int parameters S[...]
S_ANTS, S_ITERS, S_HEUR, S_UMODE, S_EPSMODE, S_UPDATE, S_DEPOSIT, S_GOAL_TAKE, S_REINIT = range(9)
S_NEG_FEEDBACK, S_EXT_START = range(9, 11)
N_S = 12

# heuristic modes (S_HEUR)
HEUR_GOAL_INV, HEUR_STEP_INV, HEUR_EQ5 = 0, 1, 2
# how u of Eq. 6 enters Eq. 5 (S_UMODE)
U_FACTOR, U_EXPONENT = 0, 1
# epsilon of Eq. 5 (S_EPSMODE)
EPS_CONST, EPS_RISING = 0, 1
# pheromone update rules (S_UPDATE)
UPD_AS, UPD_NMS, UPD_ACS = 0, 1, 2
# which ants deposit (S_DEPOSIT)
DEP_ALL, DEP_ITER_BEST, DEP_BEST_SO_FAR = 0, 1, 2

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
def _fill_row(i, w, mask, tau, dist_goal, P, S, beta_eff, eps, W):
    """W[i*8 + d] for every legal move d of cell i, scaled so the largest is 1 (Eqs. 1-2, 5)."""
    alpha = P[P_ALPHA]
    mode = S[S_HEUR]
    moves = mask[i]
    lw = np.empty(8)
    top = -np.inf
    for d in range(8):
        lw[d] = -np.inf
        if not (moves >> d) & 1:
            continue
        j = i + DY[d] * w + DX[d]
        dj = dist_goal[j]
        if not math.isfinite(dj):
            continue  # cut off from the goal (obstacle-aware distances only)
        if mode == HEUR_GOAL_INV:
            le = -math.log(max(dj, D_MIN))
        elif mode == HEUR_STEP_INV:
            le = -math.log(COST[d])  # Eq. 2
        else:
            le = eq5_log_eta(COST[d], dj, eps)  # Eq. 5; u is folded into beta_eff or cancels
        v = alpha * math.log(tau[i * 8 + d]) + beta_eff * le
        lw[d] = v
        if v > top:
            top = v
    for d in range(8):
        W[i * 8 + d] = math.exp(lw[d] - top) if lw[d] > -np.inf else 0.0


@numba.njit(cache=True)
def run_colony(mask, w, start, goal, dist_goal, turn_factor, first_prev, P, S, seed):
    """Run all iterations of one colony.

    Returns (best cells, best length, best-so-far, iteration best, iteration mean, deadlocks per
    iteration, arrivals per iteration, total ant steps, final pheromone).

    ``turn_factor[k]`` multiplies a move that turns by k * 45 degrees (0 forbids it); ``first_prev``
    is the heading code assumed before the first move, or -1 for none (then no turn factor applies).
    Histories per iteration: best so far, iteration best, iteration mean, deadlocked ants.
    """
    np.random.seed(seed)
    n_cells = mask.shape[0]
    ants = S[S_ANTS]
    iters = S[S_ITERS]
    alpha = P[P_ALPHA]
    rho = P[P_RHO]
    Q = P[P_Q]
    tau0 = P[P_TAU0]
    tau_min = P[P_TAU_MIN]
    tau_max = P[P_TAU_MAX]
    q0 = P[P_Q0]
    xi = P[P_XI]
    tau = np.full(n_cells * 8, tau0)
    W = np.zeros(n_cells * 8)
    row_iter = np.full(n_cells, -1, dtype=np.int64)
    visited = np.zeros(n_cells, dtype=np.int64)
    max_len = n_cells + 1
    cells = np.empty((ants, max_len), dtype=np.int64)
    dirs = np.empty((ants, max_len), dtype=np.int64)
    steps = np.zeros(ants, dtype=np.int64)
    lengths = np.full(ants, np.inf)
    turns = np.zeros(ants, dtype=np.int64)
    best_cells = np.empty(max_len, dtype=np.int64)
    best_dirs = np.empty(max_len, dtype=np.int64)
    best_steps = -1
    best_len = np.inf
    h_best = np.full(iters, np.nan)
    h_iter = np.full(iters, np.nan)
    h_mean = np.full(iters, np.nan)
    h_dead = np.zeros(iters, dtype=np.int64)
    h_ok = np.zeros(iters, dtype=np.int64)
    offs = DY * w + DX
    weights = np.empty(8)
    walk_id = 0
    total_steps = 0
    since_improve = 0
    for it in range(iters):
        n_it = it + 1
        u = eq6_u(n_it, iters)  # Eq. 6
        beta_eff = P[P_BETA] * u if S[S_UMODE] == U_EXPONENT else P[P_BETA]
        eps = P[P_EPS] * n_it / iters if S[S_EPSMODE] == EPS_RISING else P[P_EPS]
        dead = 0
        for k in range(ants):
            walk_id += 1
            cur = start
            prev = first_prev
            visited[cur] = walk_id
            n = 0
            length = 0.0
            z = 0
            cells[k, 0] = start
            lengths[k] = np.inf
            while cur != goal:
                if row_iter[cur] != it:
                    _fill_row(cur, w, mask, tau, dist_goal, P, S, beta_eff, eps, W)
                    row_iter[cur] = it
                moves = mask[cur]
                total = 0.0
                goal_dir = -1
                best_d = -1
                best_wt = -1.0
                for d in range(8):
                    wt = 0.0
                    if (moves >> d) & 1:
                        v = cur + offs[d]
                        if visited[v] != walk_id:
                            wt = W[cur * 8 + d]
                            if prev >= 0:
                                wt *= turn_factor[_turn_index(prev, d)]
                            if wt > 0.0 and v == goal:
                                goal_dir = d
                    weights[d] = wt
                    total += wt
                    if wt > best_wt:
                        best_wt = wt
                        best_d = d
                if total <= 0.0:
                    break  # deadlock: no allowed move
                if goal_dir >= 0 and S[S_GOAL_TAKE] == 1:
                    d = goal_dir
                elif q0 > 0.0 and np.random.random() < q0:
                    d = best_d  # pseudo-random proportional rule (ACS)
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
                if xi > 0.0:  # ACS local update, then this cell's cached weights are stale
                    e = cur * 8 + d
                    tau[e] = (1.0 - xi) * tau[e] + xi * tau0
                    row_iter[cur] = -1
                length += COST[d]
                cur = cur + offs[d]
                visited[cur] = walk_id
                n += 1
                cells[k, n] = cur
                prev = d
            total_steps += n
            steps[k] = n
            if cur == goal:
                lengths[k] = length
                turns[k] = z
            else:
                dead += 1
        # ---- iteration statistics
        ib = -1
        ib_len = np.inf
        acc_len = 0.0
        n_ok = 0
        for k in range(ants):
            if lengths[k] < np.inf:
                n_ok += 1
                acc_len += lengths[k]
                if lengths[k] < ib_len:
                    ib_len = lengths[k]
                    ib = k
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
        # ---- global pheromone update
        upd = S[S_UPDATE]
        if upd == UPD_ACS:
            # Only the best-so-far tour: tau <- (1 - rho) tau + rho / L_best on its edges.
            if best_steps >= 0:
                for s in range(best_steps):
                    e = best_cells[s] * 8 + best_dirs[s]
                    tau[e] = (1.0 - rho) * tau[e] + rho * Q / best_len
        else:
            tau *= 1.0 - rho  # Eqs. 3 and 8
            dep = S[S_DEPOSIT]
            if dep == DEP_BEST_SO_FAR:
                if best_steps >= 0:
                    amount = Q / best_len
                    for s in range(best_steps):
                        tau[best_cells[s] * 8 + best_dirs[s]] += amount
            else:
                for k in range(ants):
                    if lengths[k] == np.inf or (dep == DEP_ITER_BEST and k != ib):
                        continue
                    if upd == UPD_NMS:
                        amount = rho * eq9_deposit(Q, lengths[k], P[P_GAMMA_TURN], turns[k])  # Eqs. 8-9
                    else:
                        amount = Q / lengths[k]  # Eq. 4
                    for s in range(steps[k]):
                        tau[cells[k, s] * 8 + dirs[k, s]] += amount
            if upd == UPD_NMS and ib >= 0 and ib_len < prev_best:
                amount = eq7_q(n_it, iters, ib_len, prev_best) * eq10_elite(Q, ib_len)  # Eqs. 7, 8, 10
                for s in range(steps[ib]):
                    tau[cells[ib, s] * 8 + dirs[ib, s]] += amount
        if tau_max > 0.0:
            for e in range(tau.shape[0]):
                if tau[e] > tau_max:
                    tau[e] = tau_max
                elif tau[e] < tau_min:
                    tau[e] = tau_min
        if S[S_REINIT] > 0 and since_improve >= S[S_REINIT]:
            tau[:] = tau_max if tau_max > 0.0 else tau0
            since_improve = 0
    if best_steps < 0:
        return np.empty(0, dtype=np.int64), np.inf, h_best, h_iter, h_mean, h_dead, h_ok, total_steps, tau
    return best_cells[: best_steps + 1].copy(), best_len, h_best, h_iter, h_mean, h_dead, h_ok, total_steps, tau
