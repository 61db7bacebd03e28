"""Campaign throughput with 1 and 2 workers (process pool and Dask LocalCluster) on a CPU-bound ACO campaign,
and the harness overhead per run beyond the planner's own time.

Targets: overhead <= 5 ms per run; 2 workers >= 1.7x one worker; `--dask local` with 2 workers at least as fast
as the pool with 2 (whole campaign, start-up included: each is one `planbench run` command, as a user runs it).
"""
from __future__ import annotations

import pathlib
import resource
import subprocess
import sys
import tempfile
import time

import numpy as np

from planbench import registry
from planbench.harness import SerialExecutor, load_runs, load_spec, run_campaign

RUNS = 240
SPEC = """
[campaign]
name = "throughput"
runs = {runs}
[[maps]]
file = "{map}"
corner = "cut"
start = [0, 0]
goal = [39, 39]
[[planners]]
name = "aco"
"""


def make_map(folder: pathlib.Path) -> pathlib.Path:
    rng = np.random.default_rng(5)
    occ = rng.random((40, 40)) < 0.2
    occ[0, 0] = occ[-1, -1] = False
    f = folder / "bench40.txt"
    f.write_text("\n".join("".join("1" if v else "0" for v in row) for row in occ) + "\n")
    return f


def timed(spec_file, store, executor):
    """Elapsed seconds, steady-state runs/s (between the first and last stored run), median cycle, median planner time.

    ``executor`` is an executor (run here) or the `planbench run` options of a campaign run as a user runs it: one
    command, one process (a Dask cluster leaves a thread behind in its process, so a second cluster in the same
    process could no longer fork its workers' sandboxes and would measure a start a user never sees)."""
    t0 = time.perf_counter()
    c0 = _tree_cpu()
    if isinstance(executor, list):
        subprocess.run([sys.executable, "-m", "planbench.cli", "run", str(spec_file), "--store", str(store), "--quiet",
                        *executor], check=True, capture_output=True)
    else:
        reg = registry()
        run_campaign(load_spec(spec_file, reg), store, executor, reg, quiet=True)
    elapsed = time.perf_counter() - t0
    cpu = _tree_cpu() - c0
    df = load_runs(store)
    fin = np.sort(df["finished"].to_numpy())
    steady = (len(fin) - 1) / (fin[-1] - fin[0])
    cycle = float(np.median(np.diff(fin)))
    return elapsed, steady, cycle, float(df["time_s"].median()), len(df), cpu


def _tree_cpu() -> float:
    """CPU seconds of every finished child process tree (a `planbench run` and its sandboxes, reaped in turn)."""
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def main() -> None:
    with tempfile.TemporaryDirectory() as d:
        d = pathlib.Path(d)
        m = make_map(d)
        big = d / "big.toml"
        big.write_text(SPEC.format(runs=RUNS, map=m))
        print(f"ACO campaign: {RUNS} runs of 'aco' (50 ants x 50 iterations) on a 40x40 map, this machine")
        el, rate, cycle, plan, n, _ = timed(big, d / "serial.sqlite", SerialExecutor())
        print(f"serial (in-process): {el:6.2f} s, {rate:6.1f} runs/s; per run {1e3 / rate:6.2f} ms of which planner "
              f"{plan * 1e3:6.2f} ms (median) -> harness overhead {(1 / rate - plan) * 1e3:5.2f} ms/run")
        elapsed, steady, cpu = {}, {}, {}
        for name, ex in (("pool", lambda n: ["--workers", str(n)]), ("dask local", lambda n: ["--dask", "local", "--workers", str(n)])):
            rates = {}
            for workers in (1, 2):
                el, rate, cycle, plan, n, used = timed(big, d / f"{name}{workers}.sqlite", ex(workers))
                rates[workers] = rate
                elapsed[name, workers], steady[name, workers], cpu[name, workers] = el, rate, used
                over = (workers / rate - plan) * 1e3
                extra = f", overhead {over:5.2f} ms/run beyond the planner's median {plan * 1e3:.2f} ms"
                print(f"{name:<10} {workers} worker{'s' if workers > 1 else ' '}: {el:6.2f} s in all (start-up included), "
                      f"steady {rate:6.1f} runs/s, CPU {used:6.2f} s{extra}")
            print(f"{name:<10} speed-up 2 vs 1 workers (steady state): {rates[2] / rates[1]:.2f}x")
        ratio = elapsed["pool", 2] / elapsed["dask local", 2]
        print(f"dask local 2 workers against pool 2 workers, whole campaign: {ratio:.2f}x as fast "
              f"(target >= 1: {'met' if ratio >= 1 else 'MISSED'}); steady state "
              f"{steady['dask local', 2] / steady['pool', 2]:.2f}x; CPU of the whole process tree "
              f"{cpu['dask local', 2] - cpu['pool', 2]:+.2f} s")


if __name__ == "__main__":
    main()
