"""Scale on a 512x512 city-like map: Theta* against A* per query, and the harness overhead per run.

Prints the median milliseconds per query of A* and Theta* and their ratio (target: Theta* <= 3x A*),
then runs a small A* campaign (serial executor, in this process, so the parent's re-check counts) and
prints the overhead per run beyond the planner: median(wall_s - time_s) from the store, and (campaign
wall time - summed planner time) / runs, with and without the campaign's up-front work (target <= 5 ms).
"""
from __future__ import annotations

import math
import pathlib
import statistics
import sys
import tempfile
import time

import numpy as np

from planbench import GridMap, Problem, check_path, registry

SIZE, QUERIES, CAMPAIGN_RUNS, SEED = 512, 40, 40, 11
MIN_SPAN = 3 * SIZE // 5  # queries at least this far apart (Euclidean, cells): city-crossing trips
THETA_TARGET, OVERHEAD_TARGET_MS = 3.0, 5.0


def city_map(size: int = SIZE, seed: int = SEED) -> np.ndarray:
    """A street grid of uneven blocks split by alleys, with parks, wide avenues and scattered debris."""
    rng = np.random.default_rng(seed)
    occ = np.zeros((size, size), dtype=bool)

    def cuts() -> list[int]:
        out, at = [], int(rng.integers(4, 12))
        while at < size:
            out.append(at)
            at += int(rng.integers(30, 60))
        return out + [size]

    xs, ys = cuts(), cuts()
    for y0, y1 in zip([0] + ys[:-1], ys):
        for x0, x1 in zip([0] + xs[:-1], xs):
            street = int(rng.integers(6, 18))
            bx0, by0, bx1, by1 = x0 + street, y0 + street, x1, y1
            if bx1 - bx0 < 4 or by1 - by0 < 4 or rng.random() < 0.2:
                continue  # a park or a square: open ground
            occ[by0 + 1 : by1 - 1, bx0 + 1 : bx1 - 1] = True  # a pavement around each block
            for _ in range(int(rng.integers(0, 3))):  # alleys through the block
                if rng.random() < 0.5:
                    a = int(rng.integers(bx0 + 2, bx1 - 1))
                    occ[by0:by1, a : a + int(rng.integers(1, 3))] = False
                else:
                    a = int(rng.integers(by0 + 2, by1 - 1))
                    occ[a : a + int(rng.integers(1, 3)), bx0:bx1] = False
    for _ in range(2):  # wide avenues across the town, one each way
        a = int(rng.integers(size // 5, 4 * size // 5))
        occ[a : a + 24, :] = False
        a = int(rng.integers(size // 5, 4 * size // 5))
        occ[:, a : a + 24] = False
    debris = rng.random((size, size)) < 0.001  # parked cars, kiosks, roadworks
    return occ | debris


def queries(grid: GridMap, n: int, seed: int = SEED) -> list[tuple[tuple[int, int], tuple[int, int]]]:
    """Random free start/goal pairs at least MIN_SPAN apart whose goal the A* oracle reaches."""
    from planbench.oracle import optimum

    rng = np.random.default_rng(seed + 1)
    free = np.argwhere(~grid.occupied)
    out = []
    while len(out) < n:
        a, b = free[rng.integers(len(free), size=2)]
        s, g = (int(a[1]), int(a[0])), (int(b[1]), int(b[0]))
        if math.dist(s, g) >= MIN_SPAN and math.isfinite(optimum(Problem(grid, s, g))):
            out.append((s, g))
    return out


def time_planner(planner, grid: GridMap, pairs) -> tuple[list[float], list[float]]:
    """Seconds and path length per query (one warm-up query first, so JIT compilation is not counted)."""
    planner.plan(Problem(grid, *pairs[0]))
    secs, lengths = [], []
    for s, g in pairs:
        problem = Problem(grid, s, g)
        t0 = time.perf_counter()
        res = planner.plan(problem)
        secs.append(time.perf_counter() - t0)
        if res.path is None or not check_path(res.path, problem):
            sys.exit(f"{planner.name} gave no valid path for {s} -> {g}")
        lengths.append(res.path.length)
    return secs, lengths


def write_movingai(grid: GridMap, pairs, folder: pathlib.Path) -> pathlib.Path:
    """The map and its queries as Moving AI .map/.scen files, for a campaign spec."""
    rows = ["".join("@" if v else "." for v in row) for row in grid.occupied]
    (folder / "city.map").write_text(f"type octile\nheight {SIZE}\nwidth {SIZE}\nmap\n" + "\n".join(rows) + "\n")
    lines = ["version 1"] + [f"0\tcity.map\t{SIZE}\t{SIZE}\t{s[0]}\t{s[1]}\t{g[0]}\t{g[1]}\t0" for s, g in pairs]
    scen = folder / "city.scen"
    scen.write_text("\n".join(lines) + "\n")
    return scen


def _overhead(store, total: float) -> tuple[float, float, float, float, int]:
    """Per-run overhead from a store: worker median(wall_s - time_s), the steady-state cycle beyond the
    planner (between the first and the last finished run), everything beyond the planner, planner median."""
    from planbench.harness import load_runs

    runs = load_runs(store).sort_values("finished")
    n = len(runs)
    fin = runs["finished"].to_numpy()
    planned = runs["time_s"].to_numpy()
    worker = float((runs["wall_s"] - runs["time_s"]).median()) * 1e3
    steady = (fin[-1] - fin[0] - planned[1:].sum()) / (n - 1) * 1e3
    whole = (total - planned.sum()) / n * 1e3
    return worker, steady, whole, float(np.median(planned)) * 1e3, n


def parent_breakdown(grid: GridMap, pairs) -> None:
    """Median per-path cost of the parent's re-check on A*'s paths: referee, the clearance metric, all metrics."""
    from planbench.metrics import min_clearance, path_metrics

    reg = registry()
    astar = reg.planner("astar")()
    cost = {"referee": [], "min_clearance": [], "all metrics": []}
    lengths = []
    for s, g in pairs:
        problem = Problem(grid, s, g)
        path = astar.plan(problem).path
        lengths.append(path.length)
        for what, call in (("referee", lambda: check_path(path, problem)), ("min_clearance", lambda: min_clearance(path, problem)),
                           ("all metrics", lambda: path_metrics(path, problem, reg.metrics))):
            t0 = time.perf_counter()
            call()
            cost[what].append(time.perf_counter() - t0)
    parts = ", ".join(f"{k} {statistics.median(v) * 1e3:.2f} ms" for k, v in cost.items())
    print(f"parent re-check per A* path (median length {statistics.median(lengths):.0f} cells, per-map fields already built): {parts}")


def campaign_overhead(grid: GridMap, pairs) -> None:
    """One A* run per query, twice per executor (a cold first campaign, then a warm one in new stores)."""
    from planbench.harness import PoolExecutor, SerialExecutor, load_spec, run_campaign

    reg = registry()
    with tempfile.TemporaryDirectory() as d:
        d = pathlib.Path(d)
        write_movingai(grid, pairs, d)
        spec_file = d / "scale.toml"
        spec_file.write_text('[campaign]\nname = "scale"\nruns = 1\n[[experiments]]\nname = "city"\n'
                             '[[experiments.maps]]\nscen = "city.scen"\nname = "city"\n'
                             '[[experiments.planners]]\nname = "astar"\n')
        spec = load_spec(spec_file, reg)
        print(f"A* campaign, {len(pairs)} runs on the {SIZE}x{SIZE} city map; overhead per run beyond the planner "
              f"(target <= {OVERHEAD_TARGET_MS:.0f} ms):")
        print("  executor  campaign  planner median  worker wall_s-time_s  steady cycle-planner  everything-planner")
        for name, make in (("serial", SerialExecutor), ("pool(1)", lambda: PoolExecutor(1))):
            for which in ("cold", "warm"):
                store = d / f"{name}-{which}.sqlite"
                t0 = time.perf_counter()
                run_campaign(spec, store, make(), reg, quiet=True)
                total = time.perf_counter() - t0
                worker, steady, whole, plan, n = _overhead(store, total)
                print(f"  {name:<8}  {which:<8}  {plan:11.2f} ms  {worker:17.2f} ms  {steady:17.2f} ms  {whole:15.2f} ms")
    print("  (steady, the figure judged against the target: last minus first finish time less the planner's time, per"
          " run: the worker's and the parent's work per run;\n   everything: the whole campaign call less planner time, per"
          " run: worker start-up, map reading and one oracle A* per problem included, so it shrinks as runs per problem"
          " grow)")


def main() -> None:
    t0 = time.perf_counter()
    grid = GridMap(city_map(), name="city-512")
    pairs = queries(grid, QUERIES)
    print(f"city map {SIZE}x{SIZE}: {grid.obstacle_ratio:.1%} occupied, {QUERIES} queries >= {MIN_SPAN} cells apart "
          f"(built in {time.perf_counter() - t0:.1f} s)")
    reg = registry()
    a_s, a_len = time_planner(reg.planner("astar")(), grid, pairs)
    t_s, t_len = time_planner(reg.planner("thetastar")(), grid, pairs)
    worse = sum(t > a + 1e-9 for t, a in zip(t_len, a_len))
    a_med, t_med = statistics.median(a_s) * 1e3, statistics.median(t_s) * 1e3
    ratio = statistics.median(t / a for t, a in zip(t_s, a_s))
    print(f"A*      : median {a_med:8.2f} ms/query")
    print(f"Theta*  : median {t_med:8.2f} ms/query, mean length {np.mean(t_len) / np.mean(a_len):.4f} of A*'s, "
          f"longer than A* on {worse} queries")
    print(f"Theta*/A*: {t_med / a_med:6.2f}x of medians, {ratio:.2f}x median per-query ratio   (target <= {THETA_TARGET:.0f}x)")
    if hasattr(GridMap, "centre_distance"):  # absent before the distance field existed: the script also measures that code
        t0 = time.perf_counter()
        grid.centre_distance
        print(f"per-map distance field (scipy import included; once per process and map): {(time.perf_counter() - t0) * 1e3:.0f} ms")
    parent_breakdown(grid, pairs)
    campaign_overhead(grid, pairs[:CAMPAIGN_RUNS])


if __name__ == "__main__":
    main()
