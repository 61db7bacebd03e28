"""hybrid-astar time per plan on Map-1/2/3 (no corner cutting, r = 1.5, corner to corner), refereed.

Prints the first (compiling) plan's time, then the median and max milliseconds of REPEAT plans per map,
path length, min turn radius and turns. Target: <= 1 s per plan, well under.
"""
from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path as FsPath

from planbench import Problem, check_path, read_map, registry
from planbench import metrics as M
from planbench_kinematic import HybridAStar

MAPS = FsPath(__file__).resolve().parent.parent / "maps"
REPEAT = 5


def main() -> None:
    overrides = dict(a.split("=", 1) for a in sys.argv[1:])
    planner = HybridAStar.configure(overrides)
    t = time.perf_counter()
    planner.warm_up()
    print(f"warm-up (compile or load cache): {time.perf_counter() - t:.2f} s")
    for name in ("map1", "map2", "map3"):
        grid = read_map(MAPS / f"{name}.txt", registry().formats, "no-cut")
        prob = Problem(grid, (0, 0), (grid.width - 1, grid.height - 1))
        times = []
        for _ in range(REPEAT):
            res = planner.plan(prob)
            times.append(res.time_s * 1e3)
        v = check_path(res.path, prob)
        if res.path is None:
            print(f"{name}: {res.status} ({res.info.get('reason')}), median {statistics.median(times):.1f} ms")
            continue
        print(f"{name}: {res.status}, referee {'valid' if v else v.reason}, median {statistics.median(times):.1f} ms, "
              f"max {max(times):.1f} ms, expanded {res.info['expanded']}, length {res.path.length:.2f}, "
              f"min turn radius {M.min_turn_radius(res.path):.3f}, turns {M.turns(res.path)}")


if __name__ == "__main__":
    main()
