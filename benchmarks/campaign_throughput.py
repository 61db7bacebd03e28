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
ALTERNATIONS = 5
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
    """Elapsed seconds, steady-state runs/s (between the first and last stored run), median cycle, median planner
    time, runs stored, CPU seconds of the process tree (a command's; in-process executors give 0).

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
        elapsed, cpu = {}, {}
        for name, ex in (("pool", lambda n: ["--workers", str(n)]), ("dask local", lambda n: ["--dask", "local", "--workers", str(n)])):
            rates = {}
            for workers in (1, 2):
                el, rate, cycle, plan, n, used = timed(big, d / f"{name}{workers}.sqlite", ex(workers))
                rates[workers] = rate
                elapsed[name, workers], cpu[name, workers] = el, used
                line = (f"{name:<10} {workers} worker{'s' if workers > 1 else ' '}: {el:6.2f} s in all (start-up included), "
                        f"{n / el:5.1f} runs/s overall, CPU of the process tree {used:6.2f} s")
                if name == "pool":  # Dask stores a chunk of runs at once: finish times between runs mean nothing there
                    over = (workers / rate - plan) * 1e3
                    line += (f"; steady {rate:5.1f} runs/s, overhead {over:5.2f} ms/run beyond the planner's median "
                             f"{plan * 1e3:.2f} ms")
                print(line)
            if name == "pool":
                print(f"{name:<10} speed-up 2 vs 1 workers (steady state): {rates[2] / rates[1]:.2f}x")
            else:
                print(f"{name:<10} speed-up 2 vs 1 workers (whole campaign): {elapsed[name, 1] / elapsed[name, 2]:.2f}x")
        # The target's figure: alternate the two commands (this machine's speed drifts by tens of percent within
        # minutes, so one pass of each decides nothing) and compare medians.
        runs = {"pool": [], "dask local": []}
        for i in range(ALTERNATIONS):
            for name, opts in (("pool", ["--workers", "2"]), ("dask local", ["--dask", "local", "--workers", "2"])):
                el, *_, used = timed(big, d / f"alt-{name}{i}.sqlite", opts)
                runs[name].append((el, used))
        med = {k: (float(np.median([e for e, _ in v])), float(np.median([c for _, c in v]))) for k, v in runs.items()}
        ratio = med["pool"][0] / med["dask local"][0]
        print(f"2 workers, {ALTERNATIONS} alternations: pool {' '.join(f'{e:.2f}' for e, _ in runs['pool'])} s, "
              f"dask local {' '.join(f'{e:.2f}' for e, _ in runs['dask local'])} s")
        print(f"dask local against pool, whole campaign (medians): {ratio:.2f}x as fast "
              f"(target >= 1: {'met' if ratio >= 1 else 'MISSED'}); Dask's extra CPU of the process tree "
              f"{med['dask local'][1] - med['pool'][1]:+.2f} s (importing distributed alone: {_import_cpu('distributed'):.2f} s)")


def _import_cpu(module: str) -> float:
    """CPU seconds a fresh interpreter spends importing ``module`` beyond planbench's own imports."""
    code = (f"import time, planbench.harness.campaign, planbench.oracle; t = time.process_time(); import {module}; "
            "print(time.process_time() - t)")
    return float(subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True).stdout)

if __name__ == "__main__":
    main()
