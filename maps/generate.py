"""Generates the project's own paper-like maps (Map-1/2/3 and the ablation map) and their optima.

Each map mixes clustered rectangular obstacles (the blocks of the paper's figures) with scattered
single cells, keeps the corners free, and is planned corner to corner. With the fixed seeds below the
corner-cutting optima come out near the paper's scale (its Map-1/2/3 best lengths are 43.94, 58.66
and 73.39). Run from the repository root: ``python maps/generate.py`` rewrites the .txt files and
maps/optima.json (the exact A* optima under both corner rules).
"""
from __future__ import annotations

import json
import math
import pathlib

import numpy as np

HERE = pathlib.Path(__file__).resolve().parent

# name: (size, target obstacle ratio, fraction of obstacles in clusters, seed)
MAPS = {
    "map1": (30, 0.26, 0.7, 101),
    "map2": (40, 0.24, 0.65, 202),
    "map3": (50, 0.27, 0.75, 303),
    "ablation": (40, 0.22, 0.5, 404),
    # Training maps for `make tune` (reports/tune.toml): the same family as Map-1/2/3, other seeds, never tested on.
    "train1": (30, 0.26, 0.7, 1101),
    "train2": (40, 0.24, 0.65, 2202),
    "train3": (50, 0.27, 0.75, 3303),
}


def make(size: int, ratio: float, clustered: float, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    occ = np.zeros((size, size), dtype=bool)
    keep_free = np.zeros_like(occ)
    keep_free[:3, :3] = True
    keep_free[-3:, -3:] = True
    target = int(round(ratio * size * size))
    while occ.sum() < clustered * target:
        h, w = rng.integers(2, 6), rng.integers(2, 6)
        y, x = rng.integers(0, size - h + 1), rng.integers(0, size - w + 1)
        block = np.zeros_like(occ)
        block[y : y + h, x : x + w] = True
        if not (block & keep_free).any():
            occ |= block
    while occ.sum() < target:
        y, x = rng.integers(0, size, 2)
        if not keep_free[y, x]:
            occ[y, x] = True
    return occ


def write(name: str, occ: np.ndarray) -> pathlib.Path:
    f = HERE / f"{name}.txt"
    f.write_text("\n".join("".join("1" if v else "0" for v in row) for row in occ) + "\n")
    return f


SCENARIO_MAP = "map3"  # maps/movingai/map3.map + map3.scen: a Moving AI scenario of our own, for example specs
SCENARIO_LINES = 12
SCENARIO_SEED = 505


def write_scenario() -> pathlib.Path:
    """Map-3 as a Moving AI .map plus a .scen of random problems (octile optima without corner cutting, bucket = optimum // 4)."""
    from planbench import GridMap, Problem
    from planbench.oracle import optimum
    from planbench_formats.movingai import MovingAIMap
    from planbench_formats.text import TextMatrixFormat

    grid = TextMatrixFormat().read(HERE / f"{SCENARIO_MAP}.txt").with_diagonal("no-cut")
    out = HERE / "movingai"
    out.mkdir(exist_ok=True)
    MovingAIMap().write(grid, out / f"{SCENARIO_MAP}.map")
    rng = np.random.default_rng(SCENARIO_SEED)
    free = np.argwhere(~grid.occupied)  # rows of (y, x)
    lines = ["version 1"]
    while len(lines) <= SCENARIO_LINES:
        (sy, sx), (gy, gx) = free[rng.integers(len(free), size=2)]
        best = optimum(Problem(grid, (int(sx), int(sy)), (int(gx), int(gy))))
        if not math.isfinite(best) or best < 8:
            continue
        lines.append("\t".join(map(str, (int(best // 4), f"{SCENARIO_MAP}.map", grid.width, grid.height, sx, sy, gx, gy,
                                          f"{best:.8f}"))))
    f = out / f"{SCENARIO_MAP}.scen"
    f.write_text("\n".join(lines) + "\n")
    return f


def main() -> None:
    from planbench import GridMap, Problem
    from planbench.oracle import optimum

    table = {}
    for name, (size, ratio, clustered, seed) in MAPS.items():
        occ = make(size, ratio, clustered, seed)
        write(name, occ)
        entry = {"size": size, "obstacle_ratio": round(float(occ.mean()), 4), "start": [0, 0], "goal": [size - 1, size - 1]}
        for rule in ("cut", "no-cut"):
            best = optimum(Problem(GridMap(occ, diagonal=rule), (0, 0), (size - 1, size - 1)))
            if not math.isfinite(best):
                raise SystemExit(f"{name}: goal unreachable under {rule}; change the seed")
            entry[f"optimum_{rule}"] = round(best, 6)
        table[name] = entry
        print(name, entry)
    (HERE / "optima.json").write_text(json.dumps(table, indent=2) + "\n")
    print(write_scenario())


if __name__ == "__main__":
    main()
