"""``planbench compare``: did a change make a planner better? Paired per problem, between two stores or two entries."""
from __future__ import annotations

import argparse
import sys

from planbench.cli.args import one_line, real_number

EXIT_REGRESSED = 1


def add_command(sub) -> None:
    p = sub.add_parser(
        "compare", help="compare two stores (base, new) or two entries of one store, paired per problem",
        description="Match entries by label (else planner name), problems by map content, corner rule, start, goal and "
                    "robot, runs by seed; per entry and metric a Wilcoxon signed-rank test over problems (Holm-corrected), "
                    "the Hodges-Lehmann shift with its confidence interval, McNemar's mid-p test for success, and a "
                    "verdict: improved, regressed or no significant change. Exit 1 with --fail-on-regression when "
                    "anything regressed significantly.")
    p.add_argument("stores", nargs="+", metavar="STORE", help="BASE.sqlite NEW.sqlite, or one store with --a and --b")
    p.add_argument("--a", metavar="LABEL", help="with one store: the base entry")
    p.add_argument("--b", metavar="LABEL", help="with one store: the new entry")
    p.add_argument("--experiment", metavar="E", help="only this experiment")
    p.add_argument("--planner", action="append", default=[], metavar="LABEL",
                   help="only this entry (label or planner name; repeat for several)")
    p.add_argument("--metric", action="append", metavar="M[,M]",
                   help="metrics, comma-separated or repeated: final_length, gap, success, turns, expanded, cpu_time, "
                        "memory (default: every one both stores recorded)")
    p.add_argument("--alpha", type=real_number("(a probability)", above=0, at_most=0.5), default=0.05,
                   help="significance level after Holm's correction, in (0, 0.5] (default 0.05)")
    p.add_argument("--fail-on-regression", action="store_true", help="exit 1 when any metric regressed significantly")
    fmt = p.add_mutually_exclusive_group()
    fmt.add_argument("--csv", action="store_true", help="CSV on stdout, one row per entry and metric")
    fmt.add_argument("--markdown", action="store_true", help="Markdown for a pull-request comment (verdict line first)")
    fmt.add_argument("--per-problem", action="store_true",
                     help="CSV of the paired values themselves: one row per entry, problem and metric (base, new, change)")
    p.set_defaults(func=cmd_compare)


def _metrics(args, available: list[str]) -> list[str]:
    from planbench.compare.matching import METRIC_ALIASES, METRICS
    from planbench.errors import PlanbenchError

    if not args.metric:
        return available
    asked = [m.strip() for text in args.metric for m in text.split(",") if m.strip()]
    out = []
    for m in asked:
        name = METRIC_ALIASES.get(m, m)
        if name not in METRICS:
            raise PlanbenchError(f"--metric {m!r} is not one of {', '.join(METRICS)}")
        if name not in available:
            raise PlanbenchError(f"--metric {m!r}: the stores do not record it (they have {', '.join(available)})")
        out.append(name)
    return list(dict.fromkeys(out))


@one_line
def cmd_compare(args: argparse.Namespace) -> int:
    from planbench.compare.matching import available_metrics, load_side, match, match_entries
    from planbench.compare.output import markdown, per_problem_csv, terminal, to_csv
    from planbench.compare.verdicts import compare_matching, regressions
    from planbench.errors import PlanbenchError

    one = len(args.stores) == 1
    if len(args.stores) > 2:
        raise PlanbenchError("compare takes BASE.sqlite NEW.sqlite, or one store with --a LABEL --b LABEL")
    if one != bool(args.a and args.b) or (not one and (args.a or args.b)):
        raise PlanbenchError("compare: give two stores (BASE NEW), or one store with both --a LABEL and --b LABEL")
    base = load_side(args.stores[0])
    new = base if one else load_side(args.stores[1])
    metrics = _metrics(args, available_metrics(base, new))
    if one:
        matching = match_entries(base, args.a, args.b, metrics, args.experiment)
    else:
        matching = match(base, new, metrics, args.experiment, tuple(args.planner))
    if not matching.pairs:
        raise PlanbenchError("compare: the stores have no entry in common (entries match by label, else planner name)"
                             + (f"; {matching.notes[0]}" if matching.notes else ""))
    results = compare_matching(matching, metrics, args.alpha)
    if not results:  # nothing paired: a CI gate must not pass on it
        notes = matching.notes + [n for p in matching.pairs for n in p.notes]
        raise PlanbenchError("compare: no problem is in both stores with a result on both sides"
                             + (f" ({notes[0]})" if notes else ""))
    if args.per_problem:
        sys.stdout.write(per_problem_csv(matching, metrics))
    elif args.csv:
        sys.stdout.write(to_csv(results))
    else:
        print(markdown(results, matching, base, new) if args.markdown else terminal(results, matching, base, new))
    return EXIT_REGRESSED if args.fail_on_regression and regressions(results) else 0
