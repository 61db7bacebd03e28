"""The result store: one SQLite file (WAL), one transaction per finished run, keyed by run key.

A run is inserted once (INSERT OR IGNORE on campaign, experiment and run key), so a resumed or
repeated campaign never duplicates a run and never loses one that was committed. Runs of an earlier
version of a spec are kept but not reported: ``current`` lists the runs the campaign's latest spec
asks for, and the loaders read only those. The same run key may
appear in two experiments (e.g. the same ACO configuration in the ablation and the comparison); each
experiment keeps its own copy so every table is computed from its own rows. The spec is kept too.
"""
from __future__ import annotations

import contextlib
import json
import math
import sqlite3
import time
from pathlib import Path as FsPath
from typing import Any, Iterable

from planbench.errors import StoreError
from planbench.seeds import INT64_MAX
from planbench.harness.plugin_metrics import stored_metrics
from planbench.harness.provenance import SCHEMA as PROVENANCE_SCHEMA
from planbench.harness.tasks import Task

SCHEMA = """
CREATE TABLE IF NOT EXISTS campaigns (
    name TEXT PRIMARY KEY, spec TEXT NOT NULL, spec_path TEXT, created REAL, updated REAL
);
CREATE TABLE IF NOT EXISTS runs (
    key TEXT NOT NULL, campaign TEXT NOT NULL, experiment TEXT NOT NULL, map TEXT, problem TEXT, corner TEXT,
    start_x INTEGER, start_y INTEGER, goal_x INTEGER, goal_y INTEGER, optimum REAL,
    planner TEXT, planner_version TEXT, label TEXT, params TEXT, smoother TEXT, seed INTEGER, budget REAL,
    status TEXT NOT NULL, valid INTEGER, reason TEXT,
    length REAL, turns REAL, max_curvature REAL, min_clearance REAL,
    convergence_generation REAL, iterations INTEGER, time_s REAL, wall_s REAL,
    smoothed_valid INTEGER, smoothed_length REAL, smoothed_max_curvature REAL, smoothed_min_clearance REAL,
    smoothed_reason TEXT, path TEXT, smoothed_path TEXT, history TEXT, history_time TEXT, info TEXT,
    worker TEXT, finished REAL, min_turn_radius REAL, heading_change REAL, aol REAL,
    smoothed_turns REAL, smoothed_min_turn_radius REAL, smoothed_heading_change REAL, grid TEXT, smoothed_time_s REAL,
    continuous_optimum REAL, cpu_s REAL, smooth_cpu_s REAL, peak_rss_mb REAL, expanded INTEGER,
    PRIMARY KEY (campaign, experiment, key)
);
CREATE TABLE IF NOT EXISTS maps (
    campaign TEXT NOT NULL, name TEXT NOT NULL, width INTEGER, height INTEGER, corner TEXT, occupied BLOB,
    PRIMARY KEY (campaign, name)
);
CREATE INDEX IF NOT EXISTS runs_campaign ON runs (campaign, experiment, map, label);
CREATE TABLE IF NOT EXISTS skipped (
    campaign TEXT NOT NULL, experiment TEXT NOT NULL, map TEXT NOT NULL, problem TEXT NOT NULL, line INTEGER, reason TEXT,
    PRIMARY KEY (campaign, experiment, map, problem)
);
CREATE TABLE IF NOT EXISTS current (
    campaign TEXT NOT NULL, experiment TEXT NOT NULL, key TEXT NOT NULL, PRIMARY KEY (campaign, experiment, key)
);
"""

# Added with the kinematic metrics (planbench.metrics); older stores gain them on open.
KINEMATIC_COLUMNS = ("min_turn_radius", "heading_change", "aol", "smoothed_turns", "smoothed_min_turn_radius",
                     "smoothed_heading_change")
# Added with generated map families: the stored map a run was on (a family entry holds several); older stores gain
# it on open, and readers take the entry's name where it is missing (one map per entry then).
# metrics: plugin metrics (register_metrics) without a column of their own, as JSON (planbench.harness.plugin_metrics).
# Added with the per-run measures (planbench.usage): planning and smoothing CPU seconds, peak memory, the planner's work.
MEASURE_COLUMNS = ("cpu_s", "smooth_cpu_s", "peak_rss_mb", "expanded")
ADDED_COLUMNS = {**{c: "REAL" for c in KINEMATIC_COLUMNS}, "grid": "TEXT", "smoothed_time_s": "REAL",
                 "continuous_optimum": "REAL", **{c: "REAL" for c in MEASURE_COLUMNS[:3]}, "expanded": "INTEGER",
                 "metrics": "TEXT"}
