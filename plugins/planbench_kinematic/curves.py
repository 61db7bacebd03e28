"""Reeds-Shepp and Dubins curves, compiled: candidate words, sampling, and disc-robot collision checks.

Written from the formulas of Reeds & Shepp (1990, the 48 words in 9 families reduced by time-flip,
reflection and backwards symmetry) and Shkel & Lumelsky (2001, the six Dubins words). Every candidate
is propagated from the start and kept only when it lands on the goal (1e-6), so a wrong case can only
cost optimality, never a wrong curve; tests compare the shortest length with OMPL's state spaces.

A word is up to 5 segments: kind +1 = left arc (heading grows), -1 = right arc, 0 = straight, with a
signed length in units of the turning radius (negative = reversing). Headings are atan2(dy, dx) in
map coordinates, as everywhere in planbench.
"""
from __future__ import annotations

import math

import numba as nb
import numpy as np

PI = math.pi
TWO_PI = 2.0 * math.pi
ZERO = 1e-9
END_TOL = 1e-6
MAX_WORDS = 80
MAX_SEG = 5
L_, S_, R_ = 1, 0, -1


@nb.njit(cache=True, inline="always")
def wrap(a: float) -> float:
    """Angle in [-pi, pi)."""
    v = (a + PI) % TWO_PI - PI
    return v


@nb.njit(cache=True, inline="always")
def _m2pi(a: float) -> float:
    """Angle in [0, 2 pi)."""
    return a % TWO_PI


@nb.njit(cache=True)
def step_pose(x: float, y: float, th: float, kind: int, s: float, r: float):
    """Pose after driving signed arc length ``s`` (in radii) on a segment of ``kind`` with radius ``r``."""
    if kind == 0:
        return x + r * s * math.cos(th), y + r * s * math.sin(th), th
    if kind > 0:
        return x + r * (math.sin(th + s) - math.sin(th)), y + r * (math.cos(th) - math.cos(th + s)), th + s
    return x + r * (math.sin(th) - math.sin(th - s)), y + r * (math.cos(th - s) - math.cos(th)), th - s


@nb.njit(cache=True)
def _push(kinds, lens, nseg, count, x, y, phi, k0, k1, k2, k3, k4, l0, l1, l2, l3, l4, n) -> int:
    """Append a candidate word when it really ends at (x, y, phi) from the origin (unit radius)."""
    if count >= kinds.shape[0]:
        return count
    ks = (k0, k1, k2, k3, k4)
    ls = (l0, l1, l2, l3, l4)
    px, py, pth = 0.0, 0.0, 0.0
    for i in range(n):
        px, py, pth = step_pose(px, py, pth, ks[i], ls[i], 1.0)
    if abs(px - x) > END_TOL or abs(py - y) > END_TOL or abs(wrap(pth - phi)) > END_TOL:
        return count
    for i in range(MAX_SEG):
        kinds[count, i] = ks[i] if i < n else 0
        lens[count, i] = ls[i] if i < n else 0.0
    nseg[count] = n
    return count + 1


@nb.njit(cache=True)
def _polar(x: float, y: float):
    return math.sqrt(x * x + y * y), math.atan2(y, x)


@nb.njit(cache=True)
def _tau_omega(u, v, xi, eta, phi):
    delta = wrap(u - v)
    a = math.sin(u) - math.sin(delta)
    b = math.cos(u) - math.cos(delta) - 1.0
    t1 = math.atan2(eta * a - xi * b, xi * a + eta * b)
    t2 = 2.0 * (math.cos(delta) - math.cos(v) - math.cos(u)) + 3.0
    tau = wrap(t1 + PI) if t2 < 0 else wrap(t1)
    omega = wrap(tau - u + v - phi)
    return tau, omega


# Base formulas in the canonical frame; each returns (ok, lengths...).
@nb.njit(cache=True)
def _lsl(x, y, phi):
    u, t = _polar(x - math.sin(phi), y - 1.0 + math.cos(phi))
    if t >= -ZERO:
        v = wrap(phi - t)
        if v >= -ZERO:
            return True, t, u, v
    return False, 0.0, 0.0, 0.0


