"""Compiled grid search: A*/Dijkstra (8-connected, octile) and Theta* (any-angle), no Python objects per node.

Kernels take the map's move mask (GridMap.move_mask, which encodes the corner rule); node id = y * W + x.
The open list is a 4-ary heap on three flat arrays (f, g, node) ordered by f, ties to the larger g,
so results are deterministic.
"""
from __future__ import annotations

import math

import numba
import numpy as np
from numba import uint64 as U


SQRT2 = math.sqrt(2.0)
DX = np.array([1, 1, 0, -1, -1, -1, 0, 1], dtype=np.int64)
DY = np.array([0, 1, 1, 1, 0, -1, -1, -1], dtype=np.int64)
COST = np.array([1.0, SQRT2, 1.0, SQRT2, 1.0, SQRT2, 1.0, SQRT2])
H_NONE, H_OCTILE = 0, 1
TIE_TOL = 1e-9


@numba.njit(cache=True, inline="always")
def _before(fa, ga, fb, gb) -> bool:
    # Lengths are a + b*sqrt(2); distinct ones differ by far more than 1e-9, rounding noise by far less,
    # so this tolerance makes ties exact and lets the larger g win them (fewer expansions).
    if fa < fb - TIE_TOL:
        return True
    return fa <= fb + TIE_TOL and ga > gb + TIE_TOL


@numba.njit(cache=True)
def _grow(heap):
    """Double the heap's capacity (rare: the workspace heap starts at one slot per cell)."""
    out = np.empty((2 * heap.shape[0], 3))
    out[: heap.shape[0]] = heap
    return out


@numba.njit(cache=True, inline="always")
def _sift_up(heap, i, f, g, v):
    """Move the hole at ``i`` up past every parent that (f, g) goes before, then fill it.

    Rows are indexed as unsigned integers (U): numba then emits no negative-index wraparound test per access."""
    while i > 0:
        p = (i - 1) >> 2
        pu = U(p)
        if _before(f, g, heap[pu, U(0)], heap[pu, U(1)]):
            iu = U(i)
            heap[iu, U(0)] = heap[pu, U(0)]
            heap[iu, U(1)] = heap[pu, U(1)]
            heap[iu, U(2)] = heap[pu, U(2)]
            i = p
        else:
            break
    iu = U(i)
    heap[iu, U(0)] = f
    heap[iu, U(1)] = g
    heap[iu, U(2)] = v


@numba.njit(cache=True, inline="always")
def _push(heap, n, f, g, v):
    """Sift a new entry (f, g, node) up; the caller has made room. Returns the new size.

    One row per entry keeps f, g and the node in one cache line and the heap is 4-ary (half the
    levels of a binary one): the heap is where a grid search spends its time.
    """
    _sift_up(heap, n, f, g, v)
    return n + 1


@numba.njit(cache=True, inline="always")
def _pop(heap, n):
    """Remove the root (read row 0 first). Bottom-up: the hole sinks along the smallest children to a
    leaf, then the last entry rises from there, which takes about half the comparisons of a plain
    sift-down because the last entry nearly always belongs near the bottom."""
    n -= 1
    if n == 0:
        return 0
    i = 0
    while True:
        first = 4 * i + 1
        if first >= n:
            break
        c = first
        for k in range(first + 1, min(first + 4, n)):
            ku, cu = U(k), U(c)
            if _before(heap[ku, U(0)], heap[ku, U(1)], heap[cu, U(0)], heap[cu, U(1)]):
                c = k
        iu, cu = U(i), U(c)
        heap[iu, U(0)] = heap[cu, U(0)]
        heap[iu, U(1)] = heap[cu, U(1)]
        heap[iu, U(2)] = heap[cu, U(2)]
        i = c
    nu = U(n)
    _sift_up(heap, i, heap[nu, U(0)], heap[nu, U(1)], heap[nu, U(2)])
    return n


