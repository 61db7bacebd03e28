"""One task for every planner, measured on Map-1/2/3 (no-cut, corner to corner).

Prints, per map: Theta*'s length and min clearance as a point and as the head to head's disc (radius 0.1);
hybrid A*'s time against a 1 s budget (and what ended it); NMS-EACO's best length after Table 1's 50
generations and after a 0.4 s anytime budget (iterations = 0) with the generations that fitted; and the cost
of inflating each map once for the disc (GridMap.inflated, cached per map, outside every run's clock).
"""
from __future__ import annotations

import math
import pathlib
import time

import numpy as np

from planbench import GridMap, Problem, read_map, registry
from planbench.metrics import min_clearance

ROOT = pathlib.Path(__file__).resolve().parents[1]
MAPS = (("Map-1", "map1.txt", 29), ("Map-2", "map2.txt", 39), ("Map-3", "map3.txt", 49))
R = 0.1


def main() -> None:
    reg = registry()
    theta = reg.planner("thetastar")()
    hybrid = reg.planner("hybrid-astar")()
    capped = reg.planner("nms-eaco").configure({"max_turn": "right-angle"})
    anytime = reg.planner("nms-eaco").configure({"max_turn": "right-angle", "iterations": 0})
    for name, file, g in MAPS:
        grid = read_map(ROOT / "maps" / file, reg.formats, "no-cut")
        point = Problem(grid, (0, 0), (g, g))
        disc = Problem(grid, (0, 0), (g, g), math.atan2(g, g), robot_radius=R)
        fresh = GridMap(grid.occupied.copy(), diagonal="no-cut")
        t0 = time.perf_counter()
        fresh.inflated(R).move_mask
        inflate_ms = 1e3 * (time.perf_counter() - t0)
        a, b = theta.plan(point).path, theta.plan(disc).path
        print(f"{name}: Theta* point {a.length:.3f} (clearance {min_clearance(a, point):.3f}), "
              f"disc r={R} {b.length:.3f} (clearance {min_clearance(b, disc):.3f}); inflating the map {inflate_ms:.1f} ms")
        hybrid.plan(disc, budget=1.0)
        t0 = time.perf_counter()
        h = hybrid.plan(disc, budget=1.0)
        print(f"{name}: hybrid A* {h.status} in {time.perf_counter() - t0:.3f} s of a 1 s budget "
              f"(stopped_by {h.info['stopped_by']})")
        c = capped.plan(disc, seed=0)
        lengths, gens = [], []
        for seed in range(5):
            o = anytime.plan(disc, seed=seed, budget=0.4)
            lengths.append(o.history[-1])
            gens.append(o.iterations)
        print(f"{name}: NMS-EACO 50 generations {c.history[-1]:.3f} in {c.time_s:.3f} s; anytime 0.4 s: median "
              f"{np.median(lengths):.3f} over 5 seeds, {int(np.median(gens))} generations")


if __name__ == "__main__":
    main()
