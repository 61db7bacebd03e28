"""The map-format and metric plugin interfaces, and loading a map file by its suffix."""
from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from pathlib import Path as FsPath
from typing import Callable, ClassVar, Mapping

from planbench.core.gridmap import GridMap
from planbench.errors import MapFormatError, PluginError


@dataclass(frozen=True)
class ScenarioLine:
    """One problem of a scenario file (Moving AI .scen): cells, optional known optimum, bucket."""

    start: tuple[int, int]
    goal: tuple[int, int]
    optimum: float | None = None
    bucket: int = 0
    index: int = 0


class MapFormat(ABC):
    """Reads (and optionally writes) one map file format; chosen by file suffix."""

    name: ClassVar[str]
    suffixes: ClassVar[tuple[str, ...]]
    writable: ClassVar[bool] = False

    @abstractmethod
    def read(self, path: FsPath) -> GridMap:
        """The map in ``path``; raise MapFormatError with the file, line and fix on bad input."""

    def write(self, grid: GridMap, path: FsPath) -> None:
        raise PluginError(f"map format {self.name!r} cannot write files")

    def scenarios(self, path: FsPath) -> list[ScenarioLine]:
        """Problems stored in the file, for formats that carry them (none by default)."""
        return []


@dataclass(frozen=True)
class Metric:
    """A per-path metric the harness computes the same way for every planner."""

    name: str
    fn: Callable  # fn(path: Path, problem: Problem) -> float
    doc: str = ""


def format_for(path: FsPath, formats: dict[str, MapFormat]) -> MapFormat:
    """The registered format whose suffix matches ``path``, or a MapFormatError listing the known suffixes."""
    suffix = "".join(path.suffixes[-1:]).lower()
    for fmt in formats.values():
        if suffix in fmt.suffixes:
            return fmt
    known = sorted({s for f in formats.values() for s in f.suffixes})
    raise MapFormatError(f"{path}: no map format reads {suffix or 'files without a suffix'!r}; known suffixes: {', '.join(known)}")


def read_map(path: str | FsPath, formats: Mapping[str, MapFormat] | None = None, diagonal: str | None = None) -> GridMap:
    """Load a map file with the format its suffix names (the installed formats by default); ``diagonal`` overrides
    the file's corner rule."""
    if formats is None:
        from planbench.registry import registry

        formats = registry().formats
    p = FsPath(path)
    if not p.is_file():
        raise MapFormatError(f"{p}: no such map file")
    grid = format_for(p, formats).read(p)
    return grid.with_diagonal(diagonal) if diagonal else grid
