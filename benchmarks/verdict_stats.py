"""Seconds the across-problems statistics take on a suite-sized run table (96 problems x 10 planners x 5 seeds):
the two-question Wilcoxon table with rank sums and Hodges-Lehmann, the Friedman table, and the gap summaries."""
from __future__ import annotations

import time

import numpy as np
import pandas as pd

from planbench.harness.results import aggregate_table, suite_table
from planbench.report import suite_stats


def suite_runs(problems: int = 96, planners: int = 10, seeds: int = 5, seed: int = 0) -> pd.DataFrame:
    rng = np.random.default_rng(seed)
    opt = rng.uniform(10, 80, problems)
    rows = []
    for p in range(problems):
        for k in range(planners):
            for s in range(seeds):
                ok = rng.random() > 0.1 * (k % 3)
                rows.append({"experiment": "suite", "map": f"m{p % 8}", "grid": f"m{p % 8}", "corner": "no-cut",
                             "start_x": p, "start_y": 0, "goal_x": 9, "goal_y": 9, "label": f"P{k}", "planner": "aco",
                             "seed": s, "valid": ok, "length": opt[p] * (1 + 0.01 * k + rng.uniform(0, 0.05)) if ok else np.nan,
                             "optimum": opt[p], "time_s": rng.uniform(1e-3, 1e-1), "turns": 3.0,
                             "convergence_generation": 5.0, "smoother": None, "smoothed_valid": np.nan,
                             "smoothed_length": np.nan, "smoothed_max_curvature": np.nan, "smoothed_time_s": np.nan,
                             "history": None, "history_time": None, "info": "{}", "problem": f"m{p % 8}#{p}",
                             "key": f"{p}-{k}-{s}"})
    return pd.DataFrame(rows)


def main() -> None:
    runs = suite_runs()
    for name, fn in (("wilcoxon_table (2 metrics x 2 questions x 9 planners)", lambda: suite_stats.wilcoxon_table(runs, "P0")),
                     ("friedman + friedman_table", lambda: suite_stats.friedman_table(
                         suite_stats.friedman(suite_stats.length_matrix(runs)), "P0")),
                     ("aggregate_table (problem-weighted gaps)", lambda: aggregate_table(runs)),
                     ("suite_table", lambda: suite_table(runs))):
        t0 = time.perf_counter()
        fn()
        print(f"{name}: {time.perf_counter() - t0:.3f} s over {len(runs)} runs")


if __name__ == "__main__":
    main()