@numba.njit(cache=True, inline="always")
def _octile(x0, y0, x1, y1) -> float:
    dx = abs(x1 - x0)
    dy = abs(y1 - y0)
    return (dx + dy) + (SQRT2 - 2.0) * min(dx, dy)


# The search loops below never reassign their heap: a loop that may swap the array for a grown copy makes numba
# keep reference counts and reload its data pointer on every push, which cost a third of A*'s time. Each loop
# expands a node only with room for its ROOM successors and otherwise returns done=False; its driver grows the
# heap and calls it again, which resumes exactly where it stopped (all state is in g, parent, heap and n).
ROOM = 8


@numba.njit(cache=True)
def astar(mask, w, sx, sy, gx, gy, heuristic, g, parent, heap):
    """Octile A* (heuristic=1) or Dijkstra (0) over a move mask (GridMap.move_mask), in a reused workspace.

    Returns (length, expansions, heap); the heap is returned because it may have grown.
    """
    g[:] = np.inf
    s = sy * w + sx
    goal = gy * w + gx
    g[s] = 0.0
    n = _push(heap, 0, _octile(sx, sy, gx, gy) * heuristic, 0.0, s)
    n, expanded, done = _astar_loop(mask, w, goal, gx, gy, heuristic, g, parent, heap, n, 0)
    while not done:
        heap = _grow(heap)
        n, expanded, done = _astar_loop(mask, w, goal, gx, gy, heuristic, g, parent, heap, n, expanded)
    return g[goal], expanded, heap


@numba.njit(cache=True)
def _astar_loop(mask, w, goal, gx, gy, heuristic, g, parent, heap, n, expanded):
    """A*'s main loop from an open list of n entries; returns (n, expanded, done)."""
    room = heap.shape[0] - ROOM
    while n > 0:
        if n > room:
            return n, expanded, False
        u = int(heap[0, 2])
        gu = heap[0, 1]
        n = _pop(heap, n)
        if gu > g[U(u)]:  # a stale entry: u was reached more cheaply since (the heuristic is consistent,
            continue      # so the one entry with gu == g[u] is popped once and no closed set is needed)
        expanded += 1
        if u == goal:
            break
        ux = u % w
        uy = u // w
        moves = mask[U(u)]
        for d in range(8):
            if not (moves >> d) & 1:
                continue
            vx = ux + DX[d]
            vy = uy + DY[d]
            v = vy * w + vx
            vu = U(v)  # cells are never negative: unsigned indices skip numba's wraparound test
            nd = gu + COST[d]
            if nd < g[vu]:
                g[vu] = nd
                parent[vu] = u
                n = _push(heap, n, nd + heuristic * _octile(vx, vy, gx, gy), nd, v)
    return n, expanded, True


@numba.njit(cache=True)
def distance_field(mask, h, w, gx, gy):
    """Shortest 8-connected distance from every cell to (gx, gy) (moves are symmetric); inf if cut off."""
    g = np.full(h * w, np.inf)
    closed = np.zeros(h * w, dtype=np.bool_)
    heap = np.empty((h * w, 3))
    s = gy * w + gx
    g[s] = 0.0
    n, done = _distance_loop(mask, w, g, closed, heap, _push(heap, 0, 0.0, 0.0, s))
    while not done:
        heap = _grow(heap)
        n, done = _distance_loop(mask, w, g, closed, heap, n)
    return g.reshape(h, w)


@numba.njit(cache=True)
def _distance_loop(mask, w, g, closed, heap, n):
    """Dijkstra's main loop for distance_field; returns (n, done)."""
    room = heap.shape[0] - ROOM
    while n > 0:
        if n > room:
            return n, False
        u = int(heap[0, 2])
        gu = heap[0, 0]
        n = _pop(heap, n)
        if closed[u]:
            continue
        closed[u] = True
        ux = u % w
        uy = u // w
        moves = mask[u]
        for d in range(8):
            if not (moves >> d) & 1:
                continue
            v = (uy + DY[d]) * w + ux + DX[d]
            nd = gu + COST[d]
            if nd < g[v]:
                g[v] = nd
                n = _push(heap, n, nd, nd, v)
    return n, True


