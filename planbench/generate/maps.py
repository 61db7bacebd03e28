"""Occupancy grids of three families (True = blocked): uniform random obstacles, perfect mazes, rooms with doors.

Each takes a numpy Generator, so the caller decides the seeding (see planbench.generate.family).
"""
from __future__ import annotations

import numpy as np


def random_map(rng: np.random.Generator, width: int, height: int, density: float) -> np.ndarray:
    """Each cell blocked independently with probability ``density`` (Moving AI's random-W-H-P maps)."""
    return rng.random((height, width)) < density


def _lattice(width: int, height: int, cell: int) -> tuple[int, int]:
    """How many cell x cell chambers with 1-cell walls between and around them fit the map."""
    return max((width - 1) // (cell + 1), 1), max((height - 1) // (cell + 1), 1)


def _carve(occ: np.ndarray, i: int, j: int, cell: int) -> None:
    x0, y0 = 1 + i * (cell + 1), 1 + j * (cell + 1)
    occ[y0:y0 + cell, x0:x0 + cell] = False


def _open_wall(occ: np.ndarray, a: tuple[int, int], b: tuple[int, int], cell: int, start: int, width: int) -> None:
    """Open ``width`` cells of the wall between chambers a and b, from offset ``start`` along it."""
    (i, j), (k, _) = a, b
    x0, y0 = 1 + i * (cell + 1), 1 + j * (cell + 1)
    if k != i:  # b is the east neighbour: the wall is the column after a
        occ[y0 + start:y0 + start + width, x0 + cell] = False
    else:  # b is the south neighbour: the wall is the row below a
        occ[y0 + cell, x0 + start:x0 + start + width] = False


def _spanning_tree(rng: np.random.Generator, nx: int, ny: int) -> list[tuple[tuple[int, int], tuple[int, int]]]:
    """A uniform-ish random spanning tree of the chamber lattice by depth-first backtracking, as (west/north, east/south)."""
    seen = np.zeros((ny, nx), dtype=bool)
    stack = [(int(rng.integers(nx)), int(rng.integers(ny)))]
    seen[stack[0][1], stack[0][0]] = True
    edges = []
    while stack:
        i, j = stack[-1]
        nbrs = [(i + di, j + dj) for di, dj in ((1, 0), (-1, 0), (0, 1), (0, -1))
                if 0 <= i + di < nx and 0 <= j + dj < ny and not seen[j + dj, i + di]]
        if not nbrs:
            stack.pop()
            continue
        n = nbrs[int(rng.integers(len(nbrs)))]
        seen[n[1], n[0]] = True
        edges.append((min((i, j), n), max((i, j), n)))
        stack.append(n)
    return edges


def maze_map(rng: np.random.Generator, width: int, height: int, corridor: int) -> np.ndarray:
    """A perfect maze (one way between any two chambers) with corridors ``corridor`` cells wide and 1-cell walls.

    Moving AI's mazes use walls as wide as the corridors; thin walls keep small maps maze-like. Columns or
    rows left over when the lattice does not fit the size exactly stay blocked."""
    occ = np.ones((height, width), dtype=bool)
    nx, ny = _lattice(width, height, corridor)
    for j in range(ny):
        for i in range(nx):
            _carve(occ, i, j, corridor)
    for a, b in _spanning_tree(rng, nx, ny):
        _open_wall(occ, a, b, corridor, 0, corridor)
    return occ


def rooms_map(rng: np.random.Generator, width: int, height: int, room: int, extra_doors: float = 0.5) -> np.ndarray:
    """Square-ish rooms of at least ``room`` cells with 1-cell walls, spread evenly over the whole map (no blocked band
    where the size does not divide: rooms there are a cell or two larger); every room is reachable (a spanning tree of
    doors) and each other wall has a door with probability ``extra_doors``. A door is max(1, room // 4) cells at a
    random offset."""
    occ = np.ones((height, width), dtype=bool)
    nx, ny = _lattice(width, height, room)
    xs = [round(i * (width - 1) / nx) for i in range(nx + 1)]  # wall columns, the map's edges included
    ys = [round(j * (height - 1) / ny) for j in range(ny + 1)]
    for j in range(ny):
        for i in range(nx):
            occ[ys[j] + 1:ys[j + 1], xs[i] + 1:xs[i + 1]] = False
    door = max(1, room // 4)
    tree = set(_spanning_tree(rng, nx, ny))
    walls = [((i, j), (i + 1, j)) for j in range(ny) for i in range(nx - 1)] + \
            [((i, j), (i, j + 1)) for j in range(ny - 1) for i in range(nx)]
    for a, b in walls:  # in a fixed order, so the draws do not depend on set iteration
        (i, j), (k, _) = a, b
        east = k != i
        span = (ys[j + 1] - ys[j] - 1) if east else (xs[i + 1] - xs[i] - 1)
        opened = (a, b) in tree or rng.random() < extra_doors
        offset = int(rng.integers(span - door + 1))
        if opened and east:
            occ[ys[j] + 1 + offset:ys[j] + 1 + offset + door, xs[i + 1]] = False
        elif opened:
            occ[ys[j + 1], xs[i] + 1 + offset:xs[i] + 1 + offset + door] = False
    return occ
