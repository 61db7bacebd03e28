"""A campaign as OMPL benchmark logs, so ``ompl_benchmark_statistics`` builds a Planner Arena database.

A Planner Arena experiment is one problem, and OMPL's parser reads one experiment per file, so a campaign
becomes one log per problem: ``-o FILE.log`` is used as is for a single problem, as ``FILE.<map>.log`` for
maps of one problem each and ``FILE.<map>.<problem>.log`` for the problems of a .scen selection or a
generated family. Each (experiment, label) is a planner block; run properties use OMPL's names where one
exists (``solved``, ``time``, ``solution length``, ``correct solution``, ``simplified solution length``) and
planbench's metrics otherwise; a property that no run of a block has (a smoothed length without a smoother)
is left out of that block rather than written empty. The header is the runs' own: the first run's start,
the hosts that ran them, the spec's ``time_limit`` (seconds per run) and ``memory_limit`` (MB per run, 0
when none). Progress rows carry ``time REAL``, ``best cost REAL`` and ``iterations INTEGER``: OMPL
planners record a clock per iteration; ACO records none per generation, so its generations are
placed evenly over the run's time (the generation is kept exactly in ``iterations``).
"""
from __future__ import annotations

import json
import math
import os
import platform
import re
import tempfile
import tomllib
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path as FsPath

import pandas as pd

from planbench import __version__
from planbench.errors import ReportError
from planbench.harness.results import load_runs, problem_ids, run_history
from planbench.harness.spec import DEFAULT_TIME_LIMIT
from planbench.harness.store import Store
from planbench.metrics import gap_pct

STATUSES = ("solved", "failed", "timeout", "error", "crashed", "invalid", "memory")  # appended only: indices stay
HEADER = "planbench version"  # the first line of every log written here: a file without it is not ours to replace
STOPPED_BY = ("budget", "cap", "done")  # what ended a run (PlanResult.info["stopped_by"], stored in the run's info)


def _stopped_by(r) -> int | None:
    try:
        v = json.loads(r.info).get("stopped_by") if isinstance(r.info, str) else None
    except (ValueError, AttributeError):
        return None
    return STOPPED_BY.index(v) if v in STOPPED_BY else None


def _gap(r) -> float | None:
    """The run's gap % (metrics.gap_pct), None where it has none."""
    g = gap_pct(r.length, r.optimum)
    return None if math.isnan(g) else g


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
    ("gap to optimum", "REAL", _gap),
    ("simplified solution length", "REAL", "smoothed_length"),
    ("simplified max curvature", "REAL", "smoothed_max_curvature"),
    ("seed", "INTEGER", "seed"),
    ("stopped by", "ENUM", _stopped_by),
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
    problem: str = ""


def _safe(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.+-]+", "_", name).strip("_") or "map"


def _present(v) -> bool:
    return v is not None and not (isinstance(v, float) and not math.isfinite(v)) and v == v


def _block(name: str, settings: dict, runs: pd.DataFrame) -> list[str]:
    rows = list(runs.itertuples())
    values = {p: [src(r) if callable(src) else getattr(r, src) for r in rows] for p, _, src in RUN_PROPERTIES}
    props = [(p, t) for p, t, _ in RUN_PROPERTIES if any(_present(v) for v in values[p])]  # what applies here
    lines = [name, f"{len(settings)} common properties"]
    lines += [f"{k} = {v}" for k, v in settings.items()]
    lines.append(f"{len(props)} properties for each run")
    lines += [f"{p} {t}" for p, t in props]
    lines.append(f"{len(rows)} runs")
    for i in range(len(rows)):
        lines.append("".join(_value(values[p][i], t) + "; " for p, t in props))
    lines.append(f"{len(PROGRESS_PROPERTIES)} progress properties for each run")
    lines += [f"{p} {t}" for p, t in PROGRESS_PROPERTIES]
    lines.append(f"{len(rows)} runs")
    for r in rows:
        lines.append("".join(f"{_value(t, 'REAL')},{_value(c, 'REAL')},{i},;" for t, c, i in progress_samples(r)))
    lines.append(".")
    return lines


@dataclass(frozen=True)
class Limits:
    """What a campaign's spec allowed each run, and when the campaign was created (a start for stores without run times)."""

    time_limit: float
    memory_mb: float
    created: float | None
    robots: dict[str, float] = field(default_factory=dict)  # experiment -> robot radius (cells; 0 = a point)
    machines: tuple[str, ...] = ()  # processor, cores and OS of each session that ran the campaign


def campaign_limits(store: str | FsPath, campaign: str) -> Limits:
    """The spec's ``time_limit`` and ``memory_limit`` as stored with the campaign (defaults where it sets none)."""
    from planbench.harness.provenance import sessions

    st = Store(store, create=False)
    try:
        text = st.spec_of(campaign) or ""
        row = st.db.execute("SELECT created FROM campaigns WHERE name = ?", (campaign,)).fetchone()
        envs = [s.environment for s in sessions(st.db, campaign)]
    finally:
        st.close()
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError:
        doc = {}
    camp = doc.get("campaign", {}) if isinstance(doc.get("campaign"), dict) else {}
    robot = float(camp.get("robot_radius", 0) or 0)
    robots = {str(t.get("name")): float(t.get("robot_radius", robot) or 0) for t in doc.get("experiments", [])
              if isinstance(t, dict)} or {str(camp.get("name", campaign)): robot}
    machines = tuple(dict.fromkeys(f"{e.get('processor', 'unknown processor')}, {e.get('cores', '?')} cores, "
                                   f"{e.get('os', 'unknown OS')}" for e in envs))
    memory = camp.get("memory_limit")
    return Limits(float(camp.get("time_limit", DEFAULT_TIME_LIMIT)), float(memory) if memory else 0.0,
                  float(row[0]) if row and row[0] is not None else None, robots, machines)


