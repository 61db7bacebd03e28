"""MMAS tuned on map_base_30 + map_base_50 (30 TPE trials, 5 seeds per map), tested on the unseen map_base_40.

Prints the tuning time, the tuned parameters, and on map_base_40 (corner cut, (0,0)->(39,39), 30 seeds) the
mean length against the A* optimum for the source defaults, preset = "grid" and the tuned parameters.
Issue 12 asks for a tuned mean <= 1.10 x optimum with every run solved. Needs ../shared/maps/iqaco.
"""
from __future__ import annotations

import pathlib
import sys
import tempfile
import time

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
MAPS = ROOT.parent / "shared" / "maps" / "iqaco"

SPEC = """
[campaign]
name = "mmas-train"
runs = 5
seed = 1000

[[maps]]
file = "{maps}/map_base_30.txt"
corner = "cut"
start = [0, 0]
goal = [29, 29]

[[maps]]
file = "{maps}/map_base_50.txt"
corner = "cut"
start = [0, 0]
goal = [49, 49]

[[planners]]
name = "mmas"
label = "MMAS"
"""


def tune_mmas(trials: int = 30, workers: int = 2, folder: pathlib.Path | None = None) -> tuple[dict, float, float]:
    """(tuned params, objective, seconds) from a fresh tune of MMAS on the two training maps."""
    from planbench.harness.spec import parse_spec
    from planbench.registry import registry
    from planbench.tune import tune_spec
    from planbench.tune.study import KeepAlivePool

    reg = registry()
    with tempfile.TemporaryDirectory() as tmp:
        spec_file = pathlib.Path(tmp) / "mmas-train.toml"
        spec_file.write_text(SPEC.format(maps=MAPS))
        spec = parse_spec(spec_file.read_text(), spec_file, reg)
        t0 = time.perf_counter()
        s = tune_spec(spec, pathlib.Path(tmp) / "tune.sqlite", KeepAlivePool(workers), reg, trials=trials, seed=0)
        return s.entries[0].params, s.entries[0].objective, time.perf_counter() - t0


def evaluate(params: dict, seeds: int = 30) -> tuple[np.ndarray, float]:
    """Lengths of MMAS with ``params`` on map_base_40 over ``seeds`` seeds (inf = unsolved), and the optimum."""
    from planbench import Problem, read_map, registry
    from planbench.oracle import optimum

    reg = registry()
    grid = read_map(MAPS / "map_base_40.txt", reg.formats, diagonal="cut")
    problem = Problem(grid, (0, 0), (39, 39))
    planner = reg.planner("mmas").configure(params)
    out = []
    for seed in range(seeds):
        r = planner.plan(problem, seed=seed)
        out.append(r.path.length if r.path is not None else np.inf)
    return np.array(out), float(optimum(problem))


def main() -> None:
    if not MAPS.is_dir():
        sys.exit(f"skipped: {MAPS} is absent")
    params, objective, seconds = tune_mmas()
    print(f"MMAS tuned on map_base_30 + map_base_50: 30 trials x 2 maps x 5 seeds in {seconds:.1f} s; "
          f"training gap {objective:.2f} %; params {params}")
    for name, p in (("source defaults", {}), ("preset grid", {"preset": "grid"}), ("tuned", params)):
        lengths, opt = evaluate(p)
        ok = np.isfinite(lengths)
        print(f"map_base_40, {name:<15}: mean {lengths[ok].mean():.2f} (sd {lengths[ok].std(ddof=1):.2f}), "
              f"solved {ok.sum()}/30, mean / optimum {lengths[ok].mean() / opt:.4f} (optimum {opt:.3f})")


if __name__ == "__main__":
    main()
