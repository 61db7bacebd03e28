"""`planbench compare` on two generated 36,000-run stores (6 maps x 1,000 problems x 2 entries x 3 seeds, each run
with a 200-point path and history, as a real store carries): prints the CPU time of loading both sides and of the
matching, tests and verdicts, and the same load reading every column (what load_side did before)."""
from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

from planbench.compare import matching
from planbench.compare.matching import available_metrics, load_side, match
from planbench.compare.synthetic import SynthRun, SynthSpec, build_store
from planbench.compare.verdicts import compare_matching
from planbench.harness.results import load_runs

SPEC = SynthSpec(problems=1000, maps=6, labels={"A*": "astar", "Theta*": "thetastar"}, seeds=3, path_points=200)


def base(label: str, i: int, seed: int) -> SynthRun:
    return SynthRun(10.0 + i % 17, 0.001 * (1 + (i * 31 + seed) % 97))


def new(label: str, i: int, seed: int) -> SynthRun:
    return SynthRun(10.0 + i % 17 + (0.5 if i % 3 == 0 else 0.0), 0.001 * (1 + (i * 37 + seed) % 97))


def timed(f):
    t = time.process_time()
    out = f()
    return out, time.process_time() - t


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        (b, n), build = timed(lambda: (build_store(Path(tmp) / "b.sqlite", SPEC, base),
                                       build_store(Path(tmp) / "n.sqlite", SPEC, new)))
        print(f"built two stores of {len(SPEC.labels) * SPEC.maps * SPEC.problems * SPEC.seeds} runs each: "
              f"{build:.2f} s CPU, {b.stat().st_size / 2**20:.0f} MiB each")
        timed(lambda: load_side(b))  # imports (scipy, pandas) once, outside the figures
        (sb, sn), load = timed(lambda: (load_side(b), load_side(n)))
        results, cmp = timed(lambda: compare_matching(match(sb, sn, available_metrics(sb, sn)),
                                                      available_metrics(sb, sn)))
        print(f"load_side (needed columns), both stores: {load:.2f} s CPU")
        print(f"match + tests + verdicts ({len(results)} tests, {SPEC.maps * SPEC.problems} problems each): {cmp:.2f} s CPU")
        print(f"compare total: {load + cmp:.2f} s CPU")
        original = matching.load_runs
        matching.load_runs = lambda path, campaign=None: load_runs(path, campaign)
        try:
            _, full = timed(lambda: (load_side(b), load_side(n)))
        finally:
            matching.load_runs = original
        print(f"load_side reading every column (before), both stores: {full:.2f} s CPU")
        for r in results:
            if r.metric == "final_length":
                print(f"  {r.label} final_length: {r.verdict}, shift {r.shift:+.3g}, p Holm {r.p_holm:.2g}")


if __name__ == "__main__":
    sys.exit(main())
