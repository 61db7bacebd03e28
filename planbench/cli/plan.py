"""`planbench plan` and `planbench check-map`: one problem, planned in a sandbox and refereed here."""
from __future__ import annotations

import math
import sys
from pathlib import Path as FsPath

from planbench.cli.args import (heading_radians, mebibytes, one_line, parse_cell, parse_params, positive_seconds,
                                robot_radius_cells, run_seed, strict_json, time_limit_seconds)
from planbench.deadline import CLOCKS
from planbench.errors import PlanbenchError, ProblemError

DEFAULT_TIME_LIMIT = 300.0
CHECK_TIME_LIMIT = 60.0


def load_problem(map_file: str, start: str | None, goal: str | None, corner: str | None, read_limit: float | None = None,
                 robot_radius: float = 0.0, start_heading: float | None = None, goal_heading: float | None = None):
    """Read a map (within ``read_limit`` seconds) and build a Problem for a disc robot of ``robot_radius`` cells
    (0 = a point, as in a campaign); a .scen file without --start/--goal uses its first line."""
    from planbench.core.model import Problem
    from planbench.formats import format_for, read_map
    from planbench.registry import registry

    formats = registry().formats
    grid = read_map(map_file, formats, diagonal=corner, time_limit=read_limit)
    if (start is None) != (goal is None):
        raise ProblemError("give both --start X,Y and --goal X,Y, or neither (a .scen file then plans its first line)")
    if start is None or goal is None:
        scen = format_for(FsPath(map_file), formats).scenarios(FsPath(map_file))
        if not scen:
            raise ProblemError("--start X,Y and --goal X,Y are required for this map")
        s = scen[0]
        # the scenario's optimum is a point robot's: a disc robot's is computed on the inflated map
        return Problem(grid, s.start, s.goal, start_heading, goal_heading,
                       optimum=s.optimum if robot_radius == 0 else None, robot_radius=robot_radius)
    return Problem(grid, parse_cell(start, "start"), parse_cell(goal, "goal"), start_heading, goal_heading,
                   robot_radius=robot_radius)


def _plan_in_sandbox(args, reg, problem, smoother_name):
    """Run the plan in a sandboxed child with a time limit, then referee and measure it here."""
    from planbench.evaluate import RunOutcome
    from planbench.harness.campaign import referee_again
    from planbench.harness.sandbox import Sandbox, plugin_fingerprint
    from planbench.harness.tasks import Task, pack

    grid = problem.map
    task = Task(
        key="plan", campaign="plan", experiment="plan", map_name=grid.name, problem_name=problem.label, shape=grid.occupied.shape,
        occupied=pack(grid), diagonal=grid.diagonal, start=problem.start, goal=problem.goal, planner=args.planner,
        label=args.planner, params=parse_params(args.param), smoother=smoother_name,
        smoother_params=parse_params(args.smoother_param), seed=args.seed, budget=args.budget, time_limit=args.time_limit,
        optimum=problem.optimum if problem.optimum is not None else math.nan, start_heading=problem.start_heading,
        goal_heading=problem.goal_heading, memory_limit=args.memory_limit, robot_radius=problem.robot_radius,
        budget_clock=args.budget_clock,
    )
    from planbench.harness.campaign import close_metric_sandbox

    box = Sandbox(plugin_fingerprint(reg))
    try:
        record = box.execute(task)
        sys.stderr.write(box.last_output)  # what the plugin printed, kept off stdout
    finally:
        box.close()
    if record.get("outcome") is None:
        reason = record.get("reason") or record.get("error", "")
        return RunOutcome(record.get("status", "error"), False, reason)
    try:
        referee_again(task, record, reg.metrics)
    finally:
        close_metric_sandbox()
    return record["outcome"]


