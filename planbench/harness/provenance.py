"""What ran and where: the software, machine, executor and each entry's effective parameters, recorded in the store
when a campaign runs (not read from the machine that renders the report)."""
from __future__ import annotations

import dataclasses
import importlib.metadata
import json
import os
import platform
import sqlite3
import subprocess
import time
from dataclasses import dataclass, field
from pathlib import Path as FsPath
from typing import Any

from planbench.usage import cpu_seconds  # the one per-run CPU clock (each run's cpu_s too); re-exported here

PACKAGES = ("planbench", "numpy", "numba", "scipy", "pandas", "ompl")

SCHEMA = """CREATE TABLE IF NOT EXISTS provenance (
    campaign TEXT NOT NULL, recorded REAL NOT NULL, environment TEXT NOT NULL, entries TEXT NOT NULL, load TEXT
)"""


@dataclass(frozen=True)
class Session:
    """One `planbench run` of a campaign: when, on what software and machine, with which executor and entries."""

    recorded: float
    environment: dict[str, Any]
    entries: list[dict[str, Any]] = field(default_factory=list)
    load: dict[str, Any] = field(default_factory=dict)  # the machine's load and the runs' CPU / wall (see Load)


@dataclass
class Load:
    """How busy the machine was for one session: the 1-minute load average when it started and ended, its cores,
    and the CPU and wall seconds its runs took (a run that waits for a core has less CPU than wall time)."""

    start: float
    cores: int
    end: float | None = None
    cpu_s: float = 0.0
    wall_s: float = 0.0
    runs: int = 0

    def add(self, record: dict[str, Any]) -> None:
        """Count one finished run's record (its worker's CPU and wall seconds; a killed run has no CPU and is left out)."""
        cpu, wall = record.get("task_cpu_s"), record.get("wall_s")
        if isinstance(cpu, (int, float)) and isinstance(wall, (int, float)) and wall > 0:
            self.cpu_s += float(cpu)
            self.wall_s += float(wall)
            self.runs += 1

    def as_dict(self) -> dict[str, Any]:
        ratio = self.cpu_s / self.wall_s if self.wall_s > 0 else None
        return {"load_start": self.start, "load_end": self.end, "cores": self.cores, "cpu_s": self.cpu_s,
                "wall_s": self.wall_s, "runs": self.runs, "cpu_per_wall": ratio}


def load_average() -> float:
    """The machine's 1-minute load average (runnable processes), NaN where the OS has none."""
    try:
        return float(os.getloadavg()[0])
    except (OSError, AttributeError):
        return float("nan")


def _version(package: str) -> str:
    try:
        return importlib.metadata.version(package)
    except importlib.metadata.PackageNotFoundError:
        return "not installed"


def git_commit(root: FsPath | None = None) -> str | None:
    """The checkout's commit (with "+dirty" for uncommitted changes) when planbench runs from a git checkout.

    A generated report folder (``reports/NAME/``) does not make the tree dirty: `make report` writes the paper's
    report before it runs the head-to-head, and that output is not the code the runs were made with."""
    root = root or FsPath(__file__).resolve().parents[2]
    if not (root / ".git").exists():
        return None
    try:
        head = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True, text=True, timeout=5)
        if head.returncode != 0:
            return None
        dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no", "--", ".",
                                ":(exclude)reports/*/**"], capture_output=True, text=True, timeout=5)
        return head.stdout.strip()[:12] + ("+dirty" if dirty.stdout.strip() else "")
    except (OSError, subprocess.SubprocessError):
        return None


def processor() -> str:
    """The processor's model name (Linux /proc/cpuinfo, else platform's word for it)."""
    try:
        for line in FsPath("/proc/cpuinfo").read_text().splitlines():
            if line.lower().startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine() or "unknown"


def describe_executor(executor) -> str:
    """serial, pool (N workers) or dask ADDRESS (N workers)."""
    name = getattr(executor, "name", type(executor).__name__)
    workers = getattr(executor, "workers", None)
    address = getattr(executor, "address", None)
    return " ".join(str(x) for x in (name, address) if x) + (f" ({workers} workers)" if workers else "")


