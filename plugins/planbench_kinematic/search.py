"""The compiled hybrid A* search (Dolgov, Thrun, Montemerlo & Diebel 2008) and its holonomic heuristic."""
from __future__ import annotations

import math

import numba as nb
import numpy as np

from planbench_kinematic.curves import MAX_SEG, disc_free, step_pose, word_count, word_free, word_samples, words, wrap

SQRT2 = math.sqrt(2.0)
_DX = np.array([1, 1, 0, -1, -1, -1, 0, 1], dtype=np.int64)
_DY = np.array([0, 1, 1, 1, 0, -1, -1, -1], dtype=np.int64)


@nb.njit(cache=True)
def _heap_push(hf, hn, size, f, n) -> int:
    i = size
    while i > 0:
        p = (i - 1) >> 1
        if hf[p] <= f:
            break
        hf[i] = hf[p]
        hn[i] = hn[p]
        i = p
    hf[i] = f
    hn[i] = n
    return size + 1


@nb.njit(cache=True)
def _heap_pop(hf, hn, size):
    """Remove the smallest entry; returns (f, node, new size)."""
    f0, n0 = hf[0], hn[0]
    size -= 1
    f, n = hf[size], hn[size]
    i = 0
    while True:
        c = 2 * i + 1
        if c >= size:
            break
        if c + 1 < size and hf[c + 1] < hf[c]:
            c += 1
        if hf[c] >= f:
            break
        hf[i] = hf[c]
        hn[i] = hn[c]
        i = c
    if size > 0:
        hf[i] = f
        hn[i] = n
    return f0, n0, size


@nb.njit(cache=True)
def holonomic_distances(occ, gx: int, gy: int) -> np.ndarray:
    """8-connected obstacle-aware distance from every cell to the goal cell, no corner cutting (Dijkstra)."""
    h, w = occ.shape
    dist = np.full(h * w, np.inf)
    cap = 8 * h * w + 8
    hf = np.empty(cap)
    hn = np.empty(cap, np.int64)
    g0 = gy * w + gx
    dist[g0] = 0.0
    size = _heap_push(hf, hn, 0, 0.0, g0)
    while size > 0:
        d, n, size = _heap_pop(hf, hn, size)
        if d > dist[n]:
            continue
        x, y = n % w, n // w
        for k in range(8):
            nx, ny = x + _DX[k], y + _DY[k]
            if nx < 0 or ny < 0 or nx >= w or ny >= h or occ[ny, nx]:
                continue
            c = 1.0
            if _DX[k] != 0 and _DY[k] != 0:
                if occ[y, nx] or occ[ny, x]:
                    continue
                c = SQRT2
            m = ny * w + nx
            if d + c < dist[m]:
                dist[m] = d + c
                size = _heap_push(hf, hn, size, d + c, m)
    return dist.reshape(h, w)


@nb.njit(cache=True)
def _primitive_free(occ, rr, sample, x, y, th, kind, s, rad) -> bool:
    length = abs(s) * rad
    m = max(1, int(math.ceil(length / sample)))
    for k in range(1, m + 1):
        px, py, _ = step_pose(x, y, th, kind, s * k / m, rad)
        if not disc_free(occ, rr, px, py):
            return False
    return True