@numba.njit(cache=True)
def centres_collide(occ, x0, y0, x1, y1, closed) -> bool:
    """Whether the segment between the centres of cells (x0, y0) and (x1, y1) meets an occupied cell.

    The same answer as ``segment_collides`` on those centres (a test checks it) in integer arithmetic:
    with a = |dx|, b = |dy|, column i of the walk spans u in [i - 1/2, i + 1/2] around the start
    centre and the line is v = b u / a, so the rows it meets (closed squares, or open ones for the
    ``cut`` rule) follow from comparing multiples of 2a; no rounding, no snapping, no divisions by dx.
    Both end cells lie in the map, so every cell visited lies in their bounding box.

    The walk starts at (x0, y0), mirrored when x1 < x0 (the cells a segment meets are symmetric under
    the mirror): Theta* passes the new node first, next to which a blocked shortcut is usually blocked,
    so a failing test stops after a few cells instead of walking the whole segment.
    """
    sx = 1 if x1 >= x0 else -1
    a = (x1 - x0) * sx
    sy = 1 if y1 >= y0 else -1
    b = (y1 - y0) * sy
    if a == 0:
        for j in range(b + 1):
            if occ[U(y0 + sy * j), U(x0)]:  # unsigned: cells are in the map, no wraparound test needed
                return True
        return False
    # Column i's row range is a floor or ceiling of N / 2a where N grows by 2b per column: both are kept as a
    # quotient and remainder stepped like a DDA (no division inside the loop); the end columns are fixed:
    # rows from 0 in the first column, up to b in the last, under either rule.
    two_a = 2 * a
    step_q, step_r = divmod(2 * b, two_a)
    lo_q, lo_r = divmod(b - a, two_a)  # N = b (2i - 1) - a for the lower edge of column i >= 1
    hi_q, hi_r = divmod(b + a, two_a)  # N = b (2i + 1) + a for the upper edge of column i < a
    for i in range(a + 1):
        if i == 0:
            j_lo = 0
        else:
            if closed:  # rows j with a(2j + 1) >= b lo2: j >= ceil(N / 2a)
                j_lo = lo_q + (1 if lo_r > 0 else 0)
            else:  # the interior must be entered: j > floor(N / 2a)
                j_lo = lo_q + 1
            lo_q += step_q
            lo_r += step_r
            if lo_r >= two_a:
                lo_r -= two_a
                lo_q += 1
        if i == a:
            j_hi = b
        else:
            if closed:  # a(2j - 1) <= b hi2: j <= floor(N / 2a)
                j_hi = hi_q
            else:  # j < ceil(N / 2a)
                j_hi = hi_q + (1 if hi_r > 0 else 0) - 1
            hi_q += step_q
            hi_r += step_r
            if hi_r >= two_a:
                hi_r -= two_a
                hi_q += 1
        x = U(x0 + sx * i)
        for j in range(j_lo, j_hi + 1):
            if occ[U(y0 + sy * j), x]:
                return True
    return False


@numba.njit(cache=True)
def _box_distance(px, py, qx, qy, bx, by) -> float:
    """Exact distance from segment p-q to the unit square [bx, bx+1] x [by, by+1] (0 when they meet)."""
    t0, t1 = 0.0, 1.0
    hit = True
    for axis in range(2):
        d = qx - px if axis == 0 else qy - py
        a = px if axis == 0 else py
        low = bx if axis == 0 else by
        if d == 0.0:
            if a < low or a > low + 1.0:
                hit = False
            continue
        ta = (low - a) / d
        tb = (low + 1.0 - a) / d
        if ta > tb:
            ta, tb = tb, ta
        t0 = max(t0, ta)
        t1 = min(t1, tb)
    if hit and t0 <= t1:
        return 0.0
    best = np.inf
    for k in range(2):  # segment ends to the square
        x = px if k == 0 else qx
        y = py if k == 0 else qy
        ex = max(bx - x, 0.0, x - bx - 1.0)
        ey = max(by - y, 0.0, y - by - 1.0)
        best = min(best, math.hypot(ex, ey))
    dx = qx - px
    dy = qy - py
    n = dx * dx + dy * dy
    for cx in range(2):  # square corners to the segment
        for cy in range(2):
            x = bx + cx
            y = by + cy
            t = 0.0 if n == 0.0 else min(1.0, max(0.0, ((x - px) * dx + (y - py) * dy) / n))
            best = min(best, math.hypot(x - px - t * dx, y - py - t * dy))
    return best