@nb.njit(cache=True)
def _lsr(x, y, phi):
    u1, t1 = _polar(x + math.sin(phi), y - 1.0 - math.cos(phi))
    u1 = u1 * u1
    if u1 >= 4.0:
        u = math.sqrt(u1 - 4.0)
        theta = math.atan2(2.0, u)
        t = wrap(t1 + theta)
        v = wrap(t - phi)
        if t >= -ZERO and v >= -ZERO:
            return True, t, u, v
    return False, 0.0, 0.0, 0.0


@nb.njit(cache=True)
def _lrl(x, y, phi):
    xi = x - math.sin(phi)
    eta = y - 1.0 + math.cos(phi)
    u1, theta = _polar(xi, eta)
    if u1 <= 4.0:
        u = -2.0 * math.asin(0.25 * u1)
        t = wrap(theta + 0.5 * u + PI)
        v = wrap(phi - t + u)
        if t >= -ZERO and u <= ZERO:
            return True, t, u, v
    return False, 0.0, 0.0, 0.0


@nb.njit(cache=True)
def _lrlr_a(x, y, phi):  # L+ R+ L- R-
    xi = x + math.sin(phi)
    eta = y - 1.0 - math.cos(phi)
    rho = 0.25 * (2.0 + math.sqrt(xi * xi + eta * eta))
    if rho <= 1.0:
        u = math.acos(rho)
        t, v = _tau_omega(u, -u, xi, eta, phi)
        if t >= -ZERO and v <= ZERO:
            return True, t, u, v
    return False, 0.0, 0.0, 0.0


@nb.njit(cache=True)
def _lrlr_b(x, y, phi):  # L+ R- L- R+
    xi = x + math.sin(phi)
    eta = y - 1.0 - math.cos(phi)
    rho = (20.0 - xi * xi - eta * eta) / 16.0
    if 0.0 <= rho <= 1.0:
        u = -math.acos(rho)
        if u >= -0.5 * PI:
            t, v = _tau_omega(u, u, xi, eta, phi)
            if t >= -ZERO and v >= -ZERO:
                return True, t, u, v
    return False, 0.0, 0.0, 0.0


@nb.njit(cache=True)
def _lrsl(x, y, phi):
    xi = x - math.sin(phi)
    eta = y - 1.0 + math.cos(phi)
    rho, theta = _polar(xi, eta)
    if rho >= 2.0:
        r = math.sqrt(rho * rho - 4.0)
        u = 2.0 - r
        t = wrap(theta + math.atan2(r, -2.0))
        v = wrap(phi - 0.5 * PI - t)
        if t >= -ZERO and u <= ZERO and v <= ZERO:
            return True, t, u, v
    return False, 0.0, 0.0, 0.0


@nb.njit(cache=True)
def _lrsr(x, y, phi):
    xi = x + math.sin(phi)
    eta = y - 1.0 - math.cos(phi)
    rho, theta = _polar(-eta, xi)
    if rho >= 2.0:
        t = theta
        u = 2.0 - rho
        v = wrap(t + 0.5 * PI - phi)
        if t >= -ZERO and u <= ZERO and v <= ZERO:
            return True, t, u, v
    return False, 0.0, 0.0, 0.0


@nb.njit(cache=True)
def _lrslr(x, y, phi):
    xi = x + math.sin(phi)
    eta = y - 1.0 - math.cos(phi)
    rho, theta = _polar(xi, eta)
    if rho >= 2.0:
        u = 4.0 - math.sqrt(rho * rho - 4.0)
        if u <= ZERO:
            t = wrap(math.atan2((4.0 - u) * xi - 2.0 * eta, -2.0 * xi + (u - 4.0) * eta))
            v = wrap(t - phi)
            if t >= -ZERO and v >= -ZERO:
                return True, t, u, v
    return False, 0.0, 0.0, 0.0


