"""A campaign as OMPL benchmark logs, so ``ompl_benchmark_statistics`` builds a Planner Arena database.

OMPL's parser reads one experiment per file, so a campaign becomes one log per map: ``-o FILE.log``
is used as is for a single map and as ``FILE.<map>.log`` for several. Each (experiment, label) on a
map is a planner block; run properties use OMPL's names where one exists (``solved``, ``time``,
``solution length``, ``correct solution``, ``simplified solution length``) and planbench's metrics
otherwise. A map entry of several problems (a .scen selection, a generated family) stays one log, its
runs told apart by the ``problem`` property and each run's ``gap to optimum`` taken to its own problem. Progress rows carry ``time REAL``, ``best cost REAL`` and ``iterations INTEGER``: OMPL
planners record a clock per iteration; ACO records none per generation, so its generations are
placed evenly over the run's time (the generation is kept exactly in ``iterations``).
"""
from __future__ import annotations

import math
import os
import platform
import re
import tempfile
from dataclasses import dataclass
from pathlib import Path as FsPath

import pandas as pd

from planbench.errors import ReportError
from planbench.harness.results import load_runs, problem_ids, run_history

STATUSES = ("solved", "failed", "timeout", "error", "crashed", "invalid", "memory")  # appended only: indices stay
HEADER = "planbench version"  # the first line of every log written here: a file without it is not ours to replace
RUN_PROPERTIES = (  # (name in the log, type, column or function of the run row)
    ("time", "REAL", "time_s"),
    ("solved", "BOOLEAN", lambda r: int(r.status == "solved")),
    ("correct solution", "BOOLEAN", lambda r: int(bool(r.valid))),
    ("status", "ENUM", lambda r: STATUSES.index(r.status) if r.status in STATUSES else None),
    ("solution length", "REAL", "length"),
    ("best cost", "REAL", "length"),
    ("turns", "INTEGER", "turns"),
    ("max curvature", "REAL", "max_curvature"),
    ("min clearance", "REAL", "min_clearance"),
    ("convergence generation", "REAL", "convergence_generation"),
    ("iterations", "INTEGER", "iterations"),
    ("gap to optimum", "REAL", lambda r: 100.0 * (r.length - r.optimum) / r.optimum if _finite(r.length) and _finite(r.optimum) and r.optimum > 0 else None),
    ("simplified solution length", "REAL", "smoothed_length"),
    ("simplified max curvature", "REAL", "smoothed_max_curvature"),
    ("seed", "INTEGER", "seed"),
    ("problem", "INTEGER", "problem_index"),  # which of the map entry's problems (0, 1, ... in spec order)
)
PROGRESS_PROPERTIES = (("time", "REAL"), ("best cost", "REAL"), ("iterations", "INTEGER"))


def _finite(v) -> bool:
    return v is not None and isinstance(v, (int, float)) and math.isfinite(v)


def _value(v, kind: str) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return ""
    if kind in ("INTEGER", "BOOLEAN", "ENUM"):
        return str(int(round(float(v))))
    return repr(float(v))


def progress_samples(row) -> list[tuple[float, float | None, int]]:
    """(time, best cost so far, iteration) at the first iteration and wherever the best changes, plus the last."""
    hist, times = run_history(row.history, row.history_time, row.time_s)
    out: list[tuple[float, float | None, int]] = []
    best = math.inf
    last_t = -1.0
    for i, v in enumerate(hist):
        improved = math.isfinite(v) and v < best
        if improved:
            best = float(v)
        if not (i == 0 or improved or i == len(hist) - 1):
            continue
        t = float(times[i])
        if t <= last_t:  # the database keys progress by (run, time)
            t = math.nextafter(last_t, math.inf)
        last_t = t
        out.append((t, best if math.isfinite(best) else None, i + 1))
    return out


@dataclass(frozen=True)
class Exported:
    path: FsPath
    map: str
    planners: int
    runs: int


def _safe(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.+-]+", "_", name).strip("_") or "map"


