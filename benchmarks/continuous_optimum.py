"""Time per problem of the continuous optimum (planbench.visibility) on the project's maps and a 512x512 Moving AI map.

Prints, per map, problems, median and max seconds per problem (after one warm-up that compiles the kernels), and the
median ratio of the grid optimum to the continuous one. Run: .venv/bin/python benchmarks/continuous_optimum.py
"""
from __future__ import annotations

import math
import statistics
import sys
import time
from pathlib import Path as FsPath

import numpy as np

from planbench.core.gridmap import GridMap
from planbench.core.model import Problem
from planbench.formats import read_map
from planbench.oracle import optimum
from planbench.registry import registry
from planbench.visibility import solve

ROOT = FsPath(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared" / "maps" / "movingai"


def scen_problems(path: FsPath, limit: int, radius: float = 0.0) -> list[Problem]:
    """Problems of a .scen file, spread evenly over its lines (the longest buckets included)."""
    grid = read_map(path)
    fmt = next(f for f in registry().formats.values() if path.suffix in f.suffixes)
    lines = fmt.scenarios(path)
    pick = lines[:: max(1, len(lines) // limit)][:limit]
    return [Problem(grid, ln.start, ln.goal, robot_radius=radius) for ln in pick]


def crop_512(path: FsPath, count: int) -> list[Problem]:
    """A 512x512 crop of a 1024x1024 Moving AI map with random start/goal pairs in its largest free region."""
    from scipy.ndimage import label

    full = read_map(path)
    occ = full.occupied[:512, :512]
    grid = GridMap(occ, name=f"{full.name}[:512,:512]", diagonal=full.diagonal)
    lab, _ = label(~occ, structure=np.ones((3, 3)))
    big = np.bincount(lab.ravel())[1:].argmax() + 1
    ys, xs = np.nonzero(lab == big)
    rng = np.random.default_rng(0)
    out = []
    for _ in range(count):
        i, j = rng.choice(len(xs), 2, replace=False)
        out.append(Problem(grid, (int(xs[i]), int(ys[i])), (int(xs[j]), int(ys[j]))))
    return out


def maze(cells: int, seed: int = 0) -> np.ndarray:
    """A perfect maze of cells x cells rooms (1-cell corridors and walls, 2 * cells + 1 a side): the worst case, every
    corner of the map lies inside the ellipse that bounds the path."""
    rng = np.random.default_rng(seed)
    occ = np.ones((2 * cells + 1, 2 * cells + 1), dtype=bool)
    occ[1, 1] = False
    stack, seen = [(0, 0)], {(0, 0)}
    while stack:
        x, y = stack[-1]
        nxt = [(x + dx, y + dy) for dx, dy in ((1, 0), (-1, 0), (0, 1), (0, -1))
               if 0 <= x + dx < cells and 0 <= y + dy < cells and (x + dx, y + dy) not in seen]
        if not nxt:
            stack.pop()
            continue
        a, b = nxt[rng.integers(len(nxt))]
        occ[y + b + 1, x + a + 1] = occ[2 * b + 1, 2 * a + 1] = False
        seen.add((a, b))
        stack.append((a, b))
    return occ


def measure(name: str, problems: list[Problem]) -> None:
    secs, ratios = [], []
    for p in problems:
        up = optimum(p)
        t = time.perf_counter()
        r = solve(p, up)
        secs.append(time.perf_counter() - t)
        if math.isfinite(r.exact) and r.exact > 0:
            ratios.append(up / r.exact)
    print(f"{name}: {len(problems)} problems, median {statistics.median(secs):.3f} s, max {max(secs):.3f} s per problem, "
          f"grid/continuous median {statistics.median(ratios) if ratios else math.nan:.4f}")
    sys.stdout.flush()


def main() -> None:
    warm = Problem(read_map(ROOT / "maps" / "map1.txt"), (0, 0), (19, 19))
    solve(warm), solve(Problem(warm.map, (0, 0), (19, 19), robot_radius=0.6))
    for f in ("map1.txt", "map2.txt", "map3.txt"):
        for rule in ("cut", "no-cut"):
            grid = read_map(ROOT / "maps" / f, diagonal=rule)
            h, w = grid.occupied.shape
            measure(f"maps/{f} ({w}x{h}, {rule})", [Problem(grid, (0, 0), (w - 1, h - 1))])
    scen = ROOT / "maps" / "movingai" / "map3.scen"
    measure("maps/movingai/map3.scen (point)", scen_problems(scen, 12))
    measure("maps/movingai/map3.scen (disc r=0.3)", scen_problems(scen, 12, 0.3))
    boston = SHARED / "Boston_1_1024.map"
    if boston.exists():
        measure("Boston_1_1024 cropped to 512x512", crop_512(boston, 10))
        measure("Boston_1_1024.map.scen (1024x1024, point)", scen_problems(SHARED / "Boston_1_1024.map.scen", 10))
    for cells in (80, 255):
        occ = maze(cells)
        n = occ.shape[0]
        measure(f"maze {n}x{n}, corner to corner", [Problem(GridMap(occ, name=f"maze-{n}"), (1, 1), (n - 2, n - 2))])


if __name__ == "__main__":
    main()
