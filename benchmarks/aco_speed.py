"""ACO speed: ns per ant step of NMS-EACO, ACO, IQACO and the suite's mix, optionally against a git ref.

NMS-EACO, ACO and IQACO run at their defaults (Table 1: 50 ants x 50 iterations) on a 50x50 map (map_base_50 of
../shared/maps when present, else a seeded random one; corner cutting, corner to corner). The suite's mix is every
ACO entry of reports/suite.toml (its labels and parameters) on the first problem of each of its map families: one
figure over all of them, total CPU over total ant steps. Times are thread CPU seconds of the whole plan call, after
a warm-up run (compilation or the disk cache), median over seeds.

``--base REF`` (e.g. ``--base 1554950``) extracts REF with ``git archive`` into a temporary folder kept per commit
(so its compile cache survives reruns) and measures it in a second worker process, importing planbench and its
plugins from there; the two workers take turns, one planner at a time, so both see the same load, and each
planner's walks (ant steps, best lengths) must be the same in both. Target: NMS-EACO and the suite's mix at most
0.5x the base's ns per ant step at --base 1554950 (issue 31). Also prints the first run's time in a fresh process
with a warm compile cache.
"""
from __future__ import annotations

import argparse
import json
import os
import pathlib
import pickle
import statistics
import subprocess
import sys
import tempfile
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared" / "maps" / "iqaco" / "map_base_50.txt"
SEEDS = 5
TARGET = 0.5
SINGLE = ("nms-eaco", "aco", "iqaco")

FIRST_RUN = r"""
import sys, time
t0 = time.perf_counter()
sys.path.insert(0, {root!r})
sys.path.insert(0, {bench!r})
from aco_speed import problem
from planbench import registry
t1 = time.perf_counter()
planner = registry().planner("nms-eaco")()
res = planner.plan(problem(), seed=0)
t2 = time.perf_counter()
print(f"{{t1 - t0:.3f}} {{t2 - t1:.3f}}")
"""


def problem():
    """map_base_50 from ../shared/maps when present, else a seeded random 50x50 map with 25 % obstacles."""
    import numpy as np

    from planbench import GridMap, Problem, read_map, registry
    from planbench.oracle import optimum

    if SHARED.is_file():
        grid = read_map(SHARED, registry().formats, diagonal="cut")
    else:
        rng = np.random.default_rng(3)
        while True:
            occ = rng.random((50, 50)) < 0.25
            occ[0, 0] = occ[49, 49] = False
            grid = GridMap(occ, name="random-50", diagonal="cut")
            if optimum(Problem(grid, (0, 0), (49, 49))) < float("inf"):
                break
    return Problem(grid, (0, 0), (grid.width - 1, grid.height - 1))


def workload() -> dict:
    """Plain data both trees understand: per figure, its (planner, params) and (occupancy, corner, start, goal)."""
    from planbench import registry
    from planbench.harness.spec import load_spec
    from planbench.harness.tasks import problems_of
    from planbench_aco import DECLARED

    reg = registry()
    p = problem()
    single = (p.map.occupied, p.map.diagonal, p.start, p.goal)
    figures = {name: {"planners": [(name, {})], "problems": [single]} for name in SINGLE}
    ex = load_spec(ROOT / "reports" / "suite.toml", reg).experiments[0]
    mix = [(pe.name, dict(pe.params)) for pe in ex.planners if pe.name in DECLARED]
    probs = []
    for entry in ex.maps:
        grid, _, start, goal = problems_of(entry, reg)[0]
        probs.append((grid.occupied, grid.diagonal, tuple(start), tuple(goal)))
    figures["suite mix"] = {"planners": mix, "problems": probs}
    return figures


def worker(path: str) -> None:
    """Serve figures over stdin/stdout: each request names one, the answer is its CPU, steps and walks."""
    import numpy as np

    from planbench import GridMap, Problem, registry

    with open(path, "rb") as f:
        figures = pickle.load(f)
    reg = registry()
    import planbench_aco

    print(json.dumps({"from": str(pathlib.Path(planbench_aco.__file__).resolve().parents[2])}), flush=True)
    jobs = {}
    for label, fig in figures.items():
        probs = [Problem(GridMap(np.asarray(occ), diagonal=corner), tuple(s), tuple(g)) for occ, corner, s, g in fig["problems"]]
        jobs[label] = [(reg.planner(n).configure(params), pr) for n, params in fig["planners"] for pr in probs]
        for planner, pr in jobs[label]:
            planner.plan(pr, seed=0)  # compile or load from the cache, off the clock
    print(json.dumps({"ready": True}), flush=True)
    for line in sys.stdin:
        label = line.strip()
        cpu, steps, walks = 0.0, 0, []
        for seed in range(SEEDS):
            for planner, pr in jobs[label]:
                t0 = time.thread_time()
                res = planner.plan(pr, seed=seed)
                cpu += time.thread_time() - t0
                steps += res.info["ant_steps"]
                walks.append((res.info["ant_steps"], [float(x) for x in res.history]))
        print(json.dumps({"cpu": cpu, "steps": steps, "walks": walks}), flush=True)


