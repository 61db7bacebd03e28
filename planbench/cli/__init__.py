"""The ``planbench`` command line: one module per command group; every PlanbenchError is one line and exit 2.

Command modules import their heavy dependencies inside the command functions, so building the parser
(and ``--help``) stays cheap.
"""
from __future__ import annotations

import os
import sys
from typing import Sequence

from planbench.cli.args import (EXIT_USAGE, Parser, parse_cell, parse_params, positive_seconds, run_seed,
                                strict_json)
from planbench.errors import PlanbenchError

__all__ = ["EXIT_USAGE", "build_parser", "main", "parse_cell", "parse_params", "positive_seconds", "run_seed",
           "strict_json"]


def build_parser() -> Parser:
    """The full ``planbench`` parser, commands in the order `--help` lists them."""
    from planbench.cli import campaign, explore, generate, new_plugin, plan, plugins, tune

    p = Parser(prog="planbench", description="Compare path planners on grid maps, reproducibly.")
    sub = p.add_subparsers(dest="command", required=True, parser_class=Parser)
    plugins.add_command(sub)
    new_plugin.add_command(sub)
    plan.add_commands(sub)
    campaign.add_commands(sub)
    generate.add_command(sub)
    tune.add_commands(sub)
    explore.add_command(sub)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except PlanbenchError as exc:
        print(f"planbench: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("planbench: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # The reader went away (`planbench ... | head`): not an error of ours; keep Python from
        # complaining again when it flushes stdout at exit.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except Exception as exc:
        if os.environ.get("PLANBENCH_DEBUG"):
            raise
        print(f"planbench: internal error: {type(exc).__name__}: {exc} (set PLANBENCH_DEBUG=1 for a traceback)", file=sys.stderr)
        return 1