COLUMNS = (
    "key", "campaign", "experiment", "map", "problem", "corner", "start_x", "start_y", "goal_x", "goal_y", "optimum",
    "planner", "planner_version", "label", "params", "smoother", "seed", "budget", "status", "valid", "reason",
    "length", "turns", "max_curvature", "min_clearance", "convergence_generation", "iterations", "time_s",
    "wall_s", "smoothed_valid", "smoothed_length", "smoothed_max_curvature", "smoothed_min_clearance",
    "smoothed_reason", "path", "smoothed_path", "history", "history_time", "info", "worker", "finished",
    *KINEMATIC_COLUMNS, "grid", "smoothed_time_s", "continuous_optimum", *MEASURE_COLUMNS, "metrics",
)


def _num(v) -> float | None:
    if v is None:
        return None
    v = float(v)
    return v if math.isfinite(v) else None


def _curvature(v) -> float | None:
    """Like _num, but an unbounded curvature (a polyline kink) is stored as +inf, not as missing."""
    return math.inf if v is not None and float(v) == math.inf else _num(v)


REQUIRED_TABLES = {"campaigns", "runs", "maps"}
RUN_STATUSES = ("solved", "failed", "timeout", "error", "crashed", "invalid", "memory")  # what a stored run may be
MAX_MESSAGE = 4096  # characters of a stored reason; a plugin's 10 MB exception text must not fill the store and reports


def capped(text: str | None) -> str:
    """A stored message of at most MAX_MESSAGE characters, saying how much was cut."""
    text = "" if text is None else str(text)
    if len(text) <= MAX_MESSAGE:
        return text
    return text[:MAX_MESSAGE] + f" [... {len(text) - MAX_MESSAGE:,} more characters cut]"


def sqlite_error(path: FsPath, exc: sqlite3.DatabaseError, writing: bool) -> StoreError:
    """What an SQLite failure on open means for the user: a file that is no store, or one that cannot be written/read here."""
    text = str(exc)
    if "not a database" in text or "malformed" in text:
        return StoreError(f"{path}: not a planbench result store, or a damaged one ({text}); give the .sqlite file a "
                          "campaign wrote, or restore it")
    if writing:
        return StoreError(f"{path}: cannot write the store ({text}); check that the file and its folder are writable "
                          "and not full (disk space, `ulimit -f`), or give another --store")
    return StoreError(f"{path}: cannot read the store ({text}); check that the file and its folder are readable")


def _usage(path: FsPath, exc: Exception) -> StoreError:
    """An SQLite or file error while using an open store, as one actionable line."""
    return sqlite_error(path, exc, writing=True) if isinstance(exc, sqlite3.DatabaseError) else \
        StoreError(f"{path}: cannot write the store ({getattr(exc, 'strerror', None) or exc}); check the disk and `ulimit -f`")


def campaigns_in(path: str | FsPath) -> list[str]:
    """The campaigns a store holds runs of ([] when there is no file yet)."""
    if not FsPath(path).is_file() or FsPath(path).stat().st_size == 0:
        return []
    with Store(path, create=False) as store:
        return store.campaigns()


