"""The paper's five metrics for ACO, ACO1-ACO4 and NMS-EACO on map_base_40 (corner cutting), 30 seeds.

Usage: python benchmarks/aco_table.py [MAP ...] [--seeds N] [--param K=V ...] [--planners a,b,...]
Prints best, mean, std (ddof 1), mean turns, mean convergence generation, gap of the mean to the A*
optimum (%), runs at the A* optimum,
deadlocks per run and ms per run, from refereed paths only.
"""
from __future__ import annotations

import argparse
import pathlib
import statistics
import time

from planbench import Problem, read_map, registry, run_once
from planbench.cli import parse_params
from planbench.metrics import aggregate
from planbench.oracle import optimum

ROOT = pathlib.Path(__file__).resolve().parents[1]
DEFAULT_MAP = ROOT.parent / "shared" / "maps" / "iqaco" / "map_base_40.txt"
PLANNERS = "aco,aco1,aco2,aco3,aco4,nms-eaco"


def _no_negative_zero(v: float) -> float:
    """Rounding noise below the printed precision shows as 0.00, not -0.00."""
    return 0.0 if abs(v) < 5e-3 else v


def table(problem: Problem, planners: list[str], seeds: int, overrides: dict[str, str]) -> None:
    reg = registry()
    best = optimum(problem)
    print(f"{problem.label} ({problem.map.diagonal}), A* optimum {best:.3f}, {seeds} seeds, overrides {overrides or '-'}")
    print(f"{'planner':<10} {'best':>7} {'mean':>7} {'std':>6} {'turns':>6} {'conv':>6} {'gap %':>6} {'at opt':>6} {'valid':>5} "
          f"{'dead/run':>8} {'ms/run':>7}")
    for name in planners:
        cls = reg.planner(name)
        planner = cls.configure({k: v for k, v in overrides.items() if k in {f for f in cls.Params.__dataclass_fields__}})
        outs, times = [], []
        for seed in range(seeds):
            t0 = time.perf_counter()
            outs.append(run_once(planner, problem, reg.metrics, seed=seed))
            times.append(time.perf_counter() - t0)
        ok = [o for o in outs if o.valid]
        agg = aggregate([o.length for o in ok], [o.metrics["turns"] for o in ok], [o.convergence_generation for o in ok], len(outs), best)
        at_opt = sum(abs(o.length - best) < 1e-6 for o in ok)
        dead = statistics.mean(o.info.get("deadlocks", 0) for o in outs)
        print(f"{name:<10} {agg.best_length:7.2f} {agg.mean_length:7.2f} {agg.std_length:6.2f} {agg.mean_turns:6.2f} "
              f"{agg.mean_convergence_generation:6.2f} {_no_negative_zero(agg.gap_to_optimum):6.2f} {at_opt:6d} {len(ok):5d} {dead:8.1f} "
              f"{statistics.median(times) * 1e3:7.1f}")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("maps", nargs="*", default=[str(DEFAULT_MAP)])
    ap.add_argument("--seeds", type=int, default=30)
    ap.add_argument("--param", action="append")
    ap.add_argument("--planners", default=PLANNERS)
    ap.add_argument("--corner", default="cut")
    a = ap.parse_args()
    for path in a.maps:
        grid = read_map(path, registry().formats, diagonal=a.corner)
        table(Problem(grid, (0, 0), (grid.width - 1, grid.height - 1)), a.planners.split(","), a.seeds, parse_params(a.param))
        print()


if __name__ == "__main__":
    main()