def base_tree(ref: str) -> pathlib.Path:
    """REF extracted once per commit into the temporary folder (kept, with its numba cache)."""
    sha = subprocess.run(["git", "-C", str(ROOT), "rev-parse", ref], capture_output=True, text=True, check=True).stdout.strip()
    out = pathlib.Path(tempfile.gettempdir()) / f"planbench-base-{sha[:12]}"
    if not (out / ".complete").exists():
        out.mkdir(parents=True, exist_ok=True)
        archive = subprocess.run(["git", "-C", str(ROOT), "archive", sha], capture_output=True, check=True).stdout
        subprocess.run(["tar", "-x", "-C", str(out)], input=archive, check=True)
        (out / ".complete").write_text(sha)
    return out


def start_worker(tree: pathlib.Path, data: str) -> subprocess.Popen:
    """A worker importing planbench and its plugins from ``tree`` (ahead of the editable install)."""
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(tree), str(tree / "plugins")]))
    w = subprocess.Popen([sys.executable, str(pathlib.Path(__file__).resolve()), "--worker", data], env=env,
                         stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, cwd=str(tree))
    w.tree = json.loads(w.stdout.readline())["from"]  # type: ignore[attr-defined]
    return w


def ask(w: subprocess.Popen, label: str) -> dict:
    w.stdin.write(label + "\n")
    w.stdin.flush()
    return json.loads(w.stdout.readline())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--base", help="a git ref to measure against, alternately in the same run")
    ap.add_argument("--rounds", type=int, default=3, help="alternations (each: every figure in both trees)")
    ap.add_argument("--worker", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker:
        return worker(args.worker)
    figures = workload()
    with tempfile.NamedTemporaryFile(suffix=".pickle", delete=False) as f:
        pickle.dump(figures, f)
    try:
        trees = {"this tree": ROOT} | ({f"base {args.base}": base_tree(args.base)} if args.base else {})
        workers = {name: start_worker(tree, f.name) for name, tree in trees.items()}
        for name, w in workers.items():
            assert json.loads(w.stdout.readline())["ready"], name
            print(f"{name}: planbench_aco from {w.tree}")
        per_step: dict[tuple[str, str], list[float]] = {}
        for _ in range(args.rounds):
            for label in figures:
                answers = {name: ask(w, label) for name, w in workers.items()}
                walks = {json.dumps(a["walks"]) for a in answers.values()}
                if len(walks) > 1:
                    sys.exit(f"{label}: the walks differ between {' and '.join(answers)}")
                for name, a in answers.items():
                    per_step.setdefault((name, label), []).append(a["cpu"] / a["steps"] * 1e9)
        for w in workers.values():
            w.stdin.close()
            w.wait()
    finally:
        os.unlink(f.name)
    mix = figures["suite mix"]
    print(f"ns per ant step (thread CPU, median of {args.rounds} rounds of {SEEDS} seeds; load average "
          f"{os.getloadavg()[0]:.1f}); suite mix = {len(mix['planners'])} ACO entries x {len(mix['problems'])} problems")
    for label in figures:
        row = f"  {label:>9}: this tree {statistics.median(per_step[('this tree', label)]):6.1f} ns"
        if args.base:
            base = statistics.median(per_step[(f"base {args.base}", label)])
            ratio = statistics.median(per_step[("this tree", label)]) / base
            goal = f" (target <= {TARGET:g}x)" if label in ("nms-eaco", "suite mix") else ""
            row += f", base {base:6.1f} ns = {ratio:4.2f}x{goal}, same walks"
        print(row)
    r = subprocess.run([sys.executable, "-c", FIRST_RUN.format(root=str(ROOT), bench=str(ROOT / "benchmarks"))],
                       capture_output=True, text=True, check=True)
    imports, first = map(float, r.stdout.split())
    print(f"fresh process, NMS-EACO's 1st run: {first:.3f} s (imports before it took {imports:.3f} s)")


if __name__ == "__main__":
    main()
