"""Report options shared by `planbench report` and `planbench reproduce`: figure formats, dpi, --force."""
from __future__ import annotations

import argparse

# The figure formats, repeated so that `--help` imports no report code (a test checks them against
# planbench.report.output.FORMATS).
FORMATS = ("png", "svg", "pdf")


def add_report_options(parser: argparse.ArgumentParser) -> None:
    """--format png,svg,pdf (any of them, comma-separated), --dpi N, --force."""
    parser.add_argument("--format", action="append", metavar="FMT[,FMT]",
                        help=f"figure formats from {','.join(FORMATS)}, comma-separated or repeated (default png; svg and "
                             "pdf are vector; index.html shows png, else svg)")
    parser.add_argument("--dpi", type=int, default=100, help="resolution of PNG figures (default 100)")
    parser.add_argument("--show", action="append", metavar="PROBLEM", default=[],
                        help="the problem a multi-problem entry's figures show (e.g. maze-41-2#1; repeat per entry; "
                             "default: the longest problem every planner solved, or the spec's `show`)")
    parser.add_argument("--force", action="store_true",
                        help="write into a non-empty folder that holds no earlier report (its files are kept)")


def report_options(args: argparse.Namespace):
    """The ReportOptions the command line asked for (a bad format or dpi is a ReportError: one line, exit 2)."""
    from planbench.report.output import ReportOptions, parse_formats

    formats = tuple(f for text in (args.format or ["png"]) for f in parse_formats(text))
    return ReportOptions(formats, args.dpi, args.force, tuple(getattr(args, "show", None) or ()))
