"""The map-format and metric plugin interfaces, and loading a map file by its suffix."""
from __future__ import annotations

import errno
import threading
from abc import ABC, abstractmethod
from dataclasses import dataclass
from pathlib import Path as FsPath
from typing import Callable, ClassVar, Mapping

from planbench.core.gridmap import GridMap
from planbench.errors import MapFormatError, PlanbenchError, PluginError


@dataclass(frozen=True)
class ScenarioLine:
    """One problem of a scenario file (Moving AI .scen): cells, optional known optimum, bucket."""

    start: tuple[int, int]
    goal: tuple[int, int]
    optimum: float | None = None
    bucket: int = 0
    index: int = 0
    line: int = 0  # its line number in the file (1 = the first line), for messages; 0 when the format does not say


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
    warm_up: Callable | None = None  # () -> None, once per process before the first run; None: fn on a tiny path


def format_for(path: FsPath, formats: dict[str, MapFormat]) -> MapFormat:
    """The registered format whose suffix matches ``path``, or a MapFormatError listing the known suffixes."""
    suffix = "".join(path.suffixes[-1:]).lower()
    for fmt in formats.values():
        if suffix in fmt.suffixes:
            return fmt
    known = sorted({s for f in formats.values() for s in f.suffixes})
    raise MapFormatError(f"{path}: no map format reads {suffix or 'files without a suffix'!r}; known suffixes: {', '.join(known)}")


def require_map_file(path: str | FsPath) -> FsPath:
    """``path`` as a readable map file, or a MapFormatError saying what it is instead (missing, a folder, a link loop)."""
    p = FsPath(path)
    try:
        p.stat()
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            raise MapFormatError(f"{p}: is a symbolic link that loops (or nests too deep); point it at a map file") from None
        if exc.errno == errno.ENAMETOOLONG:
            raise MapFormatError(f"{str(p)[:80]}...: the file name is too long") from None
        if exc.errno in (errno.ENOENT, errno.ENOTDIR):
            raise MapFormatError(f"{p}: no such map file") from None
        raise MapFormatError(f"{p}: cannot read the map file ({exc.strerror or exc})") from None
    if p.is_dir():
        raise MapFormatError(f"{p}: is a folder, not a map file; give one of the map files in it")
    if not p.is_file():
        raise MapFormatError(f"{p}: is not a regular file; give a map file")
    return p


TRUSTED_FORMATS = ("planbench", "planbench_formats")  # packages whose formats read in the command's own process


def _plugin_of(fmt: MapFormat) -> str:
    return f"map format {fmt.name!r} (plugin {type(fmt).__module__.split('.')[0]})"


def _read_forked(fmt: MapFormat, p: FsPath, time_limit: float | None, box: dict) -> None:
    """``fmt.read(p)`` in a forked child whose result comes back pickled: a plugin that ends its process (``os._exit``,
    a crash) or hangs past ``time_limit`` is a PluginError naming it, not the end of the command."""
    import os
    import pickle
    import select
    import signal
    import time

    r, w = os.pipe()
    pid = os.fork()
    if pid == 0:  # the child: read, send, leave without running the parent's clean-up
        try:
            os.close(r)
            try:
                reply = pickle.dumps(("grid", fmt.read(p)))
            except BaseException as exc:
                try:
                    reply = pickle.dumps(("error", exc))
                except Exception:
                    reply = pickle.dumps(("error", PluginError(f"{type(exc).__name__}: {str(exc)[:300]}")))
            view = memoryview(reply)
            while view:
                view = view[os.write(w, view):]
        finally:
            os._exit(0)
    os.close(w)
    chunks, deadline = [], None if time_limit is None else time.monotonic() + time_limit
    try:
        while True:
            wait = None if deadline is None else max(0.0, deadline - time.monotonic())
            if not select.select([r], [], [], wait)[0]:
                os.kill(pid, signal.SIGKILL)
                raise PluginError(f"{p}: {_plugin_of(fmt)} did not read the file within {time_limit:g} s; the format "
                                  "plugin hangs (or the map is far too large)")
            chunk = os.read(r, 1 << 20)
            if not chunk:
                break
            chunks.append(chunk)
    finally:
        os.close(r)
        _, status = os.waitpid(pid, 0)
    if not chunks:
        how = (f"was killed by signal {os.WTERMSIG(status)}" if os.WIFSIGNALED(status)
               else f"ended its process (exit status {os.waitstatus_to_exitcode(status)})")
        raise PluginError(f"{p}: {_plugin_of(fmt)} {how} while reading the file; fix or uninstall the plugin")
    kind, value = pickle.loads(b"".join(chunks))
    box[kind] = value


def read_with(fmt: MapFormat, p: FsPath, time_limit: float | None = None) -> GridMap:
    """``fmt.read(p)`` with a plugin's own failure (any exception but a PlanbenchError) reported as the plugin's, and
    with ``time_limit`` seconds at most (a format plugin that hangs must not hang the command). A format from outside
    planbench reads in a forked child, so one that ends its process is one error line too."""
    box: dict = {}

    def call() -> None:
        try:
            box["grid"] = fmt.read(p)
        except BaseException as exc:  # handed to the caller's thread
            box["error"] = exc

    if type(fmt).__module__.split(".")[0] not in TRUSTED_FORMATS and hasattr(__import__("os"), "fork"):
        _read_forked(fmt, p, time_limit, box)
    elif time_limit is None:
        call()
    else:
        worker = threading.Thread(target=call, name=f"read-{fmt.name}", daemon=True)
        worker.start()
        worker.join(time_limit)
        if worker.is_alive():
            raise PluginError(f"{p}: map format {fmt.name!r} did not read the file within {time_limit:g} s; "
                              "the format plugin hangs (or the map is far too large)")
    exc = box.get("error")
    if isinstance(exc, (PlanbenchError, KeyboardInterrupt)):
        raise exc
    if exc is not None:
        raise PluginError(f"{p}: map format {fmt.name!r} failed: {type(exc).__name__}: {str(exc)[:300]}") from None
    grid = box.get("grid")
    if not isinstance(grid, GridMap):
        raise PluginError(f"{p}: map format {fmt.name!r} returned {type(grid).__name__}, not a GridMap")
    return grid


def read_map(path: str | FsPath, formats: Mapping[str, MapFormat] | None = None, diagonal: str | None = None,
             time_limit: float | None = None) -> GridMap:
    """Load a map file with the format its suffix names (the installed formats by default); ``diagonal`` overrides
    the file's corner rule."""
    if formats is None:
        from planbench.registry import registry

        formats = registry().formats
    p = require_map_file(path)
    grid = read_with(format_for(p, formats), p, time_limit)
    return grid.with_diagonal(diagonal) if diagonal else grid
