"""The ``planbench`` command line: one module per command group; every PlanbenchError is one line and exit 2.

Command modules import their heavy dependencies inside the command functions, so building the parser
(and ``--help``) stays cheap.
"""
from __future__ import annotations

import os
import sys
from typing import NoReturn, Sequence

from planbench.cli.args import (EXIT_USAGE, Parser, parse_cell, parse_params, positive_seconds, run_seed,
                                strict_json)
from planbench.errors import PlanbenchError

__all__ = ["EXIT_USAGE", "build_parser", "main", "program", "parse_cell", "parse_params", "positive_seconds", "run_seed",
           "strict_json"]


def build_parser() -> Parser:
    """The full ``planbench`` parser, commands in the order `--help` lists them."""
    from planbench.cli import campaign, compare, explore, generate, new_plugin, plan, plugins, tune

    p = Parser(prog="planbench", description="Compare path planners on grid maps, reproducibly.")
    sub = p.add_subparsers(dest="command", required=True, parser_class=Parser)
    plugins.add_command(sub)
    new_plugin.add_command(sub)
    plan.add_commands(sub)
    campaign.add_commands(sub)
    generate.add_command(sub)
    tune.add_commands(sub)
    compare.add_command(sub)
    explore.add_command(sub)
    return p


def main(argv: Sequence[str] | None = None, *, leave_at_once: bool = False) -> int:
    """Run one command; its exit status. ``leave_at_once`` (the installed program only) ends the process right after
    a command that may skip the interpreter's teardown (see _leave)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    code = _run(args)
    if leave_at_once and getattr(args, "leave_at_once", False):
        _leave(code)
    return code


def program() -> NoReturn:
    """The ``planbench`` executable (and ``python -m planbench.cli``)."""
    sys.exit(main(leave_at_once=True))


def _leave(code: int) -> NoReturn:
    """Flush and end the process without tearing the interpreter down. Tearing down numba's compiler state costs
    about 0.3 s CPU, a tenth of a `plan`; the commands that opt in (``leave_at_once`` in their defaults) have closed
    their sandboxes and files before they return, and no thread of theirs is left."""
    from planbench.processes import flush_std

    flush_std()
    os._exit(code)


def _run(args) -> int:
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
