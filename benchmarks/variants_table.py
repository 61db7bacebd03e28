"""All ACO variants plus aco and nms-eaco on the IQACO maps 30/40/50 (corner cutting, corner to corner, 30 seeds).

Prints the paper's five metrics, the gap to the A* optimum and ms per run for each map.
Needs ../shared/maps/iqaco (skips with a message when absent).
"""
from __future__ import annotations

import sys

from aco_table import ROOT, table

from planbench import Problem, read_map, registry

PLANNERS = ["aco", "nf-aco", "acs", "mmas", "iaaco", "maaco", "iqaco", "nms-eaco"]


def main() -> None:
    folder = ROOT.parent / "shared" / "maps" / "iqaco"
    if not folder.is_dir():
        sys.exit(f"skipped: {folder} is absent")
    for n in (30, 40, 50):
        grid = read_map(folder / f"map_base_{n}.txt", registry().formats, diagonal="cut")
        table(Problem(grid, (0, 0), (n - 1, n - 1)), PLANNERS, 30, {})
        print()


if __name__ == "__main__":
    main()