def _block(name: str, settings: dict, runs: pd.DataFrame) -> list[str]:
    lines = [name, f"{len(settings)} common properties"]
    lines += [f"{k} = {v}" for k, v in settings.items()]
    lines.append(f"{len(RUN_PROPERTIES)} properties for each run")
    lines += [f"{p} {t}" for p, t, _ in RUN_PROPERTIES]
    lines.append(f"{len(runs)} runs")
    for r in runs.itertuples():
        vals = [_value(src(r) if callable(src) else getattr(r, src), t) for _, t, src in RUN_PROPERTIES]
        lines.append("".join(v + "; " for v in vals))
    lines.append(f"{len(PROGRESS_PROPERTIES)} progress properties for each run")
    lines += [f"{p} {t}" for p, t in PROGRESS_PROPERTIES]
    lines.append(f"{len(runs)} runs")
    for r in runs.itertuples():
        lines.append("".join(f"{_value(t, 'REAL')},{_value(c, 'REAL')},{i},;" for t, c, i in progress_samples(r)))
    lines.append(".")
    return lines


def write_ompl_logs(store: str | FsPath, output: str | FsPath, campaign: str | None = None,
                    force: bool = False) -> list[Exported]:
    """Write one OMPL benchmark log per map of the campaign; returns what was written. A file in the way that an
    earlier export did not write is refused unless ``force``, before any log is written; each log is written whole."""
    runs = load_runs(store, campaign)
    out = FsPath(output)
    maps = list(dict.fromkeys(runs["map"]))
    several = len(maps) > 1
    written = []
    for m in maps:
        mr = runs[runs["map"] == m]
        pids = problem_ids(mr)
        mr = mr.assign(problem_index=pd.Categorical(pids, categories=list(dict.fromkeys(pids))).codes)
        blocks = list(mr.groupby(["experiment", "label"], sort=False))
        multi_exp = mr["experiment"].nunique() > 1
        first = mr.iloc[0]
        budgets = [b for b in mr["budget"] if _finite(b)]
        problems = int(mr["problem_index"].max()) + 1
        setup = [
            f"planbench campaign {first.campaign}, map {m} ({', '.join(dict.fromkeys(mr['corner']))} corner rule)",
            f"start ({first.start_x},{first.start_y}) goal ({first.goal_x},{first.goal_y}) optimum {first.optimum}"
            if problems == 1 else f"{problems} problems (run property 'problem'), optima {mr['optimum'].min()} to "
                                  f"{mr['optimum'].max()}",
        ]
        lines = [
            "planbench version 0.1.0",
            f"Experiment {_safe(m)}",
            f"Running on {_safe(platform.node())}",
            "Starting at 1970-01-01 00:00:00",  # fixed, so a log is a function of the store alone
            "<<<|", *setup, "|>>>",
            f"{int(first.seed) if _finite(first.seed) else 0} is the random seed",
            f"{max(budgets) if budgets else 0.0} seconds per run",
            "0 MB per run",
            f"{int(mr.groupby(['experiment', 'label']).size().max())} runs per planner",
            f"{float(mr['wall_s'].fillna(mr['time_s']).fillna(0).sum())} seconds spent to collect the data",
            "1 enum type",
            "status|" + "|".join(STATUSES),
            f"{len(blocks)} planners",
        ]
        for (exp, label), br in blocks:
            planner = br.iloc[0].planner
            name = f"{exp}/{label}" if multi_exp else str(label)
            settings = {"planner": planner, "params": br.iloc[0].params, "smoother": br.iloc[0].smoother or "none"}
            lines += _block(name, settings, br)
        path = out.with_name(f"{out.stem}.{_safe(m)}{out.suffix or '.log'}") if several else out
        written.append((Exported(path, m, len(blocks), len(mr)), lines))
    for e, _ in written:
        _may_replace(e.path, force)
    for e, lines in written:
        _write_whole(e.path, "\n".join(lines) + "\n")
    return [e for e, _ in written]


def _may_replace(path: FsPath, force: bool) -> None:
    """Refuse to overwrite a file that is not a log this command wrote (or a folder, or a link) unless ``force``."""
    if path.is_dir() or path.is_symlink():
        raise ReportError(f"{path}: is a {'folder' if path.is_dir() else 'symbolic link'}; give a log file name")
    if not path.exists() or force:
        return
    try:
        with open(path, "rb") as fh:
            ours = fh.read(len(HEADER)).decode("ascii", "replace") == HEADER
    except OSError:
        ours = False
    if not ours:
        raise ReportError(f"{path}: exists and is not an OMPL log planbench wrote; choose another -o name or pass --force")


def _write_whole(path: FsPath, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file beside it, so a full disk never leaves half a log."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
