"""The ``planbench`` command line. Every PlanbenchError becomes one line on stderr and exit status 2."""
from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path as FsPath
from typing import Any, Sequence

import numpy as np

from planbench.errors import ParameterError, PlanbenchError, ProblemError

EXIT_USAGE = 2


class _Parser(argparse.ArgumentParser):
    """argparse that reports a usage error as one line, like every other planbench error."""

    def error(self, message: str):  # type: ignore[override]
        self.exit(EXIT_USAGE, f"planbench: error: {message} (see `{self.prog} --help`)\n")


def parse_cell(text: str, what: str) -> tuple[int, int]:
    """'X,Y' -> (x, y) cells, or a ProblemError showing the expected form."""
    parts = text.replace(" ", "").split(",")
    try:
        if len(parts) != 2:
            raise ValueError
        return int(parts[0]), int(parts[1])
    except ValueError:
        raise ProblemError(f"{what} {text!r} must be two whole numbers X,Y (x = column, y = row), e.g. 0,0") from None


def parse_params(items: Sequence[str] | None) -> dict[str, str]:
    """['k=v', ...] -> {'k': 'v'}; types are checked later against the planner's dataclass."""
    out: dict[str, str] = {}
    for item in items or ():
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise ParameterError(f"--param {item!r} must look like NAME=VALUE")
        out[key.strip()] = value.strip()
    return out


def _cmd_plugins(args) -> int:
    from planbench.core.interfaces import describe_params, first_doc_line
    from planbench.registry import registry

    reg = registry()
    for title, table in (("planners", reg.planners), ("smoothers", reg.smoothers)):
        print(f"{title}:")
        for name in sorted(table):
            cls = table[name]
            print(f"  {name:<12} {first_doc_line(cls)}  [{reg.origins.get(title[:-1] + ':' + name, '')}]")
            for pname, ptype, default, doc in describe_params(cls.Params):
                print(f"      {pname} ({ptype}) = {default!r}" + (f"  {doc}" if doc else ""))
    print("map formats:")
    for name in sorted(reg.formats):
        fmt = reg.formats[name]
        rw = "read/write" if fmt.writable else "read"
        print(f"  {name:<14} {' '.join(fmt.suffixes):<18} {rw:<10} {first_doc_line(type(fmt))}")
    print("metrics:")
    for name in sorted(reg.metrics):
        print(f"  {name:<14} {reg.metrics[name].doc}")
    for ep, err in sorted(reg.broken.items()):
        print(f"broken plugin {ep}: {err}", file=sys.stderr)
    return 0


def load_problem(map_file: str, start: str | None, goal: str | None, corner: str | None):
    """Read a map and build a Problem; a .scen file without --start/--goal uses its first line."""
    from planbench.core.model import Problem
    from planbench.formats import format_for, read_map
    from planbench.registry import registry

    formats = registry().formats
    grid = read_map(map_file, formats, diagonal=corner)
    if start is None or goal is None:
        scen = format_for(FsPath(map_file), formats).scenarios(FsPath(map_file))
        if not scen:
            raise ProblemError("--start X,Y and --goal X,Y are required for this map")
        s = scen[0]
        return Problem(grid, s.start, s.goal, optimum=s.optimum)
    return Problem(grid, parse_cell(start, "start"), parse_cell(goal, "goal"))