@one_line
def _cmd_plan(args) -> int:
    import numpy as np

    from planbench.oracle import require_reachable
    from planbench.processes import stdout_to_stderr
    from planbench.registry import registry

    reg = registry()
    planner_cls = reg.planner(args.planner)
    with stdout_to_stderr():
        planner = planner_cls.configure(parse_params(args.param))
        smoother_name = args.smoother or planner.default_smoother()
        if smoother_name == "none":
            smoother_name = None
        if smoother_name:
            reg.smoother(smoother_name).configure(parse_params(args.smoother_param))
    problem = load_problem(args.map, args.start, args.goal, args.corner, read_limit=args.time_limit,
                           robot_radius=args.robot_radius, start_heading=args.start_heading, goal_heading=args.goal_heading)
    require_reachable(problem)
    if args.plot:
        check_plot_target(args.plot)
    from planbench.cli.firstrun import note_compiling

    note_compiling()
    out = _plan_in_sandbox(args, reg, problem, smoother_name)
    if args.plot:
        from planbench.plot import save_path_plot

        paths = []
        if out.path is not None:
            paths.append((args.planner, np.asarray(out.path, dtype=float) + 0.5))
        if out.smoothed and out.smoothed.get("path"):
            paths.append((f"{args.planner} + {smoother_name}", np.asarray(out.smoothed["path"], dtype=float) + 0.5))
        save_path_plot(args.plot, problem, paths, title=f"{args.planner} on {problem.label}: length {out.length:.3f}")
    if args.json:
        from planbench.visibility import continuous_optimum

        print(strict_json({**out.as_json(), "continuous_optimum": continuous_optimum(problem)}))
    else:
        robot = f", robot radius {problem.robot_radius:g}" if problem.robot_radius > 0 else ""
        print(f"planner {args.planner} on {problem.label} ({problem.map.diagonal}{robot}), seed {args.seed}")
        print(f"  status {out.status}, valid {out.valid}" + (f" ({out.reason})" if out.reason else ""))
        if out.valid:
            m = out.metrics
            print(f"  length {_num(m.get('length'), 4)}, turns {_num(m.get('turns'), 0)}, "
                  f"max curvature {_num(m.get('max_curvature'), 3)}, min clearance {_num(m.get('min_clearance'), 3)}")
        print(f"  iterations {out.iterations}, convergence generation {_num(out.convergence_generation, 0)}, "
              f"time {out.time_s * 1e3:.1f} ms (CPU {_num(out.cpu_s * 1e3, 1)} ms, peak {_num(out.peak_rss_mb, 0)} MB"
              + (f", expanded {out.expanded})" if out.expanded is not None else ")"))
        if out.smoothed:
            s = out.smoothed
            print(f"  smoothed by {s['smoother']}: valid {s['valid']}, length {_num(s.get('length'), 4)}, "
                  f"max curvature {_num(s.get('max_curvature'), 3)}"
                  + (f" ({s['reason']})" if not s.get("valid") and s.get("reason") else ""))
    return 0 if out.status == "solved" and out.valid else 1


def _num(v, digits: int) -> str:
    """A metric rounded for reading: fixed decimals, 'inf'/'n/a' for an infinite or missing value."""
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "n/a"
    if math.isinf(v):
        return "inf" if v > 0 else "-inf"
    return f"{v:.{digits}f}"


PLOT_SUFFIXES = (".png", ".svg", ".pdf", ".jpg", ".jpeg")


def check_plot_target(target: str) -> None:
    """Refuse a plot file whose folder is missing or whose suffix matplotlib cannot write, before planning."""
    p = FsPath(target)
    if p.suffix.lower() not in PLOT_SUFFIXES:
        raise PlanbenchError(f"--plot {target!r}: the file name must end in one of {', '.join(PLOT_SUFFIXES)}")
    if not p.parent.is_dir():
        raise PlanbenchError(f"--plot {target!r}: folder {str(p.parent)!r} does not exist")
    from planbench.writable import require_writable_file

    require_writable_file(p, "--plot")


