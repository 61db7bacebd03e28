"""`planbench new-plugin NAME -o DIR`: write a ready plugin distribution (see planbench.scaffold)."""
from __future__ import annotations

import argparse
from pathlib import Path as FsPath


def cmd_new_plugin(args: argparse.Namespace) -> int:
    from planbench.registry import registry
    from planbench.scaffold import PluginNames, write_plugin

    from planbench.writable import require_writable_dir

    names = PluginNames.of(args.name, args.kind)
    out = args.output or names.distribution
    require_writable_dir(out, "-o")
    taken = registry().planners if args.kind == "planner" else registry().smoothers
    files = write_plugin(args.name, out, set(taken), kind=args.kind)
    shown = str(FsPath(out))  # 'x/' and 'x' alike: no 'x//' in what we print
    print(f"wrote {names.distribution} to {shown}/: " + ", ".join(str(f.relative_to(out)) for f in files))
    print(f"next: pip install -e {out} && planbench plugins {args.name} && pytest {out}")
    return 0


def add_command(sub) -> None:
    """Register `new-plugin` on the ``planbench`` parser."""
    s = sub.add_parser("new-plugin", help="write a ready planner or smoother plugin distribution (pyproject, code, README, test)")
    s.add_argument("name", help="plugin name, lower-case words joined by '-', e.g. my-planner")
    s.add_argument("--kind", choices=("planner", "smoother"), default="planner",
                   help="what the plugin registers (default: planner)")
    s.add_argument("-o", "--output", help="folder to create (default: planbench-NAME)")
    s.set_defaults(func=cmd_new_plugin)