class Store:
    """A campaign result store in one SQLite file.

    ``create=False`` opens an existing store read-only (``results``, ``report``, ``export``): nothing in
    the file changes, and a file that is not a planbench store (another tool's SQLite, a text file) is
    refused before anything is written. A writable store refuses the same files instead of adding tables.
    """

    def __init__(self, path: str | FsPath, create: bool = True) -> None:
        self.path = FsPath(path)
        self.readonly = not create
        if self.readonly and not self.path.is_file():
            raise StoreError(f"{self.path}: no such result store (run a campaign first: planbench run SPEC --store {self.path})")
        if self.path.exists() and not self.path.is_file():
            raise StoreError(f"{self.path}: is not a file; give a SQLite file name for the store")
        try:
            if self.readonly:
                self.db = self._connect_readonly()
                self._require_planbench()
            else:
                fresh = not self.path.is_file() or self.path.stat().st_size == 0
                self.path.parent.mkdir(parents=True, exist_ok=True)
                self.db = sqlite3.connect(str(self.path), timeout=30.0, isolation_level=None)
                if not fresh:
                    self._require_planbench()
                self.db.execute("PRAGMA journal_mode=WAL")
                self.db.execute("PRAGMA synchronous=NORMAL")
                self.db.executescript(SCHEMA)
                self.db.execute(PROVENANCE_SCHEMA)  # what ran and where (planbench.harness.provenance)
                have = {r[1] for r in self.db.execute("PRAGMA table_info(runs)")}
                for col, kind in ADDED_COLUMNS.items():  # stores written before these columns existed
                    if col not in have:
                        self.db.execute(f"ALTER TABLE runs ADD COLUMN {col} {kind}")
        except sqlite3.DatabaseError as exc:
            raise sqlite_error(self.path, exc, writing=not self.readonly) from None
        except OSError as exc:
            raise StoreError(f"{self.path}: cannot open the store ({exc.strerror or exc})") from None

    def _connect_readonly(self) -> sqlite3.Connection:
        """A read-only connection; in a folder we may not write (a WAL store needs its -shm file there), the file is
        opened immutable when no -wal file holds uncommitted pages, so a valid store on a read-only disk still reads."""
        uri = self.path.resolve().as_uri()
        db = sqlite3.connect(f"{uri}?mode=ro", uri=True, timeout=30.0, isolation_level=None)
        try:
            db.execute("SELECT COUNT(*) FROM sqlite_master").fetchone()
            return db
        except sqlite3.OperationalError:
            db.close()
            wal = self.path.with_name(self.path.name + "-wal")
            if wal.exists() and wal.stat().st_size > 0:
                raise
            return sqlite3.connect(f"{uri}?immutable=1", uri=True, timeout=30.0, isolation_level=None)

    def _require_planbench(self) -> None:
        tables = {r[0] for r in self.db.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
        if not REQUIRED_TABLES <= tables:
            self.db.close()
            raise StoreError(f"{self.path}: not a planbench result store (it has no {', '.join(sorted(REQUIRED_TABLES - tables))} "
                             "table); give the .sqlite file a campaign wrote")
        cols = {r[1] for r in self.db.execute("PRAGMA table_info(runs)")}
        if not {"key", "campaign", "experiment", "status", "path"} <= cols:
            self.db.close()
            raise StoreError(f"{self.path}: not a planbench result store (its runs table has other columns)")

    def close(self) -> None:
        self.db.close()

    def __enter__(self) -> "Store":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def save_spec(self, name: str, spec_text: str, spec_path: str) -> None:
        now = time.time()
        with self.db:
            self.db.execute("BEGIN")
            self.db.execute(
                "INSERT INTO campaigns (name, spec, spec_path, created, updated) VALUES (?, ?, ?, ?, ?) "
                "ON CONFLICT(name) DO UPDATE SET spec = excluded.spec, spec_path = excluded.spec_path, updated = excluded.updated",
                (name, spec_text, spec_path, now, now),
            )

    def set_current(self, campaign: str, keys) -> None:
        """Record the (experiment, key) pairs the campaign's spec asks for now (one transaction)."""
        with self.db:
            self.db.execute("BEGIN IMMEDIATE")
            self.db.execute("DELETE FROM current WHERE campaign = ?", (campaign,))
            self.db.executemany("INSERT OR IGNORE INTO current (campaign, experiment, key) VALUES (?, ?, ?)",
                                [(campaign, e, k) for e, k in keys])

    def done(self, campaign: str) -> set[tuple[str, str]]:
        """(experiment, key) of the runs already stored for a campaign."""
        return {(e, k) for e, k in self.db.execute("SELECT experiment, key FROM runs WHERE campaign = ?", (campaign,))}

    def failed(self, campaign: str, statuses: Iterable[str]) -> set[tuple[str, str]]:
        """(experiment, key) of the current runs of a campaign whose stored status is one of ``statuses``."""
        st = list(statuses)
        q = (f"SELECT r.experiment, r.key FROM runs r JOIN current c ON c.campaign = r.campaign AND c.experiment = r.experiment "
             f"AND c.key = r.key WHERE r.campaign = ? AND r.status IN ({', '.join('?' * len(st))})")
        return {(e, k) for e, k in self.db.execute(q, (campaign, *st))}

    def invalid_counts(self, campaign: str) -> dict[str, int]:
        """Per status, how many current runs of a campaign are stored without a valid path."""
        q = ("SELECT r.status, COUNT(*) FROM runs r JOIN current c ON c.campaign = r.campaign AND c.experiment = r.experiment "
             "AND c.key = r.key WHERE r.campaign = ? AND NOT COALESCE(r.valid, 0) GROUP BY r.status")
        return {str(st): int(n) for st, n in self.db.execute(q, (campaign,))}

    def add(self, task: Task, record: dict[str, Any], replace: bool = False) -> bool:
        """Insert one finished run in its own transaction; False when the key was already there.

        ``replace`` (a retried run) swaps out a stored failed run in the same transaction, so the old row
        is gone only once the new one is in."""
        row = self._row(task, record)
        if row["status"] not in RUN_STATUSES:  # a plugin's own word is not a status the reports know
            row.update(status="error", valid=0, reason=f"harness: the run ended with unknown status {str(row['status'])[:60]!r} "
                       f"(a run is one of {', '.join(RUN_STATUSES)}); " + (row.get("reason") or ""))
        for col in ("reason", "smoothed_reason"):
            if row.get(col) is not None:
                row[col] = capped(row[col])
        try:
            with self.db:
                self.db.execute("BEGIN IMMEDIATE")
                if replace:
                    self.db.execute("DELETE FROM runs WHERE campaign = ? AND experiment = ? AND key = ?",
                                    (task.campaign, task.experiment, task.key))
                cur = self.db.execute(
                    f"INSERT OR IGNORE INTO runs ({', '.join(COLUMNS)}) VALUES ({', '.join('?' * len(COLUMNS))})",
                    [row.get(c) for c in COLUMNS],
                )
        except (sqlite3.DatabaseError, OSError) as exc:
            raise _usage(self.path, exc) from None
        return cur.rowcount == 1

    @staticmethod
    def _row(task: Task, record: dict[str, Any]) -> dict[str, Any]:
        row: dict[str, Any] = {
            "key": task.key, "campaign": task.campaign, "experiment": task.experiment, "map": task.map_name, "problem": task.problem_name,
            "corner": task.diagonal, "start_x": task.start[0], "start_y": task.start[1], "goal_x": task.goal[0],
            "goal_y": task.goal[1], "optimum": _num(task.optimum), "planner": task.planner,
            "planner_version": task.planner_version, "label": task.label, "params": json.dumps(task.params, sort_keys=True),
            "smoother": task.smoother, "seed": task.seed, "budget": task.budget, "wall_s": _num(record.get("wall_s")),
            "worker": record.get("worker"), "finished": time.time(), "grid": task.grid,
            "continuous_optimum": _num(task.continuous_optimum),
        }
        out = record.get("outcome")
        if out is None:
            row.update(status=record.get("status", "error"), valid=0, reason=record.get("reason") or record.get("error", ""))
            return row
        m = out.metrics
        row.update(
            status=out.status, valid=int(out.valid), reason=out.reason, length=_num(m.get("length")),
            turns=_num(m.get("turns")), max_curvature=_curvature(m.get("max_curvature")), min_clearance=_num(m.get("min_clearance")),
            min_turn_radius=_num(m.get("min_turn_radius")), heading_change=_num(m.get("heading_change")),
            aol=_num(m.get("aol")), convergence_generation=_num(out.convergence_generation),
            iterations=out.iterations if isinstance(out.iterations, int) and 0 <= out.iterations <= INT64_MAX else None, time_s=_num(out.time_s),
            path=json.dumps(out.path) if out.path is not None else None,
            history=json.dumps([_num(v) for v in out.history]),
            history_time=json.dumps(out.history_time) if out.history_time is not None else None,
            info=json.dumps(out.info, sort_keys=True), metrics=stored_metrics(m, COLUMNS), cpu_s=_num(getattr(out, "cpu_s", None)),
            peak_rss_mb=_num(getattr(out, "peak_rss_mb", None)),
            expanded=out.expanded if isinstance(getattr(out, "expanded", None), int) and 0 <= out.expanded <= INT64_MAX else None,
        )
        s = out.smoothed
        if s is not None:
            row.update(
                smoothed_valid=int(bool(s.get("valid"))), smoothed_length=_num(s.get("length")),
                smoothed_max_curvature=_curvature(s.get("max_curvature")), smoothed_min_clearance=_num(s.get("min_clearance")),
                smoothed_turns=_num(s.get("turns")), smoothed_min_turn_radius=_num(s.get("min_turn_radius")),
                smoothed_heading_change=_num(s.get("heading_change")), smoothed_reason=s.get("reason", ""), smoothed_path=json.dumps(s.get("path")) if s.get("path") else None,
                smoothed_time_s=_num(s.get("time_s")), smooth_cpu_s=_num(s.get("cpu_s")),
            )
        return row

    def save_skipped(self, campaign: str, skipped) -> None:
        """The scenario problems the campaign's latest spec left out as unreachable (``tasks.Skipped``), replacing any
        earlier spec's, for the report to count."""
        with self.db:
            self.db.execute("DELETE FROM skipped WHERE campaign = ?", (campaign,))
            self.db.executemany("INSERT OR IGNORE INTO skipped VALUES (?, ?, ?, ?, ?, ?)",
                                [(campaign, s.experiment, s.map, s.problem, s.line, s.reason) for s in skipped])

    def skipped(self, campaign: str) -> list[tuple[str, str, str, int, str]]:
        """(experiment, map entry, problem, scenario line, reason) of each problem left out; none in older stores."""
        try:
            return self.db.execute("SELECT experiment, map, problem, line, reason FROM skipped WHERE campaign = ? "
                                   "ORDER BY experiment, map, line", (campaign,)).fetchall()
        except sqlite3.OperationalError:  # a store from before skip_unreachable, opened read-only
            return []

    def save_map(self, campaign: str, name: str, shape: tuple[int, int], corner: str, packed: bytes) -> None:
        """Keep the map itself, so a report can draw it without the original files."""
        with self.db:
            self.db.execute("BEGIN")
            self.db.execute("INSERT OR REPLACE INTO maps VALUES (?, ?, ?, ?, ?, ?)",
                            (campaign, name, shape[1], shape[0], corner, packed))

    def load_map(self, campaign: str, name: str):
        """The GridMap a campaign stored under ``name``."""
        import numpy as np

        from planbench.core.gridmap import GridMap

        row = self.db.execute("SELECT width, height, corner, occupied FROM maps WHERE campaign = ? AND name = ?",
                              (campaign, name)).fetchone()
        if row is None:
            raise StoreError(f"{self.path}: campaign {campaign!r} has no map {name!r}")
        w, h, corner, packed = row
        occ = np.unpackbits(np.frombuffer(packed, dtype=np.uint8), count=w * h).reshape(h, w).astype(bool)
        return GridMap(occ, name=name, diagonal=corner)

    def campaigns(self) -> list[str]:
        return [r[0] for r in self.db.execute("SELECT DISTINCT campaign FROM runs ORDER BY campaign")]

    def spec_of(self, name: str) -> str | None:
        row = self.db.execute("SELECT spec FROM campaigns WHERE name = ?", (name,)).fetchone()
        return row[0] if row else None

    def count(self, campaign: str | None = None) -> int:
        if campaign is None:
            return self.db.execute("SELECT COUNT(*) FROM runs").fetchone()[0]
        return self.db.execute("SELECT COUNT(*) FROM runs WHERE campaign = ?", (campaign,)).fetchone()[0]


_held: dict[str, list] = {}  # lock file -> [open file, depth]: one process may nest (a tune's rounds)


@contextlib.contextmanager
def store_lock(path: str | FsPath):
    """Hold ``PATH.lock`` (an flock, released by the kernel even on kill -9) while a campaign or tune writes the store.

    Two writers of one store would each compute every run and keep half; the second is told the store is busy."""
    import fcntl
    import os

    lock = FsPath(str(path) + ".lock")
    key = str(lock.resolve())
    if key in _held:
        _held[key][1] += 1
        try:
            yield
        finally:
            _held[key][1] -= 1
        return
    try:
        lock.parent.mkdir(parents=True, exist_ok=True)
        f = open(lock, "a+")
    except OSError as exc:
        raise StoreError(f"{path}: cannot write the store (cannot open its lock file {lock.name} in "
                         f"{str(lock.parent)!r}: {exc.strerror or exc}); a read-only folder can be read "
                         "(results, report) but not run into: give another --store") from None
    try:
        fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        f.seek(0)
        who = f.read().strip()[:80]
        f.close()
        raise StoreError(f"{path}: the store is busy: another planbench run or tune is writing it"
                         + (f" ({who})" if who else "") + "; wait for it to finish, or give another --store") from None
    if not _same_file(f, lock):  # its holder removed it between our open and our lock: that lock guards nothing
        f.close()
        raise StoreError(f"{path}: another planbench run or tune has just finished with the store; run again")
    f.seek(0)
    f.truncate()
    f.write(f"pid {os.getpid()}")
    f.flush()
    _held[key] = [f, 1]
    try:
        yield
    finally:
        del _held[key]
        with contextlib.suppress(OSError):  # no lock file left beside the store once its writer is done
            if _same_file(f, lock):
                lock.unlink()
        f.close()


def _same_file(f, path: FsPath) -> bool:
    """Whether the open lock file ``f`` is still the file at ``path`` (not removed or replaced)."""
    import os

    try:
        a, b = os.fstat(f.fileno()), os.stat(path)
    except OSError:
        return False
    return (a.st_dev, a.st_ino) == (b.st_dev, b.st_ino)