@one_line
def _cmd_check_map(args) -> int:
    from planbench.core.model import Problem
    from planbench.formats import read_map
    from planbench.oracle import optimum
    from planbench.registry import registry
    from planbench.visibility import continuous_optimum

    grid = read_map(args.map, registry().formats, time_limit=args.time_limit)
    print(f"map {grid.name}: {grid.width}x{grid.height}, obstacle ratio {grid.obstacle_ratio:.3f}, "
          f"free cells {int((~grid.occupied).sum())}, default corner rule {grid.diagonal}")
    if (args.start is None) != (args.goal is None):
        raise ProblemError("give both --start X,Y and --goal X,Y, or neither")
    if args.start is None:
        from planbench.formats import format_for
        from planbench.scenario_reach import reach_lines, scenario_reach

        lines = format_for(FsPath(args.map), registry().formats).scenarios(FsPath(args.map))
        if lines:  # a scenario file: which of its problems the robot can do
            reach = scenario_reach(grid, lines, args.robot_radius)
            print("\n".join(reach_lines(FsPath(args.map).name, grid, reach, args.robot_radius)))
        return 0
    start, goal = parse_cell(args.start, "start"), parse_cell(args.goal, "goal")
    robot = f" (robot radius {args.robot_radius:g})" if args.robot_radius > 0 else ""
    for rule in ("cut", "no-cut"):
        problem = Problem(grid.with_diagonal(rule), start, goal, robot_radius=args.robot_radius)
        best = optimum(problem)  # inf: cannot fit
        state = f"reachable, optimum {best:.6f}" if math.isfinite(best) else "UNREACHABLE"
        if math.isfinite(best):
            state += f", continuous optimum {continuous_optimum(problem, best):.6f}"
        print(f"  {rule:<7} {start} -> {goal}{robot}: {state}")
    return 0


def add_commands(sub) -> None:
    """Register `plan` and `check-map` on the ``planbench`` parser."""
    s = sub.add_parser("plan", help="plan one problem and print the refereed result")
    s.add_argument("map")
    s.add_argument("--start", help="X,Y cell (x = column, y = row, 0,0 = first row of the file)")
    s.add_argument("--goal", help="X,Y cell")
    s.add_argument("--planner", required=True)
    s.add_argument("--param", action="append", metavar="K=V", help="planner parameter (repeatable)")
    s.add_argument("--seed", type=run_seed, default=0, help="run seed, 0..2**63-1")
    s.add_argument("--budget", type=positive_seconds, default=None,
                   help="time budget in seconds (the planner stops when it is spent), on --budget-clock")
    s.add_argument("--budget-clock", choices=CLOCKS, default="cpu",
                   help="what the budget counts: CPU seconds of the planning process (default) or wall-clock seconds")
    s.add_argument("--time-limit", type=time_limit_seconds, default=DEFAULT_TIME_LIMIT,
                   help=f"seconds after which the planner's process and every process it started are killed "
                        f"(default {DEFAULT_TIME_LIMIT:g}, at most 1e6)")
    s.add_argument("--memory-limit", type=mebibytes, default=None, metavar="MIB",
                   help="MiB of memory the planner may allocate (a run over it ends with status 'memory')")
    s.add_argument("--corner", choices=("cut", "no-cut"), default=None, help="corner-cutting rule (default: the map's)")
    s.add_argument("--smoother", help="smoother to apply ('none' to skip a planner's default, e.g. NMS-EACO's bezier)")
    s.add_argument("--smoother-param", action="append", metavar="K=V")
    s.add_argument("--robot-radius", type=robot_radius_cells, default=0.0, metavar="CELLS",
                   help="a disc robot of this radius: the path must keep this clearance, as a campaign's robot_radius (default 0, a point)")
    s.add_argument("--start-heading", type=heading_radians, default=None, metavar="RAD",
                   help="start yaw in radians (screen axes, y down), for kinematic planners")
    s.add_argument("--goal-heading", type=heading_radians, default=None, metavar="RAD", help="goal yaw in radians")
    s.add_argument("--json", action="store_true", help="print one JSON object")
    s.add_argument("--plot", metavar="FILE.png")
    s.set_defaults(func=_cmd_plan, leave_at_once=True)

    s = sub.add_parser("check-map", help="size, obstacle ratio, reachability and optimum for both corner rules")
    s.add_argument("map")
    s.add_argument("--time-limit", type=time_limit_seconds, default=CHECK_TIME_LIMIT,
                   help=f"seconds the map's format plugin may take to read it (default {CHECK_TIME_LIMIT:g})")
    s.add_argument("--start")
    s.add_argument("--goal")
    s.add_argument("--robot-radius", type=robot_radius_cells, default=0.0, metavar="CELLS",
                   help="reachability and optimum for a disc robot of this radius (default 0, a point)")
    s.set_defaults(func=_cmd_check_map, leave_at_once=True)
