"""Compiled grid search: A*/Dijkstra (8-connected, octile) and Theta* (any-angle), no Python objects per node.

All kernels take the occupancy array (bool [H, W]) and the corner rule as ``cut``; node id = y * W + x.
The open list is a binary heap on three flat arrays (f, g, node) ordered by f, ties to the larger g,
so results are deterministic.
"""
from __future__ import annotations

import math

import numba
import numpy as np

from planbench.core.raycast import segment_collides

SQRT2 = math.sqrt(2.0)
DX = np.array([1, 1, 0, -1, -1, -1, 0, 1], dtype=np.int64)
DY = np.array([0, 1, 1, 1, 0, -1, -1, -1], dtype=np.int64)
COST = np.array([1.0, SQRT2, 1.0, SQRT2, 1.0, SQRT2, 1.0, SQRT2])
H_NONE, H_OCTILE = 0, 1


@numba.njit(cache=True, inline="always")
def _before(fa, ga, fb, gb) -> bool:
    return fa < fb or (fa == fb and ga > gb)


@numba.njit(cache=True)
def _push(hf, hg, hv, n, f, g, v):
    if n == hf.shape[0]:
        cap = 2 * n
        nf = np.empty(cap)
        ng = np.empty(cap)
        nv = np.empty(cap, dtype=np.int64)
        nf[:n] = hf[:n]
        ng[:n] = hg[:n]
        nv[:n] = hv[:n]
        hf, hg, hv = nf, ng, nv
    i = n
    hf[i] = f
    hg[i] = g
    hv[i] = v
    while i > 0:
        p = (i - 1) >> 1
        if _before(hf[i], hg[i], hf[p], hg[p]):
            hf[i], hf[p] = hf[p], hf[i]
            hg[i], hg[p] = hg[p], hg[i]
            hv[i], hv[p] = hv[p], hv[i]
            i = p
        else:
            break
    return hf, hg, hv, n + 1


@numba.njit(cache=True)
def _pop(hf, hg, hv, n):
    """Remove the root; the caller reads hf[0], hg[0], hv[0] first."""
    n -= 1
    hf[0] = hf[n]
    hg[0] = hg[n]
    hv[0] = hv[n]
    i = 0
    while True:
        l = 2 * i + 1
        if l >= n:
            break
        c = l
        r = l + 1
        if r < n and _before(hf[r], hg[r], hf[l], hg[l]):
            c = r
        if _before(hf[c], hg[c], hf[i], hg[i]):
            hf[i], hf[c] = hf[c], hf[i]
            hg[i], hg[c] = hg[c], hg[i]
            hv[i], hv[c] = hv[c], hv[i]
            i = c
        else:
            break
    return n


@numba.njit(cache=True, inline="always")
def _octile(x0, y0, x1, y1) -> float:
    dx = abs(x1 - x0)
    dy = abs(y1 - y0)
    return (dx + dy) + (SQRT2 - 2.0) * min(dx, dy)


@numba.njit(cache=True, inline="always")
def move_ok(occ, cut, x, y, d) -> bool:
    """Whether the 8-connected move in direction d from free cell (x, y) is legal."""
    h, w = occ.shape
    nx = x + DX[d]
    ny = y + DY[d]
    if nx < 0 or ny < 0 or nx >= w or ny >= h or occ[ny, nx]:
        return False
    if (d & 1) == 1 and not cut:
        if occ[y, nx] or occ[ny, x]:
            return False
    return True


@numba.njit(cache=True)
def astar(occ, cut, sx, sy, gx, gy, heuristic):
    """Octile A* (heuristic=1) or Dijkstra (0). Returns (length, parent array, expansions)."""
    h, w = occ.shape
    n_nodes = h * w
    g = np.full(n_nodes, np.inf)
    parent = np.full(n_nodes, -1, dtype=np.int64)
    closed = np.zeros(n_nodes, dtype=np.bool_)
    cap = 1024
    hf = np.empty(cap)
    hg = np.empty(cap)
    hv = np.empty(cap, dtype=np.int64)
    s = sy * w + sx
    goal = gy * w + gx
    g[s] = 0.0
    hf, hg, hv, n = _push(hf, hg, hv, 0, _octile(sx, sy, gx, gy) * heuristic, 0.0, s)
    expanded = 0
    while n > 0:
        u = hv[0]
        gu = hg[0]
        n = _pop(hf, hg, hv, n)
        if closed[u] or gu > g[u]:
            continue
        closed[u] = True
        expanded += 1
        if u == goal:
            break
        ux = u % w
        uy = u // w
        for d in range(8):
            if not move_ok(occ, cut, ux, uy, d):
                continue
            vx = ux + DX[d]
            vy = uy + DY[d]
            v = vy * w + vx
            if closed[v]:
                continue
            nd = gu + COST[d]
            if nd < g[v]:
                g[v] = nd
                parent[v] = u
                hf, hg, hv, n = _push(hf, hg, hv, n, nd + heuristic * _octile(vx, vy, gx, gy), nd, v)
    return g[goal], parent, expanded