def _cmd_plan(args) -> int:
    from planbench.evaluate import run_once
    from planbench.oracle import require_reachable
    from planbench.registry import registry

    reg = registry()
    planner_cls = reg.planner(args.planner)
    planner = planner_cls.configure(parse_params(args.param))
    smoother_name = args.smoother or planner.default_smoother()
    if smoother_name == "none":
        smoother_name = None
    smoother = reg.smoother(smoother_name).configure(parse_params(args.smoother_param)) if smoother_name else None
    problem = load_problem(args.map, args.start, args.goal, args.corner)
    require_reachable(problem)
    out = run_once(planner, problem, reg.metrics, seed=args.seed, budget=args.budget, smoother=smoother)
    if args.plot:
        from planbench.plot import save_path_plot

        paths = []
        if out.path is not None:
            paths.append((args.planner, np.asarray(out.path, dtype=float) + 0.5))
        if out.smoothed and out.smoothed.get("path"):
            paths.append((f"{args.planner} + {smoother_name}", np.asarray(out.smoothed["path"], dtype=float) + 0.5))
        save_path_plot(args.plot, problem, paths, title=f"{args.planner} on {problem.label}: length {out.length:.3f}")
    if args.json:
        print(json.dumps(out.as_json()))
    else:
        print(f"planner {args.planner} on {problem.label} ({problem.map.diagonal}), seed {args.seed}")
        print(f"  status {out.status}, valid {out.valid}" + (f" ({out.reason})" if out.reason else ""))
        if out.valid:
            m = out.metrics
            print(f"  length {m['length']:.4f}, turns {m['turns']:.0f}, max curvature {m['max_curvature']:.3f}, "
                  f"min clearance {m['min_clearance']:.3f}")
        print(f"  iterations {out.iterations}, convergence generation {out.convergence_generation}, time {out.time_s * 1e3:.1f} ms")
        if out.smoothed:
            s = out.smoothed
            print(f"  smoothed by {s['smoother']}: valid {s['valid']}, length {s.get('length')}, max curvature {s.get('max_curvature')}")
    return 0 if out.status == "solved" else 1


def _cmd_check_map(args) -> int:
    import math

    from planbench.core.model import Problem
    from planbench.formats import read_map
    from planbench.oracle import optimum
    from planbench.registry import registry

    grid = read_map(args.map, registry().formats)
    print(f"map {grid.name}: {grid.width}x{grid.height}, obstacle ratio {grid.obstacle_ratio:.3f}, "
          f"free cells {int((~grid.occupied).sum())}, default corner rule {grid.diagonal}")
    if (args.start is None) != (args.goal is None):
        raise ProblemError("give both --start X,Y and --goal X,Y, or neither")
    if args.start is None:
        return 0
    start, goal = parse_cell(args.start, "start"), parse_cell(args.goal, "goal")
    for rule in ("cut", "no-cut"):
        best = optimum(Problem(grid.with_diagonal(rule), start, goal))
        state = f"reachable, optimum {best:.6f}" if math.isfinite(best) else "UNREACHABLE"
        print(f"  {rule:<7} {start} -> {goal}: {state}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="planbench", description="Compare path planners on grid maps, reproducibly.")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    s = sub.add_parser("plugins", help="list planners, smoothers, map formats and metrics")
    s.set_defaults(func=_cmd_plugins)

    s = sub.add_parser("plan", help="plan one problem and print the refereed result")
    s.add_argument("map")
    s.add_argument("--start", help="X,Y cell (x = column, y = row, 0,0 = first row of the file)")
    s.add_argument("--goal", help="X,Y cell")
    s.add_argument("--planner", required=True)
    s.add_argument("--param", action="append", metavar="K=V", help="planner parameter (repeatable)")
    s.add_argument("--seed", type=int, default=0)
    s.add_argument("--budget", type=float, default=None, help="time budget in seconds")
    s.add_argument("--corner", choices=("cut", "no-cut"), default=None, help="corner-cutting rule (default: the map's)")
    s.add_argument("--smoother", help="smoother to apply ('none' to skip a planner's default, e.g. NMS-EACO's bezier)")
    s.add_argument("--smoother-param", action="append", metavar="K=V")
    s.add_argument("--json", action="store_true", help="print one JSON object")
    s.add_argument("--plot", metavar="FILE.png")
    s.set_defaults(func=_cmd_plan)

    s = sub.add_parser("check-map", help="size, obstacle ratio, reachability and optimum for both corner rules")
    s.add_argument("map")
    s.add_argument("--start")
    s.add_argument("--goal")
    s.set_defaults(func=_cmd_check_map)

    from planbench import cli_campaign, cli_tune

    cli_campaign.add_commands(sub)
    cli_tune.add_commands(sub)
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


if __name__ == "__main__":
    sys.exit(main())
