"""Campaign commands of the CLI: run, results, report, export and reproduce."""
from __future__ import annotations

import sys
from pathlib import Path as FsPath

from planbench.cli.args import one_line, workers

DEFAULT_STORE = "results.sqlite"


def _refuse_tune_store(store: str) -> None:
    """A campaign store and a tune store are kept apart: `results` and `report` would mix a tune's trial runs in."""
    from planbench.errors import StoreError
    from planbench.harness.store import campaigns_in

    tunes = [c for c in campaigns_in(store) if c.startswith("tune:")]
    if tunes:
        raise StoreError(f"{store}: holds the tuning runs of {tunes[0]!r}; give the campaign its own --store "
                         "(a tune keeps its studies in SPEC.tune.sqlite)")



@one_line
def _cmd_run(args) -> int:
    from planbench.harness import load_spec, make_executor, run_campaign
    from planbench.registry import registry

    reg = registry()
    executor = make_executor(args.workers, args.dask, serial=args.serial)
    spec = load_spec(args.spec, reg, tuned=args.tuned)
    if not args.quiet:
        from planbench.cli.firstrun import note_compiling

        note_compiling()  # the spec's planners are loaded now: say so if their kernels have never been compiled
    store = args.store or str(FsPath(args.spec).with_suffix(".sqlite"))
    _refuse_tune_store(store)
    s = run_campaign(spec, store, executor, reg, quiet=args.quiet, retry_failed=args.retry_failed)
    print("\n".join(s.lines(spec.name, args.spec)))
    return 0


def _fmt(v) -> str:
    from planbench.report.numbers import fmt_value

    return "-" if isinstance(v, float) and v != v else fmt_value(v, decimals=3)  # empty, as in the reports


@one_line
def _cmd_results(args) -> int:
    from planbench.harness import aggregate_table, load_runs
    from planbench.harness.results import suite_table

    from planbench.harness.plugin_metrics import with_plugin_metrics

    runs = load_runs(args.store, args.campaign)
    table = suite_table(runs) if args.suite else with_plugin_metrics(aggregate_table(runs), runs)
    # One unit for planning time everywhere: ms. Every figure is of the final path (smoothed where a smoother ran; its
    # time the planner's plus the smoother's); planner_* columns are the planner's raw path. CPU beside wall: a busy
    # machine shows as cpu << wall.
    for col, ms in (("median_time_s", "median_time_ms"), ("median_cpu_s", "median_cpu_ms"),
                    ("planner_median_time_s", "planner_median_time_ms"), ("median_smoother_time_s", "median_smoother_ms")):
        if col in table:
            table[ms] = table[col] * 1e3
    if args.csv:
        table.to_csv(sys.stdout, index=False, float_format="%.6g")
        return 0
    if args.suite:
        cols = ["experiment", "label", "problems", "runs", "success_rate", "problems_solved", "mean_gap_pct",
                "median_gap_pct", "common_problems", "common_gap_pct", "grid_mean_gap_pct", "mean_rank", "median_time_ms",
                "median_cpu_ms", "planner_median_time_ms"]
        head = ["experiment", "label", "problems", "runs", "success", "solved", "mean gap %", "median gap %", "common",
                "common gap %", "grid gap %", "mean rank", "median ms", "cpu ms", "planner ms"]
    else:
        cols = ["experiment", "map", "label", "planner", "runs", "problems", "success_rate", "best_length", "mean_length",
                "std_length", "mean_turns", "mean_convergence_generation", "gap_to_optimum", "best_gap_pct", "std_gap_pct",
                "grid_gap_pct", "deadlock_rate", "planner_median_time_ms", "median_time_ms", "median_cpu_ms",
                "median_smoother_ms", "median_peak_rss_mb", "median_expanded"]
        head = ["experiment", "map", "label", "planner", "runs", "problems", "success", "best", "mean", "std", "turns", "conv",
                "gap %", "best gap %", "gap std", "grid gap %", "deadlocks", "planner ms", "median ms", "cpu ms",
                "smoother ms", "peak MB", "expanded"]
    rows = [[_fmt(r[c]) for c in cols] for _, r in table.iterrows()]
    widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(head)]
    print("  ".join(h.ljust(w) for h, w in zip(head, widths)))
    for r in rows:
        print("  ".join(v.ljust(w) for v, w in zip(r, widths)))
    return 0


@one_line
def _cmd_report(args) -> int:
    from planbench.report import build_report

    from planbench.cli.report_options import report_options
    from planbench.writable import require_writable_dir

    options = report_options(args)
    require_writable_dir(args.output, "-o")
    out = build_report(args.store, args.output, args.campaign, options=options, base=args.base)
    print(f"report written to {out}/ (report.md, index.html, figures/, tables/)")
    return 0


@one_line
def _cmd_export(args) -> int:
    from planbench.export_ompl import write_ompl_logs
    from planbench.writable import require_writable_file

    require_writable_file(args.output, "-o")
    for e in write_ompl_logs(args.store, args.output, args.campaign, force=args.force):
        print(f"{e.path}: map {e.map}, {e.planners} planners, {e.runs} runs")
    print("turn them into a Planner Arena database with: ompl_benchmark_statistics -d FILE.db LOG...")
    return 0


