"""Stores of constructed runs written through the Store API, for compare's tests and its speed benchmark: exact
lengths, successes and times per problem without running a planner (36,000 runs in a second or two)."""
from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path as FsPath
from typing import Callable

import numpy as np

from planbench.harness.store import COLUMNS, Store


@dataclass(frozen=True)
class SynthRun:
    """One constructed run's outcome: its final length (None: it failed) and its planner's time in seconds."""

    length: float | None
    time_s: float = 0.001
    turns: float = 0.0


@dataclass
class SynthSpec:
    """A store's shape: problems on maps, entries (label -> planner), seeds; ``outcome`` gives each run's result."""

    problems: int = 10
    maps: int = 1
    labels: dict[str, str] = field(default_factory=lambda: {"A*": "astar"})
    seeds: int = 1
    campaign: str = "synth"
    experiment: str = "e"
    version: str = "1"
    path_points: int = 0  # points of each stored path (and history entries): what a real store carries
    map_size: int = 16
    map_seed: int = 0


def _map_bits(size: int, seed: int) -> tuple[bytes, np.ndarray]:
    occ = np.random.default_rng(seed).random((size, size)) < 0.1
    occ[0, 0] = occ[-1, -1] = False
    return np.packbits(occ.ravel()).tobytes(), occ


def build_store(path: str | FsPath, spec: SynthSpec,
                outcome: Callable[[str, int, int], SynthRun]) -> FsPath:
    """Write ``spec``'s runs (outcome(label, problem index, seed)) into a store at ``path``; the problem index runs
    over every map's problems (problem j of map i is index i * problems + j)."""
    path = FsPath(path)
    rows, keys = [], []
    with Store(path) as store:
        store.save_spec(spec.campaign, f'[campaign]\nname = "{spec.campaign}"\n', "synthetic")
        for i in range(spec.maps):
            packed, _ = _map_bits(spec.map_size, spec.map_seed + i)  # maps differ, so their problems do too
            store.save_map(spec.campaign, f"m-{i}", (spec.map_size, spec.map_size), "no-cut", packed)
        pts = json.dumps([[float(k), float(k % 7)] for k in range(spec.path_points)])
        hist = json.dumps([float(spec.path_points - k) for k in range(spec.path_points)])
        for label, planner in spec.labels.items():
            for i in range(spec.maps):
                for j in range(spec.problems):
                    index = i * spec.problems + j
                    s = 1 + (j % (spec.map_size - 2))
                    for seed in range(spec.seeds):
                        run = outcome(label, index, seed)
                        key = f"{label}|{i}|{j}|{seed}"
                        ok = run.length is not None
                        row = dict(
                            key=key, campaign=spec.campaign, experiment=spec.experiment, map="m", grid=f"m-{i}",
                            problem=f"m-{i}#{j}", corner="no-cut", start_x=0, start_y=s, goal_x=spec.map_size - 1,
                            goal_y=j // (spec.map_size - 2), optimum=10.0, planner=planner, planner_version=spec.version,
                            label=label, params="{}", smoother=None, seed=seed, status="solved" if ok else "failed",
                            valid=int(ok), reason="" if ok else "constructed failure", length=run.length,
                            turns=run.turns if ok else None, time_s=run.time_s, wall_s=run.time_s, iterations=1,
                            path=pts if ok else None, history=hist, info="{}", worker="synthetic", finished=0.0)
                        rows.append([row.get(c) for c in COLUMNS])
                        keys.append((spec.experiment, key))
        with store.db:
            store.db.execute("BEGIN")
            store.db.executemany(f"INSERT INTO runs ({', '.join(COLUMNS)}) VALUES ({', '.join('?' * len(COLUMNS))})",
                                 rows)
        store.set_current(spec.campaign, keys)
    return path