@nb.njit(cache=True, nogil=True)
def hybrid_astar(occ, hol, rr, sample, sx, sy, sth, gx, gy, goal_yaws, r, reverse, step, steer, heading_bins, xy_res,
                 reverse_cost, switch_cost, steer_cost, shot_every, nh_range, max_nodes, stop):
    """Search; returns (status, node arrays, goal node, the analytic word (kinds, lens, n), expansions).

    status 1 = solved, 0 = open list exhausted, -1 = node limit, -2 = stopped (another thread set ``stop[0]``: the
    run's budget; the search releases the GIL so a timer can). ``steer`` holds curvature levels in
    units of 1/r (e.g. -1, 0, 1); ``hol`` is the holonomic distance field of the goal cell.
    """
    h, w = occ.shape
    nx_ = int(math.ceil(w / xy_res))
    ny_ = int(math.ceil(h / xy_res))
    nstates = nx_ * ny_ * heading_bins
    best = np.full(nstates, np.inf)
    closed = np.zeros(nstates, np.bool_)
    X = np.empty(max_nodes)
    Y = np.empty(max_nodes)
    TH = np.empty(max_nodes)
    G = np.empty(max_nodes)
    PAR = np.empty(max_nodes, np.int64)
    PSTEER = np.empty(max_nodes, np.int64)
    PDIR = np.empty(max_nodes, np.int64)
    hf = np.empty(max_nodes)
    hn = np.empty(max_nodes, np.int64)
    kinds, lens = np.zeros((80, MAX_SEG), np.int64), np.zeros((80, MAX_SEG))
    nseg, total = np.zeros(80, np.int64), np.zeros(80)
    best_kinds = np.zeros(MAX_SEG, np.int64)
    best_lens = np.zeros(MAX_SEG)
    bin_w = 2.0 * math.pi / heading_bins

    X[0], Y[0], TH[0], G[0], PAR[0], PSTEER[0], PDIR[0] = sx, sy, wrap(sth), 0.0, -1, -1, 0
    nodes = 1
    size = _heap_push(hf, hn, 0, 0.0, 0)
    expansions = 0
    while size > 0:
        if stop[0] != 0:
            return -2, X[:nodes], Y[:nodes], TH[:nodes], PAR[:nodes], PSTEER[:nodes], PDIR[:nodes], -1, best_kinds, best_lens, 0, expansions
        f, n, size = _heap_pop(hf, hn, size)
        x, y, th = X[n], Y[n], TH[n]
        key = (int(y / xy_res) * nx_ + int(x / xy_res)) * heading_bins + int((th + math.pi) / bin_w) % heading_bins
        if closed[key]:
            continue
        closed[key] = True
        expansions += 1
        euclid = math.hypot(gx - x, gy - y)
        if expansions % shot_every == 1 or shot_every == 1 or euclid < nh_range:
            # Analytic expansion: the shortest collision-free curve to any accepted goal heading.
            best_total = np.inf
            best_n = 0
            for gi in range(len(goal_yaws)):
                c = words(x, y, th, gx, gy, goal_yaws[gi], r, reverse, kinds, lens, nseg, total)
                for j in range(c):
                    if total[j] >= best_total:
                        break
                    if word_free(occ, rr, sample, x, y, th, kinds[j], lens[j], nseg[j], r):
                        best_total = total[j]
                        best_n = nseg[j]
                        best_kinds[:] = kinds[j]
                        best_lens[:] = lens[j]
                        break
            if best_n > 0:
                return 1, X[:nodes], Y[:nodes], TH[:nodes], PAR[:nodes], PSTEER[:nodes], PDIR[:nodes], n, best_kinds, best_lens, best_n, expansions
        for si in range(len(steer)):
            k = steer[si]
            kind = 0 if k == 0.0 else (1 if k > 0 else -1)
            rad = r / abs(k) if k != 0.0 else 1.0
            s_unit = step / rad
            for d in (1, -1):
                if d < 0 and not reverse:
                    continue
                s = s_unit * d
                if not _primitive_free(occ, rr, sample, x, y, th, kind, s, rad):
                    continue
                cx, cy, cth = step_pose(x, y, th, kind, s, rad)
                cth = wrap(cth)
                ckey = (int(cy / xy_res) * nx_ + int(cx / xy_res)) * heading_bins + int((cth + math.pi) / bin_w) % heading_bins
                if closed[ckey]:
                    continue
                cost = step * (reverse_cost if d < 0 else 1.0) * (steer_cost if k != 0.0 else 1.0)
                if PDIR[n] != 0 and PDIR[n] != d:
                    cost += switch_cost
                g = G[n] + cost
                if g >= best[ckey]:
                    continue
                if nodes >= max_nodes:
                    return -1, X[:nodes], Y[:nodes], TH[:nodes], PAR[:nodes], PSTEER[:nodes], PDIR[:nodes], -1, best_kinds, best_lens, 0, expansions
                best[ckey] = g
                X[nodes], Y[nodes], TH[nodes], G[nodes], PAR[nodes], PSTEER[nodes], PDIR[nodes] = cx, cy, cth, g, n, si, d
                hx = hol[int(cy), int(cx)]
                e = math.hypot(gx - cx, gy - cy)
                nh = e
                if e < nh_range:
                    nh = np.inf
                    for gi in range(len(goal_yaws)):
                        cnt = words(cx, cy, cth, gx, gy, goal_yaws[gi], r, reverse, kinds, lens, nseg, total)
                        if cnt > 0 and total[0] < nh:
                            nh = total[0]
                size = _heap_push(hf, hn, size, g + max(hx, nh), nodes)
                nodes += 1
    return 0, X[:nodes], Y[:nodes], TH[:nodes], PAR[:nodes], PSTEER[:nodes], PDIR[:nodes], -1, best_kinds, best_lens, 0, expansions


@nb.njit(cache=True)
def trace(X, Y, TH, PAR, PSTEER, PDIR, goal_node, steer, r, step, sample, kinds, lens, n):
    """Samples (x, y, heading) of the found path: the primitives from the start, then the analytic word."""
    chain = []
    i = goal_node
    while i >= 0:
        chain.append(i)
        i = PAR[i]
    count = 1
    for c in range(len(chain) - 2, -1, -1):
        count += max(1, int(math.ceil(step / sample)))
    count += word_count(lens, n, r, sample)
    out = np.zeros((count, 3))
    first = chain[len(chain) - 1]
    out[0, 0], out[0, 1], out[0, 2] = X[first], Y[first], TH[first]
    j = 1
    for c in range(len(chain) - 2, -1, -1):
        node = chain[c]
        p = PAR[node]
        k = steer[PSTEER[node]]
        kind = 0 if k == 0.0 else (1 if k > 0 else -1)
        rad = r / abs(k) if k != 0.0 else 1.0
        s = step / rad * PDIR[node]
        m = max(1, int(math.ceil(step / sample)))
        for q in range(1, m + 1):
            px, py, pth = step_pose(X[p], Y[p], TH[p], kind, s * q / m, rad)
            out[j, 0], out[j, 1], out[j, 2] = px, py, pth
            j += 1
    g = chain[0]
    j = word_samples(X[g], Y[g], TH[g], kinds, lens, n, r, sample, out, j)
    return out[:j]