@numba.njit(cache=True)
def disc_sight(occ, x0, y0, x1, y1, r) -> bool:
    """Whether the segment between the centres of cells (x0, y0) and (x1, y1) keeps clearance ``r`` from every
    occupied square and the map edge: each column the widened segment crosses, only the rows it can reach."""
    h, w = occ.shape
    ax, ay, bx, by = x0 + 0.5, y0 + 0.5, x1 + 0.5, y1 + 0.5
    for cx in range(int(math.floor(min(ax, bx) - r)), int(math.floor(max(ax, bx) + r)) + 1):
        if ax == bx:
            ylo, yhi = min(ay, by), max(ay, by)
        else:
            ta = min(1.0, max(0.0, (cx - r - ax) / (bx - ax)))
            tb = min(1.0, max(0.0, (cx + 1.0 + r - ax) / (bx - ax)))
            ya, yb = ay + ta * (by - ay), ay + tb * (by - ay)
            ylo, yhi = min(ya, yb), max(ya, yb)
        for cy in range(int(math.floor(ylo - r)), int(math.floor(yhi + r)) + 1):
            if cx < 0 or cy < 0 or cx >= w or cy >= h or occ[cy, cx]:
                if _box_distance(ax, ay, bx, by, float(cx), float(cy)) < r:
                    return False
    return True


NO_STATS = np.zeros(0, dtype=np.int64)
# Theta*'s counters (benchmarks/thetastar_buckets.py): with a ``stats`` array of ST_N + 4 * capacity entries the
# kernel counts and logs every line-of-sight test as (x0, y0, x1, y1) after the counters, to be timed apart.
(ST_EXPANDED, ST_REEXPANDED, ST_PUSHES, ST_STALE, ST_VIA, ST_SIGHT, ST_BLOCKED, ST_N) = range(8)


@numba.njit(cache=True)
def thetastar(occ, cut, mask, sx, sy, gx, gy, g, parent, heap, r=0.0, stats=NO_STATS):
    """Theta* with re-opening: any-angle parents through line of sight, never longer than the octile optimum.

    ``r`` > 0 plans for a disc robot of that radius: ``mask`` is then the inflated map's move mask and a shortcut
    needs ``disc_sight`` (clearance r along the segment) instead of the point's line of sight between centres.

    Nodes are re-opened when their g improves and the search stops only when the smallest f on the
    open list reaches g(goal); with the admissible Euclidean heuristic this makes the result no longer
    than any 8-connected path (each grid move is still relaxed), which plain Theta* does not promise.
    """
    w = occ.shape[1]
    g[:] = np.inf
    s = sy * w + sx
    goal = gy * w + gx
    g[s] = 0.0
    parent[s] = s
    n = _push(heap, 0, math.hypot(gx - sx, gy - sy), 0.0, s)
    stats[:ST_N] = 0
    seen = np.zeros(g.shape[0] if stats.shape[0] > 0 else 0, dtype=np.bool_)  # counting only: expanded before
    n, expanded, done = _thetastar_loop(occ, cut, mask, w, goal, gx, gy, g, parent, heap, r, n, 0, stats, seen)
    while not done:
        heap = _grow(heap)
        n, expanded, done = _thetastar_loop(occ, cut, mask, w, goal, gx, gy, g, parent, heap, r, n, expanded, stats,
                                            seen)
    return g[goal], expanded, heap


