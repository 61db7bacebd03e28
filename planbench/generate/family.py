"""A family's keys and its maps: what a spec's ``generate = ...`` entry and ``planbench generate`` both build."""
from __future__ import annotations

import hashlib
import re
from dataclasses import dataclass

import numpy as np

from planbench.core.gridmap import CORNER_RULES, GridMap
from planbench.errors import SpecError
from planbench.generate.maps import maze_map, random_map, rooms_map
from planbench.generate.problems import pick_problems
from planbench.seeds import INT64_MAX

# kind -> (its shape key, the key's type, its bounds, its default)
KINDS: dict[str, tuple[str, type, tuple[float, float], float]] = {
    "random": ("density", float, (0.0, 0.9), 0.2),
    "maze": ("corridor", int, (1, 64), 1),
    "rooms": ("room", int, (2, 256), 8),
}
MIN_SIZE, MAX_SIZE = 4, 4096
MAX_COUNT, MAX_PROBLEMS = 10_000, 10_000
MAX_TOTAL = 100_000  # problems of one family (each drawn with a Dijkstra from its start)
NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._+-]*", re.ASCII)
FEWER = {"random": "lower the density", "maze": "widen the corridors", "rooms": "enlarge the rooms"}
ATTEMPTS = 100
DEFAULT_PROBLEMS = 10  # per map, in a spec and on the command line alike


@dataclass(frozen=True)
class Family:
    """The keys of a generated family; the same keys always give the same maps and problems."""

    kind: str
    name: str
    width: int
    height: int
    shape: float  # density (random), corridor width (maze) or room size (rooms)
    count: int = 1
    problems: int = 1
    seed: int = 0
    corner: str = "no-cut"

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not NAME.fullmatch(self.name):
            raise SpecError(f"family name {self.name!r} must be ASCII letters, digits and . _ + -, starting with a letter "
                            "or digit (it names the files NAME-i.map)")
        if self.kind not in KINDS:
            raise SpecError(f"unknown map family {self.kind!r}; use one of: {', '.join(KINDS)}")
        key, typ, (low, high), _ = KINDS[self.kind]
        for what, v, lo, hi in (("width", self.width, MIN_SIZE, MAX_SIZE), ("height", self.height, MIN_SIZE, MAX_SIZE),
                                ("count", self.count, 1, MAX_COUNT), ("problems", self.problems, 1, MAX_PROBLEMS)):
            if not lo <= v <= hi:
                raise SpecError(f"family {self.name!r}: {what} must be between {lo} and {hi}, got {v}")
        if self.count * self.problems > MAX_TOTAL:
            raise SpecError(f"family {self.name!r}: count x problems = {self.count * self.problems} is more than "
                            f"{MAX_TOTAL} problems; split it into several families")
        if not low <= self.shape <= high or (typ is int and self.shape != int(self.shape)):
            raise SpecError(f"family {self.name!r}: {key} must be {'a whole number ' if typ is int else ''}between "
                            f"{low:g} and {high:g} for {self.kind} maps, got {self.shape:g}")
        if self.kind != "random" and self.shape + 2 > min(self.width, self.height):
            raise SpecError(f"family {self.name!r}: {key} {self.shape:g} needs a map of at least {self.shape + 2:g} cells a side")
        object.__setattr__(self, "shape", typ(self.shape))  # density 0 and 0.0 are one family (the seed hashes its repr)
        if self.corner not in CORNER_RULES:
            raise SpecError(f"family {self.name!r}: corner must be one of {', '.join(CORNER_RULES)}, got {self.corner!r}")
        if not 0 <= self.seed <= INT64_MAX:
            raise SpecError(f"family {self.name!r}: seed must be between 0 and 2**63 - 1, got {self.seed}")

    def map_name(self, index: int) -> str:
        return f"{self.name}-{index}"

    def rng(self, index: int, attempt: int) -> np.random.Generator:
        """The generator of map ``index``: seeded from every key that shapes the map, so no two families share draws.

        The corner rule is not one of them: the same keys under ``cut`` and ``no-cut`` draw the same maps (a map
        that cannot hold the problems under one rule is drawn again for that rule only), so the two rules compare
        on one set of maps."""
        tag = f"{self.kind}|{self.width}|{self.height}|{self.shape!r}".encode()
        words = [int.from_bytes(hashlib.sha256(tag).digest()[:8], "little"), self.seed, index, attempt]
        return np.random.default_rng(np.random.SeedSequence(words))


@dataclass(frozen=True)
class GeneratedMap:
    """One map of a family and its problems (start, goal cells), in the family's order."""

    grid: GridMap
    problems: tuple[tuple[tuple[int, int], tuple[int, int]], ...]


def _occupancy(f: Family, rng: np.random.Generator) -> np.ndarray:
    if f.kind == "random":
        return random_map(rng, f.width, f.height, float(f.shape))
    if f.kind == "maze":
        return maze_map(rng, f.width, f.height, int(f.shape))
    return rooms_map(rng, f.width, f.height, int(f.shape))


def generate_family(f: Family) -> list[GeneratedMap]:
    """The family's ``count`` maps with ``problems`` connected problems each; a map that cannot hold them (too
    dense a random draw) is drawn again from the next attempt's seed, deterministically."""
    out = []
    for i in range(f.count):
        for attempt in range(ATTEMPTS):
            rng = f.rng(i, attempt)
            grid = GridMap(_occupancy(f, rng), name=f.map_name(i), diagonal=f.corner)
            pairs = pick_problems(grid, f.problems, rng)
            if len(pairs) == f.problems:
                out.append(GeneratedMap(grid, tuple(pairs)))
                break
        else:
            raise SpecError(f"family {f.name!r}: map {i} could not hold {f.problems} distinct connected problems in "
                            f"{ATTEMPTS} draws; {FEWER[f.kind]}, ask for fewer problems, or enlarge the map")
    return out
