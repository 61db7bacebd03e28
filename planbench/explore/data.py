"""What the explorer reads: a store opened read-only, its light columns at start, paths and histories on demand.

A 36,000-run store holds megabytes of paths and histories; the views that span problems need only lengths, times and
statuses, so those are read once (one query, no JSON) and a problem's paths are read when its view opens.
"""
from __future__ import annotations

import json
import sqlite3
import threading
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path as FsPath

import numpy as np
import pandas as pd

from planbench.errors import StoreError
from planbench.harness.results import PROBLEM_KEY, problem_ids, run_gaps
from planbench.harness.store import Store

# Everything but the JSON columns (paths, histories, info): what the overview, experiment and failures views read.
LIGHT_COLUMNS = ["key", "campaign", "experiment", "map", "grid", "problem", "corner", "start_x", "start_y", "goal_x",
                 "goal_y", "optimum", "planner", "label", "smoother", "seed", "status", "valid", "reason", "length",
                 "turns", "time_s", "iterations", "convergence_generation", "smoothed_valid", "smoothed_length",
                 "smoothed_time_s", "cpu_s", "smooth_cpu_s", "peak_rss_mb", "smoothed_turns",
                 "continuous_optimum"]  # NULL in older stores; smoothed_* and continuous_optimum: the final view's
NUMERIC = ("optimum", "length", "turns", "time_s", "iterations", "convergence_generation", "smoothed_length",
           "smoothed_time_s", "cpu_s", "smooth_cpu_s", "peak_rss_mb", "smoothed_turns", "continuous_optimum")
HEAVY_COLUMNS = ["key", "path", "smoothed_path", "history", "history_time"]


@dataclass(frozen=True)
class ProblemRef:
    """One problem of one experiment: its URL slug (the problem's name, made unique), the store's keys for it."""

    experiment: str
    slug: str
    pid: str  # planbench.harness.results.problem_ids of its runs
    campaign: str
    raw_experiment: str
    grid: str
    map: str
    corner: str
    start: tuple[int, int]
    goal: tuple[int, int]
    optimum: float


@dataclass
class ExploreData:
    """The light runs table of every campaign in a store, an index of problems, and on-demand readers."""

    path: FsPath
    runs: pd.DataFrame
    problems: dict[str, list[ProblemRef]]  # experiment -> its problems in store order
    stored: int = 0  # rows of the store's runs table when it was read (a campaign still writing adds more)
    _maps: dict = field(default_factory=dict, repr=False)
    _cache: dict = field(default_factory=dict, repr=False)
    _lock: threading.Lock = field(default_factory=threading.Lock, repr=False)

    @property
    def experiments(self) -> list[str]:
        return list(self.problems)

    def labels(self, experiment: str) -> list[str]:
        """The experiment's planner labels in spec order (computed once: a problem view asks on every open)."""
        if "_labels" not in self._cache:
            self._cache["_labels"] = {ex: list(dict.fromkeys(g)) for ex, g in self.runs.groupby("experiment", sort=False)["label"]}
        return self._cache["_labels"].get(experiment, [])

    def problem(self, experiment: str, slug: str) -> ProblemRef | None:
        return next((p for p in self.problems.get(experiment, []) if p.slug == slug), None)

    def runs_of(self, experiment: str) -> pd.DataFrame:
        return self.runs[self.runs["experiment"] == experiment]

    def problem_runs(self, ref: ProblemRef) -> pd.DataFrame:
        """The problem's runs with their paths and histories, read from the store now (one indexed query)."""
        if "_rows" not in self._cache:  # row positions of each problem's runs, grouped once
            self._cache["_rows"] = self.runs.groupby(["experiment", "pid"], sort=False).indices
        light = self.runs.iloc[self._cache["_rows"][(ref.experiment, ref.pid)]]
        keys = list(light["key"])
        with _connect(self.path) as db:
            heavy = pd.read_sql_query(
                f"SELECT {', '.join(HEAVY_COLUMNS)} FROM runs WHERE campaign = ? AND experiment = ? "
                f"AND key IN ({', '.join('?' * len(keys))})", db, params=(ref.campaign, ref.raw_experiment, *keys))
        return light.merge(heavy, on="key", how="left")

    def stored_now(self) -> int:
        """How many runs the store holds now (one indexed count): more than ``stored`` means a campaign is still
        writing it and the views show what was read at start."""
        try:
            with _connect(self.path) as db:
                return int(db.execute("SELECT COUNT(*) FROM runs").fetchone()[0])
        except sqlite3.DatabaseError:
            return self.stored

    def map_image(self, campaign: str, grid: str) -> bytes | None:
        """The stored map as a PNG (planbench.explore.mapimage), made once per map; None for a map the store lacks."""
        from planbench.explore.mapimage import map_png

        k = ("png", campaign, grid)
        if k not in self._maps:
            ref = next((p for ps in self.problems.values() for p in ps if (p.campaign, p.grid) == (campaign, grid)), None)
            self._maps[k] = None if ref is None else map_png(self.grid(ref).occupied)
        return self._maps[k]

    def grid(self, ref: ProblemRef):
        """The stored GridMap the problem is on (read once per map)."""
        k = (ref.campaign, ref.grid)
        with self._lock:
            if k not in self._maps:
                store = Store(self.path, create=False)
                try:
                    self._maps[k] = store.load_map(ref.campaign, ref.grid)
                finally:
                    store.close()
            return self._maps[k]


def _connect(path: FsPath) -> sqlite3.Connection:
    """A read-only connection (sqlite ``mode=ro``): the explorer never writes to a store, even by accident."""
    return sqlite3.connect(f"{path.resolve().as_uri()}?mode=ro", uri=True, timeout=30.0)