def _started(runs: pd.DataFrame, limits: Limits) -> str:
    """The first run's start (its finish minus its wall time), UTC, in OMPL's format."""
    starts = (runs["finished"] - runs["wall_s"].fillna(runs["time_s"]).fillna(0.0)).dropna()
    when = float(starts.min()) if len(starts) else limits.created
    if when is None or not math.isfinite(when):
        when = 0.0
    return datetime.fromtimestamp(when, timezone.utc).strftime("%Y-%m-%d %H:%M:%S")


def _hosts(runs: pd.DataFrame) -> str:
    """The hosts the runs ran on (a worker is recorded as host:pid)."""
    hosts = [str(w).rsplit(":", 1)[0] for w in runs["worker"].dropna() if str(w)]
    return ",".join(_safe(h) for h in dict.fromkeys(hosts)) or _safe(platform.node())


def _log_lines(campaign: str, m: str, pname: str, pr: pd.DataFrame, limits: Limits, experiment: str) -> tuple[list[str], int]:
    blocks = list(pr.groupby(["experiment", "label"], sort=False))
    multi_exp = pr["experiment"].nunique() > 1
    first = pr.iloc[0]
    robot = limits.robots.get(str(first.experiment), limits.robots.get(experiment, 0.0))
    counts = pr.groupby(["experiment", "label"], sort=False).size()
    setup = [
        f"planbench campaign {campaign}, map {m} ({', '.join(dict.fromkeys(pr['corner']))} corner rule), problem {pname}",
        f"start ({first.start_x},{first.start_y}) goal ({first.goal_x},{first.goal_y}) optimum {first.optimum}",
        f"robot: {f'disc of radius {robot:g} cells' if robot > 0 else 'point'}",
        "runs per planner: " + ", ".join(f"{(f'{e}/{lb}' if multi_exp else lb)} {n}" for (e, lb), n in counts.items()),
    ]
    cpuinfo = list(limits.machines) or [f"{platform.processor() or platform.machine()} (not recorded with the runs)"]
    lines = [
        f"{HEADER} {__version__}",
        f"Experiment {_safe(experiment)}",
        f"Running on {_hosts(pr)}",
        f"Starting at {_started(pr, limits)}",
        "<<<|", *setup, "|>>>",
        "<<<|", *cpuinfo, "|>>>",
        f"{int(first.seed) if _finite(first.seed) else 0} is the random seed",
        f"{limits.time_limit!r} seconds per run",
        f"{limits.memory_mb!r} MB per run",
        f"{int(counts.max())} runs per planner",  # OMPL's header holds one count: the most; the setup lists each
        f"{float(pr['wall_s'].fillna(pr['time_s']).fillna(0).sum())} seconds spent to collect the data",
        "2 enum types",
        "status|" + "|".join(STATUSES),
        "stopped by|" + "|".join(STOPPED_BY),
        f"{len(blocks)} planners",
    ]
    for (exp, label), br in blocks:
        row = br.iloc[0]
        name = f"{exp}/{label}" if multi_exp else str(label)
        settings = {"planner": row.planner, "planner version": row.planner_version, "params": row.params}
        if isinstance(row.smoother, str) and row.smoother:
            settings["smoother"] = row.smoother
        if _finite(row.budget):
            settings["budget"] = repr(float(row.budget))
        lines += _block(name, {k: v for k, v in settings.items() if _present(v)}, br)
    return lines, len(blocks)


def write_ompl_logs(store: str | FsPath, output: str | FsPath, campaign: str | None = None,
                    force: bool = False) -> list[Exported]:
    """Write one OMPL benchmark log (one Planner Arena experiment) per problem of the campaign; returns what was written.
    A file in the way that an earlier export did not write is refused unless ``force``, before any log is written; each
    log is written whole."""
    out = FsPath(output)
    if out.exists() and not out.is_file() and not out.is_dir():
        raise ReportError(f"{out}: is not a regular file (a device or a pipe); give a log file name, e.g. -o run.log")
    runs = load_runs(store, campaign)
    runs = runs.assign(_pid=problem_ids(runs))
    logs = list(runs.groupby(["campaign", "map", "_pid"], sort=False))
    per_map: dict[tuple, int] = {}
    for (c, m, _), _pr in logs:
        per_map[(c, m)] = per_map.get((c, m), 0) + 1
    several_maps = len(per_map) > 1
    limits = {c: campaign_limits(store, c) for c in dict.fromkeys(runs["campaign"])}
    written = []
    for (c, m, _), pr in logs:
        pname = str(pr.iloc[0].problem) if _present(pr.iloc[0].problem) else m
        several = per_map[(c, m)] > 1
        experiment = f"{m}.{pname}" if several and pname != m else m
        lines, planners = _log_lines(c, m, pname, pr, limits[c], experiment)
        if several:
            path = out.with_name(f"{out.stem}.{_safe(m)}.{_safe(pname)}{out.suffix or '.log'}")
        elif several_maps:
            path = out.with_name(f"{out.stem}.{_safe(m)}{out.suffix or '.log'}")
        else:
            path = out
        written.append((Exported(path, m, planners, len(pr), pname), lines))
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


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _write_whole(path: FsPath, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file beside it, so a full disk never leaves half a log."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp's 0600 would hide the log from the rest of a shared group
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
