"""How long everyday commands take, as ratios to plain imports measured in the same run (machine load cancels).

CPU seconds of the whole process tree (``resource.getrusage(RUSAGE_CHILDREN)`` around each command, so a
sandbox child counts too), median of N rounds, commands interleaved within a round. Run it with another
checkout's interpreter and folder to compare (``/work/main/.venv/bin/python benchmarks/cli_latency.py --root
/work/main``). Targets: ``--help`` <= 1.5x ``import numpy``; ``plan`` (A*, Map-2, warm cache) <= 3x and
``plugins`` <= 2x ``import numba``.
"""
from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parents[1]

COMMANDS = {
    "import numpy": ["-c", "import numpy"],
    "import numba": ["-c", "import numba"],
    "--help": ["-m", "planbench.cli", "--help"],
    "plugins": ["-m", "planbench.cli", "plugins"],
    "plan": ["-m", "planbench.cli", "plan", "maps/map2.txt", "--start", "0,0", "--goal", "39,39", "--planner", "astar"],
}
TARGETS = {"--help": ("import numpy", 1.5), "plan": ("import numba", 3.0), "plugins": ("import numba", 2.0)}


def measure(argv: list[str], root: Path) -> tuple[float, float]:
    """(CPU seconds of the process tree, wall seconds) of one run; a failing command stops the benchmark."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    r = subprocess.run([sys.executable, *argv], cwd=root, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if r.returncode != 0:
        raise SystemExit(f"{' '.join(argv)} failed ({r.returncode}): {r.stderr.strip()[-400:]}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return cpu, wall


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--root", type=Path, default=HERE, help="checkout to run the commands in (default: this one)")
    ap.add_argument("--rounds", type=int, default=3)
    args = ap.parse_args()
    measure(COMMANDS["plan"], args.root)  # warm numba's cache and the OS file cache: the targets are for a warm start
    cpu: dict[str, list[float]] = {k: [] for k in COMMANDS}
    wall: dict[str, list[float]] = {k: [] for k in COMMANDS}
    for _ in range(args.rounds):
        for name, argv in COMMANDS.items():
            c, w = measure(argv, args.root)
            cpu[name].append(c)
            wall[name].append(w)
    load = os.getloadavg()[0]
    print(f"checkout {args.root}, python {sys.executable}, median of {args.rounds}, load average {load:.1f}")
    med = {k: statistics.median(v) for k, v in cpu.items()}
    for name in COMMANDS:
        line = f"  {name:<13} cpu {med[name]:6.2f} s  wall {statistics.median(wall[name]):6.2f} s"
        if name in TARGETS:
            base, target = TARGETS[name]
            ratio = med[name] / med[base]
            line += f"  = {ratio:5.2f}x {base} (target <= {target:g}x: {'met' if ratio <= target else 'MISSED'})"
        print(line)


if __name__ == "__main__":
    main()