def open_store(path: str | FsPath) -> ExploreData:
    """Read a store's light columns (runs the latest spec of each campaign asks for, as planbench.harness.load_runs does)."""
    path = FsPath(path)
    if path.is_dir():
        found = sorted(p.name for p in path.glob("*.sqlite"))[:3]
        hint = f" (it holds {', '.join(found)})" if found else ""
        raise StoreError(f"{path}: is a folder, not a result store; give the .sqlite file a campaign wrote{hint}")
    store = Store(path, create=False)  # refuses a missing, foreign or unreadable file with one actionable line
    try:
        store.db.execute("PRAGMA mmap_size = 1073741824")  # one scan of a store's pages: map them, don't copy them
        have = {r[1] for r in store.db.execute("PRAGMA table_info(runs)")}
        tables = {r[0] for r in store.db.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
        cols = ", ".join(f"r.{c}" if c in have else f"NULL AS {c}" for c in LIGHT_COLUMNS)
        if "current" in tables:
            q = (f"SELECT {cols} FROM runs r LEFT JOIN current c ON c.campaign = r.campaign AND c.experiment = r.experiment "
                 "AND c.key = r.key WHERE c.key IS NOT NULL OR NOT EXISTS (SELECT 1 FROM current o WHERE o.campaign = r.campaign) "
                 "ORDER BY r.campaign, c.rowid, r.rowid")
        else:
            q = f"SELECT {cols} FROM runs r ORDER BY r.campaign, r.rowid"
        runs = pd.read_sql_query(q, store.db)
        stored = int(store.db.execute("SELECT COUNT(*) FROM runs").fetchone()[0])
    except (sqlite3.DatabaseError, pd.errors.DatabaseError) as exc:
        raise StoreError(f"{path}: cannot read runs ({exc})") from None
    finally:
        store.close()
    if runs.empty:
        raise StoreError(f"{path}: the store holds no runs yet (run a campaign into it: planbench run SPEC --store {path})")
    runs["grid"] = runs["grid"].fillna(runs["map"])
    runs["valid"] = runs["valid"].fillna(0).astype(bool)
    for c in NUMERIC:
        runs[c] = pd.to_numeric(runs[c], errors="coerce").astype(float)
    runs["raw_experiment"] = runs["experiment"]
    if runs["campaign"].nunique() > 1:  # two campaigns may both have an experiment "comparison"
        runs["experiment"] = runs["campaign"] + "/" + runs["experiment"]
    # problem_ids on each distinct problem once (760 rows, not 36,000 string concatenations), then spread to its runs
    key = ["map", *PROBLEM_KEY]
    distinct = runs[key].drop_duplicates()
    pids = pd.Series(problem_ids(distinct).to_numpy(), index=pd.MultiIndex.from_frame(distinct))
    runs["pid"] = pids.reindex(pd.MultiIndex.from_frame(runs[key])).to_numpy()
    runs["gap_pct"] = run_gaps(runs)
    return ExploreData(path, runs, _index_problems(runs), stored)


def _index_problems(runs: pd.DataFrame) -> dict[str, list[ProblemRef]]:
    """Each experiment's problems in store order, with a slug that is the problem's name unless two share it."""
    first = runs.drop_duplicates(["experiment", "pid"])
    out: dict[str, list[ProblemRef]] = {}
    for ex, g in first.groupby("experiment", sort=False):
        counts = g["problem"].fillna(g["map"]).value_counts()
        refs = []
        for r in g.itertuples():
            name = r.problem if isinstance(r.problem, str) and r.problem else r.map
            slug = name if counts[name] == 1 else f"{name}@{r.corner}:{r.start_x},{r.start_y}-{r.goal_x},{r.goal_y}"
            refs.append(ProblemRef(ex, slug, r.pid, r.campaign, r.raw_experiment, r.grid, r.map, r.corner,
                                   (int(r.start_x), int(r.start_y)), (int(r.goal_x), int(r.goal_y)),
                                   float(r.optimum) if r.optimum is not None and np.isfinite(r.optimum) else float("nan")))
        out[str(ex)] = refs
    return out


def path_points(path_json: str | None) -> np.ndarray | None:
    """A stored path (cells, [x, y]) as map coordinates of cell centres; None when the run has none."""
    if not isinstance(path_json, str) or not path_json:
        return None
    pts = np.asarray(json.loads(path_json), dtype=float)
    return pts[:, :2] + 0.5 if pts.ndim == 2 and len(pts) else None


@lru_cache(maxsize=256)
def _oracle_cells(occupied: bytes, shape: tuple[int, int], corner: str, start, goal) -> tuple | None:
    from planbench.core import GridMap, Problem
    from planbench.oracle import ORACLE
    from planbench.registry import registry

    grid = GridMap(np.frombuffer(occupied, dtype=bool).reshape(shape), name="oracle", diagonal=corner)
    planner = registry().planner(ORACLE)()
    if hasattr(planner, "prepare"):
        planner.prepare(grid)
    res = planner.plan(Problem(grid, start, goal))
    return None if res.path is None else tuple(map(tuple, np.asarray(res.path.as_cell_coords(), dtype=float)))


def optimal_path(grid, ref: ProblemRef) -> np.ndarray | None:
    """An optimal path of the problem from planbench's oracle (exact A*), for drawing; None when unreachable."""
    try:
        cells = _oracle_cells(np.ascontiguousarray(grid.occupied, dtype=bool).tobytes(), grid.occupied.shape,
                              ref.corner, ref.start, ref.goal)
    except Exception:  # a stored problem the oracle cannot rebuild (e.g. a start on a changed map): draw no optimum
        return None
    return None if cells is None else np.asarray(cells, dtype=float)[:, :2] + 0.5