def environment(executor) -> dict[str, Any]:
    """The software and machine of this process, and the executor that runs the campaign's tasks."""
    versions = {p: _version(p) for p in PACKAGES}
    return {"planbench": versions.pop("planbench"), "git commit": git_commit(), "python": platform.python_version(),
            **versions, "processor": processor(), "cores": os.cpu_count(), "os": platform.platform(),
            "executor": describe_executor(executor)}


def entries(tasks, registry) -> list[dict[str, Any]]:
    """Per experiment and label: the planner, its distribution and versions, and its effective parameters (defaults,
    presets, tuned values and the spec's overrides, as the planner's Params resolve them), the smoother's too."""
    out: dict[tuple[str, str], dict[str, Any]] = {}
    for t in tasks:
        if (t.experiment, t.label) in out:
            continue
        cls = registry.planner(t.planner)
        dist = registry.origins.get(f"planner:{t.planner}", "")
        row = {"experiment": t.experiment, "label": t.label, "planner": t.planner, "package": cls.__module__.split(".")[0],
               "distribution": dist,
               "distribution version": _version(dist) if dist else "", "planner version": cls.version,
               "params": _plain(dataclasses.asdict(cls.configure(t.params).params)), "smoother": t.smoother or "",
               "smoother params": {}, "budget clock": t.budget_clock if t.budget is not None else None}
        if t.smoother:
            sm = registry.smoother(t.smoother)
            row["smoother params"] = _plain(dataclasses.asdict(sm.configure(t.smoother_params).params))
        out[(t.experiment, t.label)] = row
    return list(out.values())


def _plain(values: dict[str, Any]) -> dict[str, Any]:
    """JSON-safe values (tuples as lists, other objects as their text)."""
    return json.loads(json.dumps(values, default=str))


def _with_load_column(db: sqlite3.Connection) -> None:
    """A store from before the load record gains its column (its old sessions keep NULL: load unknown)."""
    if "load" not in {r[1] for r in db.execute("PRAGMA table_info(provenance)")}:
        with db:
            db.execute("ALTER TABLE provenance ADD COLUMN load TEXT")


def record(db: sqlite3.Connection, campaign: str, tasks, executor, registry, load: Load | None = None) -> Session:
    """Store one session's provenance (one row per `planbench run`, in the store's own transaction); ``load`` is
    its start, completed by ``finish`` when the session ends."""
    _with_load_column(db)
    s = Session(time.time(), environment(executor), entries(tasks, registry), load.as_dict() if load else {})
    with db:
        db.execute("INSERT INTO provenance (campaign, recorded, environment, entries, load) VALUES (?, ?, ?, ?, ?)",
                   (campaign, s.recorded, json.dumps(s.environment, sort_keys=True), json.dumps(s.entries),
                    json.dumps(s.load) if load else None))
    return s


def finish(db: sqlite3.Connection, campaign: str, session: Session, load: Load) -> None:
    """Complete a session's load record at its end: the load average then and its runs' CPU and wall seconds."""
    load.end = load_average()
    with db:
        db.execute("UPDATE provenance SET load = ? WHERE campaign = ? AND recorded = ?",
                   (json.dumps(load.as_dict()), campaign, session.recorded))


def sessions(db: sqlite3.Connection, campaign: str) -> list[Session]:
    """The campaign's recorded sessions, oldest first; empty for a store from before provenance was recorded."""
    rows = []
    for columns in ("recorded, environment, entries, load", "recorded, environment, entries, NULL"):
        try:
            rows = db.execute(f"SELECT {columns} FROM provenance WHERE campaign = ? ORDER BY recorded", (campaign,)).fetchall()
            break
        except sqlite3.OperationalError:  # no load column (a store from before it, read-only), or no table at all
            continue
    return [Session(float(r[0]), json.loads(r[1]), json.loads(r[2]), json.loads(r[3]) if r[3] else {}) for r in rows]