@nb.njit(cache=True)
def _rs_words(x, y, phi, kinds, lens, nseg) -> int:
    """All Reeds-Shepp candidates from the origin to (x, y, phi), unit radius; returns how many."""
    c = 0
    h = 0.5 * PI
    for sym in range(4):
        # sym 0: as is; 1: time-flip (x -> -x, phi -> -phi, lengths negated); 2: reflect (y -> -y, phi -> -phi,
        # left <-> right); 3: both.
        sx = -1.0 if sym & 1 else 1.0
        sy = -1.0 if sym & 2 else 1.0
        f = sx  # lengths scale
        m = 1 if sym < 2 else -1  # kind scale (reflection swaps left and right)
        X, Y, P = sx * x, sy * y, sx * sy * phi
        ok, t, u, v = _lsl(X, Y, P)
        if ok:
            c = _push(kinds, lens, nseg, c, x, y, phi, m * L_, S_, m * L_, 0, 0, f * t, f * u, f * v, 0.0, 0.0, 3)
        ok, t, u, v = _lsr(X, Y, P)
        if ok:
            c = _push(kinds, lens, nseg, c, x, y, phi, m * L_, S_, m * R_, 0, 0, f * t, f * u, f * v, 0.0, 0.0, 3)
        ok, t, u, v = _lrl(X, Y, P)
        if ok:
            c = _push(kinds, lens, nseg, c, x, y, phi, m * L_, m * R_, m * L_, 0, 0, f * t, f * u, f * v, 0.0, 0.0, 3)
        ok, t, u, v = _lrlr_a(X, Y, P)
        if ok:
            c = _push(kinds, lens, nseg, c, x, y, phi, m * L_, m * R_, m * L_, m * R_, 0, f * t, f * u, -f * u, f * v, 0.0, 4)
        ok, t, u, v = _lrlr_b(X, Y, P)
        if ok:
            c = _push(kinds, lens, nseg, c, x, y, phi, m * L_, m * R_, m * L_, m * R_, 0, f * t, f * u, f * u, f * v, 0.0, 4)
        ok, t, u, v = _lrsl(X, Y, P)
        if ok:
            c = _push(kinds, lens, nseg, c, x, y, phi, m * L_, m * R_, S_, m * L_, 0, f * t, -f * h, f * u, f * v, 0.0, 4)
        ok, t, u, v = _lrsr(X, Y, P)
        if ok:
            c = _push(kinds, lens, nseg, c, x, y, phi, m * L_, m * R_, S_, m * R_, 0, f * t, -f * h, f * u, f * v, 0.0, 4)
        ok, t, u, v = _lrslr(X, Y, P)
        if ok:
            c = _push(kinds, lens, nseg, c, x, y, phi, m * L_, m * R_, S_, m * L_, m * R_, f * t, -f * h, f * u, -f * h, f * v, 5)
        # Backwards: the same families read from the goal, segments in reverse order.
        xb = x * math.cos(phi) + y * math.sin(phi)
        yb = x * math.sin(phi) - y * math.cos(phi)
        X, Y = sx * xb, sy * yb
        ok, t, u, v = _lrl(X, Y, P)
        if ok:
            c = _push(kinds, lens, nseg, c, x, y, phi, m * L_, m * R_, m * L_, 0, 0, f * v, f * u, f * t, 0.0, 0.0, 3)
        ok, t, u, v = _lrsl(X, Y, P)
        if ok:
            c = _push(kinds, lens, nseg, c, x, y, phi, m * L_, S_, m * R_, m * L_, 0, f * v, f * u, -f * h, f * t, 0.0, 4)
        ok, t, u, v = _lrsr(X, Y, P)
        if ok:
            c = _push(kinds, lens, nseg, c, x, y, phi, m * R_, S_, m * R_, m * L_, 0, f * v, f * u, -f * h, f * t, 0.0, 4)
    return c


