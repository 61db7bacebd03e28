"""Report options shared by `planbench report` and `planbench reproduce`: figure formats, dpi, --force."""
from __future__ import annotations

import argparse

from planbench.report.output import FORMATS, ReportOptions, parse_formats


def add_report_options(parser: argparse.ArgumentParser) -> None:
    """--format png,svg,pdf (any of them, comma-separated), --dpi N, --force."""
    parser.add_argument("--format", default="png", metavar="FMT[,FMT]",
                        help=f"figure formats, comma-separated, from {','.join(FORMATS)} (default png; svg/pdf are vector)")
    parser.add_argument("--dpi", type=int, default=100, help="resolution of PNG figures (default 100)")
    parser.add_argument("--force", action="store_true",
                        help="write into a non-empty folder that holds no earlier report (its files are kept)")


def report_options(args: argparse.Namespace) -> ReportOptions:
    """The ReportOptions the command line asked for (a bad format or dpi is a ReportError: one line, exit 2)."""
    return ReportOptions(parse_formats(args.format), args.dpi, args.force)
