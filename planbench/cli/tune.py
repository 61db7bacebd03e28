"""`planbench tune SPEC -o TUNED.toml`: the same TPE trial budget for every planner entry of a spec."""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path as FsPath

from planbench.cli.args import one_line, real_number, whole_number, workers

MAX_TRIALS = 100_000
MAX_SEED = 2**32 - 1 - MAX_TRIALS  # trial n samples with seed + n, and TPE's numpy generator takes 32-bit seeds


_seed = whole_number(0, MAX_SEED, str(MAX_SEED))  # the TPE seed
_trials = whole_number(1, MAX_TRIALS)  # trials per planner entry


_penalty = real_number("percent", at_least=0)  # the gap % an unsolved run counts (a negative one would reward failing)



@one_line
def _cmd_tune(args) -> int:
    from planbench.errors import StoreError
    from planbench.harness import load_spec
    from planbench.harness.store import campaigns_in
    from planbench.registry import registry
    from planbench.tune import tune_spec, write_tuned
    from planbench.tune.study import resolve_executor
    from planbench.writable import require_writable_file

    reg = registry()
    spec = load_spec(args.spec, reg)
    require_writable_file(args.output, "-o")
    store = args.store or str(FsPath(args.spec).with_suffix(".tune.sqlite"))
    others = [c for c in campaigns_in(store) if not c.startswith("tune:")]
    if others:
        raise StoreError(f"{store}: holds the runs of campaign {others[0]!r}; tune into a store of its own (the default "
                         "is SPEC.tune.sqlite), so `results` and `report` never mix trial runs into a campaign")
    log = None if args.quiet else (lambda msg: print(msg, file=sys.stderr, flush=True))
    s = tune_spec(spec, store, resolve_executor(args.workers, args.dask, args.serial), reg, trials=args.trials, seed=args.seed,
                  penalty=args.penalty, log=log)
    header = (f"Tuned by `planbench tune {FsPath(args.spec).name} --trials {args.trials} --seed {args.seed}` "
              f"(TPE, one job; objective: mean gap % over {spec.name}'s problems, unsolved run = {args.penalty:g} %).\n"
              "Apply with `[campaign] tuned = \"FILE\"` (or per experiment) or `planbench run SPEC --tuned FILE`.")
    write_tuned(args.output, s.entries, header)
    for e in s.entries:
        print(f"{e.label}: gap {e.objective:.3f} % after {e.trials} trials, params {e.params}")
    print(f"tuned {len(s.entries)} planner(s): {s.computed} trials computed, {s.resumed} already in {s.store}; "
          f"{s.seconds:.1f} s; written to {args.output}")
    return 0


def add_commands(sub) -> None:
    """Register ``tune`` on the ``planbench`` parser."""
    s = sub.add_parser("tune", help="tune every planner entry of a spec with the same Optuna (TPE) budget; writes TUNED.toml")
    s.add_argument("spec", help="training spec: its problems, seeds (runs, seed) and planner entries")
    s.add_argument("-o", "--output", required=True, help="TUNED.toml to write (one table per planner label)")
    s.add_argument("--trials", type=_trials, default=30, help=f"trials per planner entry, 1..{MAX_TRIALS:,} (default 30)")
    s.add_argument("--seed", type=_seed, default=0, help=f"TPE seed, 0..{MAX_SEED} (default 0)")
    s.add_argument("--penalty", type=_penalty, default=100.0,
                   help="gap %% (>= 0) counted for a run without a valid path (default 100)")
    s.add_argument("--store", help="SQLite file for the studies and their runs (default: the spec's name with .tune.sqlite)")
    g = s.add_mutually_exclusive_group()
    g.add_argument("--workers", type=workers, default=None, help="sandboxed worker processes (default: one per core)")
    g.add_argument("--dask", metavar="ADDR", help="tcp://HOST:PORT of a Dask scheduler, or 'local'")
    s.add_argument("--serial", action="store_true", help="run in this process, for debugging: no isolation, no time or memory limit")
    s.add_argument("--quiet", action="store_true", help="no progress output")
    s.set_defaults(func=_cmd_tune)