@nb.njit(cache=True)
def _dubins_words(x, y, phi, kinds, lens, nseg) -> int:
    """The six forward-only Dubins words from the origin to (x, y, phi), unit radius."""
    d, theta = _polar(x, y)
    a = _m2pi(-theta)
    b = _m2pi(phi - theta)
    sa, sb, ca, cb = math.sin(a), math.sin(b), math.cos(a), math.cos(b)
    cab = math.cos(a - b)
    c = 0
    p2 = 2.0 + d * d - 2.0 * cab + 2.0 * d * (sa - sb)  # LSL
    if p2 >= 0.0:
        tmp = math.atan2(cb - ca, d + sa - sb)
        c = _push(kinds, lens, nseg, c, x, y, phi, L_, S_, L_, 0, 0, _m2pi(tmp - a), math.sqrt(p2), _m2pi(b - tmp), 0.0, 0.0, 3)
    p2 = 2.0 + d * d - 2.0 * cab + 2.0 * d * (sb - sa)  # RSR
    if p2 >= 0.0:
        tmp = math.atan2(ca - cb, d - sa + sb)
        c = _push(kinds, lens, nseg, c, x, y, phi, R_, S_, R_, 0, 0, _m2pi(a - tmp), math.sqrt(p2), _m2pi(tmp - b), 0.0, 0.0, 3)
    p2 = -2.0 + d * d + 2.0 * cab + 2.0 * d * (sa + sb)  # LSR
    if p2 >= 0.0:
        p = math.sqrt(p2)
        tmp = math.atan2(-ca - cb, d + sa + sb) - math.atan2(-2.0, p)
        c = _push(kinds, lens, nseg, c, x, y, phi, L_, S_, R_, 0, 0, _m2pi(tmp - a), p, _m2pi(tmp - b), 0.0, 0.0, 3)
    p2 = -2.0 + d * d + 2.0 * cab - 2.0 * d * (sa + sb)  # RSL
    if p2 >= 0.0:
        p = math.sqrt(p2)
        tmp = math.atan2(ca + cb, d - sa - sb) - math.atan2(2.0, p)
        c = _push(kinds, lens, nseg, c, x, y, phi, R_, S_, L_, 0, 0, _m2pi(a - tmp), p, _m2pi(b - tmp), 0.0, 0.0, 3)
    tmp = (6.0 - d * d + 2.0 * cab + 2.0 * d * (sa - sb)) / 8.0  # RLR
    if abs(tmp) <= 1.0:
        p = _m2pi(TWO_PI - math.acos(tmp))
        t = _m2pi(a - math.atan2(ca - cb, d - sa + sb) + 0.5 * p)
        c = _push(kinds, lens, nseg, c, x, y, phi, R_, L_, R_, 0, 0, t, p, _m2pi(a - b - t + p), 0.0, 0.0, 3)
    tmp = (6.0 - d * d + 2.0 * cab + 2.0 * d * (sb - sa)) / 8.0  # LRL
    if abs(tmp) <= 1.0:
        p = _m2pi(TWO_PI - math.acos(tmp))
        t = _m2pi(-a - math.atan2(ca - cb, d + sa - sb) + 0.5 * p)
        c = _push(kinds, lens, nseg, c, x, y, phi, L_, R_, L_, 0, 0, t, p, _m2pi(b - a - t + p), 0.0, 0.0, 3)
    return c


@nb.njit(cache=True)
def words(x0, y0, th0, x1, y1, th1, r, reverse, kinds, lens, nseg, total) -> int:
    """Candidate curves from pose 0 to pose 1 at radius ``r`` (Reeds-Shepp when ``reverse``, else Dubins),
    sorted by length (``total``, in cells); returns how many."""
    dx = (x1 - x0) / r
    dy = (y1 - y0) / r
    c0, s0 = math.cos(th0), math.sin(th0)
    x = dx * c0 + dy * s0
    y = -dx * s0 + dy * c0
    phi = wrap(th1 - th0)
    n = _rs_words(x, y, phi, kinds, lens, nseg) if reverse else _dubins_words(x, y, phi, kinds, lens, nseg)
    for i in range(n):
        s = 0.0
        for j in range(nseg[i]):
            s += abs(lens[i, j])
        total[i] = s * r
    # insertion sort by length (n is small)
    for i in range(1, n):
        j = i
        while j > 0 and total[j] < total[j - 1]:
            total[j], total[j - 1] = total[j - 1], total[j]
            nseg[j], nseg[j - 1] = nseg[j - 1], nseg[j]
            for k in range(MAX_SEG):
                kinds[j, k], kinds[j - 1, k] = kinds[j - 1, k], kinds[j, k]
                lens[j, k], lens[j - 1, k] = lens[j - 1, k], lens[j, k]
            j -= 1
    return n


@nb.njit(cache=True)
def shortest_length(x0, y0, th0, x1, y1, th1, r, reverse, kinds, lens, nseg, total) -> float:
    """Length of the shortest curve, inf when none (never for Reeds-Shepp or Dubins)."""
    n = words(x0, y0, th0, x1, y1, th1, r, reverse, kinds, lens, nseg, total)
    return total[0] if n > 0 else np.inf


