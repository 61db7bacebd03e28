"""Kinematic figures for the closing note: rs-shortcut drivable shares, OMPL R2 vs Theta*, OMPL RS radius and turns.

Map-1/2/3, no corner cutting, corner to corner, r = 1.5. Prints, per map: the share of NMS-EACO seeds (10)
whose rs-shortcut path (Reeds-Shepp and Dubins) is valid and drivable, with mean length and smoother ms;
A* and Theta* + rs-shortcut; OMPL RRT* in R2 at 5000 iterations (8 seeds) beside Theta*; OMPL RRT* on
Reeds-Shepp at 3000 iterations (4 seeds): min turn radius and turns.
"""
from __future__ import annotations

import statistics
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path as FsPath

import numpy as np

from planbench import Problem, check_path, read_map, registry
from planbench import metrics as M
from planbench.errors import PluginError

MAPS = FsPath(__file__).resolve().parent.parent / "maps"
R = 1.5


def shortcut_share(reg, prob, planner, seeds, space):
    sm = reg.smoother("rs-shortcut").configure({"turning_radius": R, "space": space})
    good, lengths, ms = 0, [], []
    for s in seeds:
        path = planner.plan(prob, seed=s).path
        t = time.perf_counter()
        try:
            sp = sm.smooth(path, prob)
        except PluginError:
            ms.append((time.perf_counter() - t) * 1e3)
            continue
        ms.append((time.perf_counter() - t) * 1e3)
        if check_path(sp, prob) and M.drivable(M.min_turn_radius(sp), R):
            good += 1
            lengths.append(sp.length)
    return good, (statistics.mean(lengths) if lengths else float("nan")), statistics.median(ms)


def main() -> None:
    reg = registry()
    nms = reg.planner("nms-eaco").configure({"max_turn": "right-angle"})
    reg.smoother("rs-shortcut")().smooth(reg.planner("astar")().plan(Problem(read_map(MAPS / "map1.txt", reg.formats, "no-cut"), (0, 0), (29, 29))).path,
                                         Problem(read_map(MAPS / "map1.txt", reg.formats, "no-cut"), (0, 0), (29, 29)))  # compile
    for name in ("map1", "map2", "map3"):
        grid = read_map(MAPS / f"{name}.txt", reg.formats, "no-cut")
        prob = Problem(grid, (0, 0), (grid.width - 1, grid.height - 1))
        for space in ("reeds-shepp", "dubins"):
            g, L, ms = shortcut_share(reg, prob, nms, range(10), space)
            print(f"{name} NMS-EACO + rs-shortcut ({space}): drivable and valid {g}/10, mean length {L:.2f}, median {ms:.1f} ms")
        for pl in ("astar", "thetastar"):
            g, L, ms = shortcut_share(reg, prob, reg.planner(pl)(), [0], "reeds-shepp")
            print(f"{name} {pl} + rs-shortcut: drivable {g}/1, length {L:.2f}, {ms:.1f} ms")
        theta = reg.planner("thetastar")().plan(prob).path.length
        r2 = reg.planner("ompl-rrtstar").configure({"space": "r2", "max_iterations": 5000, "time_limit": 60})
        rs = reg.planner("ompl-rrtstar").configure({"turning_radius": R, "max_iterations": 3000, "time_limit": 60})
        with ThreadPoolExecutor(2) as pool:
            a = list(pool.map(lambda s: r2.plan(prob, seed=s), range(8)))
            b = list(pool.map(lambda s: rs.plan(prob, seed=s), range(4)))
        la = [x.path.length for x in a if x.solved and check_path(x.path, prob)]
        print(f"{name} RRT* R2 5000 it: {len(la)}/8 valid, mean {np.mean(la):.2f} vs Theta* {theta:.2f} "
              f"({100 * (np.mean(la) - theta) / theta:+.1f} %)")
        ok = [x for x in b if x.solved and check_path(x.path, prob)]
        print(f"{name} RRT* RS 3000 it: {len(ok)}/4 valid, min turn radius {min(M.min_turn_radius(x.path) for x in ok):.4f}, "
              f"turns {[M.turns(x.path) for x in ok]}, lengths {[round(x.path.length, 2) for x in ok]}" if ok else f"{name} RRT* RS: none")


if __name__ == "__main__":
    main()
