"""Exact Euclidean distance transform of a grid, compiled: each cell centre's distance to the nearest occupied one.

The same numbers as ``scipy.ndimage.distance_transform_edt(~occupied)`` (squared distances are whole numbers,
so both take the square root of the same integer) without loading scipy in every process that referees a path.
Felzenszwalb & Huttenlocher (2012): a 1-D pass down each column, then the lower envelope of parabolas per row.
"""
from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True)
def squared_distances(occupied):
    """int64 [H, W]: squared distance from each cell to the nearest occupied cell (the map has at least one)."""
    h, w = occupied.shape
    far = (h + w) * (h + w)  # beyond any distance inside the map
    col = np.full((h, w), far, dtype=np.int64)
    for x in range(w):  # along the column to the nearest occupied cell: downwards, then upwards
        d = -1
        for y in range(h):
            d = 0 if occupied[y, x] else (d + 1 if d >= 0 else -1)
            if d >= 0:
                col[y, x] = d * d
        d = -1
        for y in range(h - 1, -1, -1):
            d = 0 if occupied[y, x] else (d + 1 if d >= 0 else -1)
            if d >= 0 and d * d < col[y, x]:
                col[y, x] = d * d
    out = np.empty((h, w), dtype=np.int64)
    v = np.empty(w, dtype=np.int64)  # the parabolas of the lower envelope, and where each one starts
    z = np.empty(w + 1, dtype=np.float64)
    for y in range(h):
        f = col[y]
        k = 0
        v[0] = 0
        z[0] = -np.inf
        z[1] = np.inf
        for q in range(1, w):
            s = ((f[q] + q * q) - (f[v[k]] + v[k] * v[k])) / (2.0 * (q - v[k]))
            while s <= z[k]:
                k -= 1
                s = ((f[q] + q * q) - (f[v[k]] + v[k] * v[k])) / (2.0 * (q - v[k]))
            k += 1
            v[k] = q
            z[k] = s
            z[k + 1] = np.inf
        k = 0
        for x in range(w):
            while z[k + 1] < x:
                k += 1
            out[y, x] = (x - v[k]) * (x - v[k]) + f[v[k]]
    return out


def centre_distance(occupied: np.ndarray) -> np.ndarray:
    """float [H, W]: distance from each cell centre to the nearest occupied cell centre (inf when none is)."""
    occ = np.ascontiguousarray(occupied, dtype=np.bool_)
    if not occ.any():
        return np.full(occ.shape, np.inf)
    return np.sqrt(squared_distances(occ).astype(np.float64))