@nb.njit(cache=True)
def blocked(occ, w: int, h: int, cx: int, cy: int) -> bool:
    return cx < 0 or cy < 0 or cx >= w or cy >= h or occ[cy, cx]


@nb.njit(cache=True)
def disc_free(occ, rr: float, x: float, y: float) -> bool:
    """A disc of radius ``rr`` (0 < rr < 0.5) at (x, y) clears every obstacle square and the map edge."""
    h, w = occ.shape
    fcx = math.floor(x)
    fcy = math.floor(y)
    if fcx < 0 or fcy < 0 or fcx >= w or fcy >= h:
        return False
    cx, cy = int(fcx), int(fcy)
    if occ[cy, cx]:
        return False
    fx = x - cx
    fy = y - cy
    left, right, up, down = fx < rr, fx > 1.0 - rr, fy < rr, fy > 1.0 - rr
    if left and blocked(occ, w, h, cx - 1, cy):
        return False
    if right and blocked(occ, w, h, cx + 1, cy):
        return False
    if up and blocked(occ, w, h, cx, cy - 1):
        return False
    if down and blocked(occ, w, h, cx, cy + 1):
        return False
    r2 = rr * rr
    gx, gy = 1.0 - fx, 1.0 - fy
    if left and up and fx * fx + fy * fy < r2 and blocked(occ, w, h, cx - 1, cy - 1):
        return False
    if right and up and gx * gx + fy * fy < r2 and blocked(occ, w, h, cx + 1, cy - 1):
        return False
    if left and down and fx * fx + gy * gy < r2 and blocked(occ, w, h, cx - 1, cy + 1):
        return False
    if right and down and gx * gx + gy * gy < r2 and blocked(occ, w, h, cx + 1, cy + 1):
        return False
    return True


@nb.njit(cache=True)
def word_free(occ, rr, step, x, y, th, kinds, lens, n, r) -> bool:
    """Whether the disc clears every sample (no more than ``step`` apart) of one word from (x, y, th)."""
    for i in range(n):
        seg = abs(lens[i]) * r
        m = max(1, int(math.ceil(seg / step)))
        for k in range(1, m + 1):
            px, py, _ = step_pose(x, y, th, kinds[i], lens[i] * k / m, r)
            if not disc_free(occ, rr, px, py):
                return False
        x, y, th = step_pose(x, y, th, kinds[i], lens[i], r)
    return True


@nb.njit(cache=True)
def word_count(lens, n, r, step) -> int:
    m = 0
    for i in range(n):
        m += max(1, int(math.ceil(abs(lens[i]) * r / step)))
    return m


@nb.njit(cache=True)
def word_samples(x, y, th, kinds, lens, n, r, step, out, start) -> int:
    """Write the word's samples after (x, y, th) into out[start:] as (x, y, heading); returns the new end.
    Segment ends, cusps included, are samples."""
    j = start
    for i in range(n):
        seg = abs(lens[i]) * r
        m = max(1, int(math.ceil(seg / step)))
        for k in range(1, m + 1):
            px, py, pth = step_pose(x, y, th, kinds[i], lens[i] * k / m, r)
            out[j, 0] = px
            out[j, 1] = py
            out[j, 2] = pth
            j += 1
        x, y, th = step_pose(x, y, th, kinds[i], lens[i], r)
    return j


def workspace() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Scratch arrays for ``words``: kinds, lengths, segment counts, totals."""
    return (np.zeros((MAX_WORDS, MAX_SEG), np.int64), np.zeros((MAX_WORDS, MAX_SEG)), np.zeros(MAX_WORDS, np.int64),
            np.zeros(MAX_WORDS))


def curve(start, goal, r: float, reverse: bool = True, step: float = 0.05) -> tuple[np.ndarray, float]:
    """The shortest curve between two poses as (x, y, heading) samples (start included) and its length."""
    kinds, lens, nseg, total = workspace()
    n = words(*map(float, start), *map(float, goal), float(r), bool(reverse), kinds, lens, nseg, total)
    if n == 0:
        return np.asarray([start], dtype=float), math.inf
    out = np.zeros((word_count(lens[0], nseg[0], r, step) + 1, 3))
    out[0] = start
    word_samples(float(start[0]), float(start[1]), float(start[2]), kinds[0], lens[0], nseg[0], float(r), step, out, 1)
    return out, float(total[0])