@numba.njit(cache=True)
def distance_field(occ, cut, gx, gy):
    """Shortest 8-connected distance from every cell to (gx, gy) (moves are symmetric); inf if cut off."""
    h, w = occ.shape
    g = np.full(h * w, np.inf)
    closed = np.zeros(h * w, dtype=np.bool_)
    hf = np.empty(1024)
    hg = np.empty(1024)
    hv = np.empty(1024, dtype=np.int64)
    s = gy * w + gx
    g[s] = 0.0
    hf, hg, hv, n = _push(hf, hg, hv, 0, 0.0, 0.0, s)
    while n > 0:
        u = hv[0]
        gu = hf[0]
        n = _pop(hf, hg, hv, n)
        if closed[u]:
            continue
        closed[u] = True
        ux = u % w
        uy = u // w
        for d in range(8):
            if not move_ok(occ, cut, ux, uy, d):
                continue
            v = (uy + DY[d]) * w + ux + DX[d]
            nd = gu + COST[d]
            if nd < g[v]:
                g[v] = nd
                hf, hg, hv, n = _push(hf, hg, hv, n, nd, nd, v)
    return g.reshape(h, w)


@numba.njit(cache=True)
def thetastar(occ, cut, sx, sy, gx, gy):
    """Theta* with re-opening: any-angle parents through line of sight, never longer than the octile optimum.

    Nodes are re-opened when their g improves and the search stops only when the smallest f on the
    open list reaches g(goal); with the admissible Euclidean heuristic this makes the result no longer
    than any 8-connected path (each grid move is still relaxed), which plain Theta* does not promise.
    """
    h, w = occ.shape
    n_nodes = h * w
    g = np.full(n_nodes, np.inf)
    parent = np.full(n_nodes, -1, dtype=np.int64)
    hf = np.empty(1024)
    hg = np.empty(1024)
    hv = np.empty(1024, dtype=np.int64)
    s = sy * w + sx
    goal = gy * w + gx
    g[s] = 0.0
    parent[s] = s
    closed_rule = not cut
    hf, hg, hv, n = _push(hf, hg, hv, 0, math.hypot(gx - sx, gy - sy), 0.0, s)
    expanded = 0
    while n > 0:
        f_min = hf[0]
        u = hv[0]
        gu = hg[0]
        n = _pop(hf, hg, hv, n)
        if gu > g[u]:
            continue
        if f_min >= g[goal] - 1e-12:
            break
        expanded += 1
        ux = u % w
        uy = u // w
        p = parent[u]
        px = p % w
        py = p // w
        for d in range(8):
            if not move_ok(occ, cut, ux, uy, d):
                continue
            vx = ux + DX[d]
            vy = uy + DY[d]
            v = vy * w + vx
            cand = gu + COST[d]
            par = u
            if p != u:
                via = g[p] + math.hypot(vx - px, vy - py)
                if via < cand and not segment_collides(occ, px + 0.5, py + 0.5, vx + 0.5, vy + 0.5, closed_rule):
                    cand = via
                    par = p
            if cand < g[v] - 1e-12:
                g[v] = cand
                parent[v] = par
                hf, hg, hv, n = _push(hf, hg, hv, n, cand + math.hypot(gx - vx, gy - vy), cand, v)
    return g[goal], parent, expanded


@numba.njit(cache=True)
def trace(parent, w, sx, sy, gx, gy):
    """Cells [K, 2] from start to goal following parent pointers (empty if the goal has no parent)."""
    s = sy * w + sx
    v = gy * w + gx
    if v != s and parent[v] < 0:
        return np.empty((0, 2), dtype=np.int64)
    count = 1
    u = v
    while u != s:
        u = parent[u]
        count += 1
    out = np.empty((count, 2), dtype=np.int64)
    u = v
    for i in range(count - 1, -1, -1):
        out[i, 0] = u % w
        out[i, 1] = u // w
        if u != s:
            u = parent[u]
    return out