REPORTS_DIR = FsPath(__file__).resolve().parents[2] / "reports"
BUNDLED = ("paper", "head-to-head", "suite", "suite-movingai")


@one_line
def _cmd_reproduce(args) -> int:
    from planbench.errors import SpecError
    from planbench.harness import load_spec, make_executor, run_campaign
    from planbench.registry import registry
    from planbench.cli.report_options import report_options
    from planbench.report import build_report

    if (args.which is None) == (args.spec is None):
        raise SpecError("planbench reproduce: name one bundled spec (" + ", ".join(BUNDLED) + ") or give --spec FILE"
                        + (", not both" if args.which else "; it runs the whole campaign, then writes its report"))
    spec_path = FsPath(args.spec) if args.spec else REPORTS_DIR / f"{args.which}.toml"
    if not spec_path.is_file():
        raise SpecError(f"{spec_path}: spec not found; run from a planbench checkout (pip install -e .) or pass --spec FILE")
    store = FsPath(args.store) if args.store else spec_path.with_suffix(".sqlite")
    _refuse_tune_store(str(store))
    out = FsPath(args.output) if args.output else spec_path.parent / spec_path.stem
    options = report_options(args)
    from planbench.writable import require_writable_dir

    require_writable_dir(out, "-o")
    reg = registry()
    executor = make_executor(args.workers, args.dask)
    spec = load_spec(spec_path, reg)
    s = run_campaign(spec, store, executor, reg, quiet=args.quiet, retry_failed=args.retry_failed)
    print("\n".join(s.lines(spec.name, str(spec_path))))
    build_report(store, out, spec.name, options=options)
    print(f"report written to {out}/ (report.md, index.html, figures/, tables/)")
    return 0


def add_commands(sub) -> None:
    """Register the campaign sub-commands on the ``planbench`` parser."""
    from planbench.cli.report_options import add_report_options

    s = sub.add_parser("run", help="run (or resume) a campaign spec into a SQLite store")
    s.add_argument("spec")
    s.add_argument("--store", help="SQLite file (default: the spec's name with .sqlite)")
    s.add_argument("--workers", type=workers, default=None, help="worker processes, >= 1 (default: one per core)")
    s.add_argument("--dask", metavar="ADDR", help="tcp://HOST:PORT of a Dask scheduler, or 'local' for an embedded cluster")
    s.add_argument("--serial", action="store_true",
                   help="run in this process, for debugging: no isolation, time_limit and memory_limit are NOT enforced "
                        "(a plugin's os._exit is the run's error; a hang or segfault stops the campaign)")
    s.add_argument("--quiet", action="store_true", help="no progress output")
    s.add_argument("--retry-failed", action="store_true",
                   help="also recompute stored runs that ended in error, timeout, crash, memory or an invalid path")
    s.add_argument("--tuned", metavar="TUNED.toml", help="apply tuned parameters (from `planbench tune`) to entries with the same label")
    s.set_defaults(func=_cmd_run)

    s = sub.add_parser("results", help="aggregate table per map and planner from a store")
    s.add_argument("store")
    s.add_argument("--campaign")
    s.add_argument("--csv", action="store_true", help="CSV on stdout")
    s.add_argument("--suite", action="store_true",
                   help="one row per experiment and planner over all its problems: gaps per problem, mean rank")
    s.set_defaults(func=_cmd_results)

    s = sub.add_parser("report", help="write report.md, index.html, figures and tables from a store")
    s.add_argument("store")
    s.add_argument("--campaign")
    s.add_argument("-o", "--output", required=True, help="output folder")
    s.add_argument("--base", metavar="BASE.sqlite", help="add a 'Since base' section: this store compared with BASE "
                                                         "per problem (as `planbench compare BASE STORE`)")
    add_report_options(s)
    s.set_defaults(func=_cmd_report)

    s = sub.add_parser("export", help="write a store as OMPL benchmark logs (one per problem) for ompl_benchmark_statistics")
    s.add_argument("format", choices=["ompl"])
    s.add_argument("store")
    s.add_argument("--campaign")
    s.add_argument("-o", "--output", required=True, help="log file (FILE.<map>.log per map, FILE.<map>.<problem>.log per problem, when there are several)")
    s.add_argument("--force", action="store_true", help="replace files in the way that an earlier export did not write")
    s.set_defaults(func=_cmd_export)

    s = sub.add_parser("reproduce", help="run a bundled spec (reports/NAME.toml) and write its report")
    s.add_argument("which", nargs="?", choices=BUNDLED,
                   help="the bundled spec to run, named on purpose (paper alone is 1560 runs); or --spec FILE")
    s.add_argument("--spec", help="another spec file instead of reports/NAME.toml")
    s.add_argument("--store", help="SQLite store (default: next to the spec)")
    s.add_argument("-o", "--output", help="output folder (default: reports/NAME/)")
    s.add_argument("--workers", type=workers, default=None)
    s.add_argument("--dask", metavar="ADDR")
    s.add_argument("--quiet", action="store_true")
    s.add_argument("--retry-failed", action="store_true", help="also recompute stored failed runs")
    add_report_options(s)
    s.set_defaults(func=_cmd_reproduce)
