"""``planbench explore``: browse a store in a web browser (read-only), or write it as offline pages."""
from __future__ import annotations

import argparse

from planbench.cli.args import Parser


def _port(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a port number") from None
    if not 0 <= v <= 65535:
        raise argparse.ArgumentTypeError(f"{v} is not a port number (0-65535; 0 picks a free one)")
    return v


def add_command(sub) -> None:
    p: Parser = sub.add_parser("explore", help="browse a result store in a web browser (read-only), or export it offline",
                               description="Serve an interactive explorer over a result store (opened read-only): the "
                                           "campaign overview, each problem's paths, each experiment's statistics, the "
                                           "failures. The URL holds the view, so a link opens the same view.")
    p.add_argument("store", help="the .sqlite result store a campaign wrote")
    p.add_argument("new", nargs="?", metavar="NEW", help="a second store: compare STORE (the base) with NEW per problem")
    p.add_argument("--host", default="127.0.0.1", help="address to listen on (default 127.0.0.1: this machine only)")
    p.add_argument("--port", type=_port, default=8050, help="port (default 8050; 0 picks a free one)")
    p.add_argument("--export", metavar="DIR", help="write the views as offline pages into DIR instead of serving")
    p.set_defaults(func=cmd_explore)


def cmd_explore(args) -> int:
    import time

    from planbench.explore.data import open_store

    t0 = time.perf_counter()
    if args.new:
        return _compare(args)
    data = open_store(args.store)
    if args.export:
        from planbench.explore.export import export_site

        index = export_site(data, args.export)
        print(f"planbench explore: wrote {index} (open it in a browser; works offline)")
        return 0
    from planbench.explore.app import build_app
    from planbench.explore.server import serve

    app = build_app(data)
    print(f"planbench explore: {args.store}: {len(data.runs)} runs, {sum(map(len, data.problems.values()))} problems, "
          f"opened in {time.perf_counter() - t0:.2f} s", flush=True)
    return serve(app, args.host, args.port)


def _compare(args) -> int:
    """`planbench explore BASE NEW`: the compare view (planbench.explore.compare); served only."""
    from planbench.errors import PlanbenchError
    from planbench.explore.compare import build_compare_app, open_compare
    from planbench.explore.server import serve

    if args.export:
        raise PlanbenchError("explore BASE NEW: --export writes one store's pages; serve the compare view instead")
    data = open_compare(args.store, args.new)
    print(f"planbench explore: {args.store} vs {args.new}: {len(data.matching.pairs)} matched entries", flush=True)
    return serve(build_compare_app(data), args.host, args.port)