@numba.njit(cache=True)
def _thetastar_loop(occ, cut, mask, w, goal, gx, gy, g, parent, heap, r, n, expanded, stats, seen):
    """Theta*'s main loop from an open list of n entries; returns (n, expanded, done)."""
    closed_rule = not cut
    counting = stats.shape[0] > 0
    room = heap.shape[0] - ROOM
    while n > 0:
        if n > room:
            return n, expanded, False
        f_min = heap[0, 0]
        u = int(heap[0, 2])
        gu = heap[0, 1]
        n = _pop(heap, n)
        if gu > g[U(u)]:
            if counting:
                stats[ST_STALE] += 1
            continue
        if f_min >= g[goal] - 1e-12:
            break
        expanded += 1
        if counting:
            stats[ST_EXPANDED] += 1
            stats[ST_REEXPANDED] += seen[u]  # re-opened: its g improved after it was expanded
            seen[u] = True
        ux = u % w
        uy = u // w
        p = parent[U(u)]
        px = p % w
        py = p // w
        moves = mask[U(u)]
        gp = g[U(p)]
        for d in range(8):
            if not (moves >> d) & 1:
                continue
            vx = ux + DX[d]
            vy = uy + DY[d]
            v = vy * w + vx
            vu = U(v)  # never negative: unsigned indices skip numba's wraparound test
            gv = g[vu]
            cand = gu + COST[d]
            par = u
            # The shortcut via u's parent p is worth a square root and a line-of-sight test only if it could
            # improve v: the distance is at least the larger coordinate difference, so a bound settles most.
            if p != u and gp + max(abs(vx - px), abs(vy - py)) < min(cand, gv - 1e-12):
                via = gp + math.hypot(vx - px, vy - py)
                if counting:
                    stats[ST_VIA] += 1
                # Line of sight only matters when the shortcut would improve v: skipping it otherwise
                # changes nothing (cand >= via >= g[v] either way) and saves most of the checks.
                if via < cand and via < gv - 1e-12:
                    if counting:
                        _log_sight(stats, px, py, vx, vy)
                    if (disc_sight(occ, px, py, vx, vy, r) if r > 0.0
                            else not centres_collide(occ, vx, vy, px, py, closed_rule)):
                        cand = via
                        par = p
                    elif counting:
                        stats[ST_BLOCKED] += 1
            if cand < gv - 1e-12:
                if counting:
                    stats[ST_PUSHES] += 1
                g[vu] = cand
                parent[vu] = par
                n = _push(heap, n, cand + math.hypot(gx - vx, gy - vy), cand, v)
    return n, expanded, True


@numba.njit(cache=True, inline="always")
def _log_sight(stats, x0, y0, x1, y1):
    """Count a line-of-sight test and log its end cells while the stats array has room."""
    k = ST_N + 4 * stats[ST_SIGHT]
    stats[ST_SIGHT] += 1
    if k + 4 <= stats.shape[0]:
        stats[k], stats[k + 1], stats[k + 2], stats[k + 3] = x0, y0, x1, y1


@numba.njit(cache=True)
def trace(parent, w, sx, sy, gx, gy):
    """Cells [K, 2] from start to goal following parent pointers; call only when the goal was reached."""
    s = sy * w + sx
    v = gy * w + gx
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


class Workspace:
    """Search arrays for one map size, reused across queries: fresh arrays cost page faults per query."""

    _cache: dict[tuple[int, int], "Workspace"] = {}

    def __init__(self, h: int, w: int) -> None:
        n = h * w
        self.g = np.empty(n)
        self.parent = np.empty(n, dtype=np.int64)
        self.heap = np.empty((n, 3))

    @classmethod
    def for_shape(cls, h: int, w: int) -> "Workspace":
        ws = cls._cache.get((h, w))
        if ws is None:
            if len(cls._cache) > 8:
                cls._cache.clear()
            ws = cls._cache[(h, w)] = cls(h, w)
        return ws
