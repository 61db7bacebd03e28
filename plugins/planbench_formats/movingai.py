"""Moving AI benchmark maps (.map) and scenarios (.scen), after Sturtevant (2012).

Terrain: ``.`` and ``G`` passable, ``S`` (swamp) passable, ``@ O T W`` blocked (water is blocked
unless a terrain model says otherwise). Scenario optima are octile lengths without corner cutting,
so a Moving AI map defaults to the ``no-cut`` rule.
"""
from __future__ import annotations

import math
import re
from pathlib import Path as FsPath

import numpy as np

from planbench.core.gridmap import GridMap
from planbench.errors import MapFormatError
from planbench.formats import MapFormat, ScenarioLine
from planbench_formats.text import read_text

PASSABLE = frozenset(".GS")
BLOCKED = frozenset("@OTW")


def _header_int(path: FsPath, lineno: int, line: str, key: str) -> int:
    parts = line.split()
    if len(parts) != 2 or parts[0] != key or not re.fullmatch(r"[0-9]{1,9}", parts[1]) or int(parts[1]) == 0:
        raise MapFormatError(f"{path}:{lineno}: expected '{key} N' with N a positive whole number")
    return int(parts[1])


class MovingAIMap(MapFormat):
    """Moving AI ``.map``: ``type octile``, ``height H``, ``width W``, ``map``, then H rows of W characters."""

    name = "movingai"
    suffixes = (".map",)
    writable = True

    def read(self, path: FsPath) -> GridMap:
        lines = read_text(path)
        if len(lines) < 4:
            raise MapFormatError(f"{path}: a Moving AI map needs the 4 header lines type/height/width/map, then rows")
        (n0, l0), (n1, l1), (n2, l2), (n3, l3) = lines[:4]
        if l0.split()[:1] != ["type"]:
            raise MapFormatError(f"{path}:{n0}: expected 'type octile' on the first line; is this a Moving AI .map file?")
        if l0.split() != ["type", "octile"]:
            raise MapFormatError(f"{path}:{n0}: map type {' '.join(l0.split()[1:]) or '(none)'!r} is not supported; "
                                 "planbench reads 8-connected square grids ('type octile') only")
        height = _header_int(path, n1, l1, "height")
        width = _header_int(path, n2, l2, "width")
        if l3.strip() != "map":
            raise MapFormatError(f"{path}:{n3}: expected the line 'map' before the rows")
        rows = [(n, ln.strip()) for n, ln in lines[4:]]
        if len(rows) != height:
            raise MapFormatError(f"{path}: the header declares height {height} but the file has {len(rows)} rows")
        occ = np.zeros((height, width), dtype=bool)
        for y, (lineno, row) in enumerate(rows):
            if len(row) != width:
                raise MapFormatError(f"{path}:{lineno}: the header declares width {width} but this row has {len(row)} cells")
            for x, ch in enumerate(row):
                if ch in BLOCKED:
                    occ[y, x] = True
                elif ch not in PASSABLE:
                    raise MapFormatError(
                        f"{path}:{lineno}: unknown terrain {ch!r} in column {x + 1}; Moving AI maps use . G S (free) and @ O T W (blocked)"
                    )
        return GridMap(occ, name=path.stem, source=str(path), diagonal="no-cut")

    def write(self, grid: GridMap, path: FsPath) -> None:
        rows = ["".join("@" if v else "." for v in row) for row in grid.occupied]
        head = ["type octile", f"height {grid.height}", f"width {grid.width}", "map"]
        FsPath(path).write_text("\n".join(head + rows) + "\n", encoding="utf-8")


def scenario_map(scen: FsPath, lineno: int, name: str) -> FsPath:
    """The map a scenario line names, which must lie beside the .scen file or below its folder.

    A scenario is data that may come from anywhere: it must not make us open ``/etc/passwd``."""
    folder = scen.resolve().parent
    target = (folder / name).resolve()
    if not target.is_relative_to(folder):
        raise MapFormatError(f"{scen}:{lineno}: the map a scenario names must be beside the .scen file or below its folder")
    if target.suffix.lower() != ".map":
        raise MapFormatError(f"{scen}:{lineno}: a scenario names a Moving AI .map file")
    if not target.is_file():
        raise MapFormatError(f"{scen}:{lineno}: the map file the scenario names is not there ({target})")
    return target


SCEN_VERSIONS = ("1", "1.0")  # the versions the benchmark's own files carry; others may lay their fields out otherwise


class MovingAIScen(MapFormat):
    """Moving AI ``.scen``: ``version 1`` then tab-separated lines bucket, map, w, h, sx, sy, gx, gy, optimum."""

    name = "movingai-scen"
    suffixes = (".scen",)

    def _lines(self, path: FsPath) -> list[tuple[int, list[str]]]:
        lines = read_text(path)
        first = lines[0][1].split()
        if first[:1] != ["version"]:
            raise MapFormatError(f"{path}:1: a .scen file starts with 'version 1'; is this a Moving AI scenario file?")
        if len(first) != 2 or first[1] not in SCEN_VERSIONS:
            raise MapFormatError(f"{path}:1: {' '.join(first)[:40]!r}: planbench reads Moving AI scenario files of "
                                 "'version 1' (9 fields a line); write the file in that version")
        out = []
        for lineno, ln in lines[1:]:
            parts = ln.strip().split("\t")
            if len(parts) != 9:
                parts = ln.split()
            if len(parts) != 9:
                raise MapFormatError(f"{path}:{lineno}: expected 9 tab-separated fields, got {len(parts)}")
            out.append((lineno, parts))
        if not out:
            raise MapFormatError(f"{path}: the scenario file holds no problems")
        return out

    def read(self, path: FsPath) -> GridMap:
        lineno, parts = self._lines(path)[0]
        map_path = scenario_map(path, lineno, parts[1])
        grid = MovingAIMap().read(map_path)
        if (grid.width, grid.height) != (_whole(path, lineno, parts[2], "width"), _whole(path, lineno, parts[3], "height")):
            raise MapFormatError(
                f"{path}:{lineno}: the scenario says {parts[2]}x{parts[3]} but {map_path.name} is {grid.width}x{grid.height}"
            )
        return grid

    def scenarios(self, path: FsPath) -> list[ScenarioLine]:
        out = []
        for i, (lineno, p) in enumerate(self._lines(path)):
            try:
                optimum = float(p[8])
            except ValueError:
                raise MapFormatError(f"{path}:{lineno}: field 9 (the optimal length) must be a number, got {p[8]!r}") from None
            if not (math.isfinite(optimum) and optimum >= 0):
                raise MapFormatError(f"{path}:{lineno}: field 9 (the optimal length) must be a finite number >= 0, got {p[8]!r}")
            whole = [_whole(path, lineno, p[k], what) for k, what in ((0, "bucket"), (4, "start x"), (5, "start y"),
                                                                       (6, "goal x"), (7, "goal y"))]
            out.append(ScenarioLine(start=(whole[1], whole[2]), goal=(whole[3], whole[4]), optimum=optimum,
                                    bucket=whole[0], index=i, line=lineno))
        return out


def _whole(path: FsPath, lineno: int, text: str, what: str) -> int:
    """A whole-number field of a scenario line (written as digits, as Moving AI writes them), or a MapFormatError."""
    t = text.strip()
    if not re.fullmatch(r"-?[0-9]{1,18}", t):
        raise MapFormatError(f"{path}:{lineno}: the {what} field must be a whole number written as digits, got {text!r}")
    return int(t)
