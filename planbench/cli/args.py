"""Argument types and parsing helpers shared by every command: one-line errors, exit status 2."""
from __future__ import annotations

import argparse
import functools
import json
import math
import re
from pathlib import Path as FsPath
from typing import Any, Sequence

from planbench.errors import ParameterError, ProblemError
from planbench.seeds import SEED_MAX

EXIT_USAGE = 2


class Parser(argparse.ArgumentParser):
    """argparse that reports a usage error as one line, like every other planbench error."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        # Values such as `--start -1,0` or `--penalty -100` are values, not options: argparse knows only `-1` and `-.5`.
        self._negative_number_matcher = re.compile(r"^-(\d+(\.\d*)?|\.\d+)([eE][-+]?\d+)?(,\s*-?\d+(\.\d*)?)*$")

    def error(self, message: str):  # type: ignore[override]
        self.exit(EXIT_USAGE, f"planbench: error: {message} (see `{self.prog} --help`)\n")


def parse_cell(text: str, what: str) -> tuple[int, int]:
    """'X,Y' -> (x, y) cells, or a ProblemError showing the expected form."""
    parts = text.replace(" ", "").split(",")
    try:
        if len(parts) != 2:
            raise ValueError
        return int(parts[0]), int(parts[1])
    except ValueError:
        raise ProblemError(f"{what} {text!r} must be two whole numbers X,Y (x = column, y = row), e.g. 0,0") from None


def parse_params(items: Sequence[str] | None) -> dict[str, str]:
    """['k=v', ...] -> {'k': 'v'}; types are checked later against the planner's dataclass."""
    out: dict[str, str] = {}
    for item in items or ():
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise ParameterError(f"--param {item!r} must look like NAME=VALUE")
        out[key.strip()] = value.strip()
    return out


def strict_json(obj: Any) -> str:
    """JSON that every parser accepts: NaN and infinities become null."""
    def clean(v):
        if isinstance(v, float):
            return v if math.isfinite(v) else None
        if isinstance(v, dict):
            return {str(k): clean(x) for k, x in v.items()}
        if isinstance(v, (list, tuple)):
            return [clean(x) for x in v]
        if hasattr(v, "item") and type(v).__module__ == "numpy":  # numpy scalars, without importing numpy
            return clean(v.item())
        return v

    return json.dumps(clean(obj), allow_nan=False)


def real_number(unit: str, *, above: float | None = None, at_least: float | None = None, at_most: float | None = None):
    """An argparse type for a finite number of ``unit`` within the bounds given: the real-number twin of
    whole_number, so every measured argument (seconds, cells, radians, MiB) refuses bad input in the same words."""
    low = f"({above:g}" if above is not None else f"[{at_least:g}" if at_least is not None else None
    if low is not None and at_most is not None:
        shown = f" in {low}, {at_most:g}]"
    elif low is not None:
        shown = f" {'>' if above is not None else '>='} {low[1:]}"
    else:
        shown = f" <= {at_most:g}" if at_most is not None else ""

    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a number of {unit}") from None
        if not (math.isfinite(v) and (above is None or v > above) and (at_least is None or v >= at_least)
                and (at_most is None or v <= at_most)):
            raise argparse.ArgumentTypeError(f"must be a finite number of {unit}{shown}, got {text!r}")
        return v

    return parse


positive_seconds = real_number("seconds", above=0)
robot_radius_cells = real_number("cells", at_least=0)  # a disc robot's radius (0 = a point)


def heading_radians(text: str) -> float:
    """argparse type: a yaw in radians (screen axes, y down), bounded and wrapped as a spec's headings are
    (``usable_heading``), so the planner and the referee see the same angle."""
    from planbench.core.model import usable_heading

    v = real_number("radians")(text)
    try:
        return usable_heading(v, "the heading")
    except ProblemError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def time_limit_seconds(text: str) -> float:
    """argparse type: a time limit, 0 < seconds <= MAX_TIME_LIMIT (what the operating system's timers hold)."""
    from planbench.processes import MAX_TIME_LIMIT

    v = positive_seconds(text)
    if v > MAX_TIME_LIMIT:
        raise argparse.ArgumentTypeError(f"{text!r} is more than the {MAX_TIME_LIMIT:g} s (about "
                                         f"{MAX_TIME_LIMIT / 86400:.1f} days) a time limit may be")
    return v


def mebibytes(text: str) -> float:
    """argparse type: a memory limit in MiB, MIN_MEMORY_LIMIT <= MiB <= MAX_MEMORY_LIMIT."""
    from planbench.processes import MAX_MEMORY_LIMIT, MIN_MEMORY_LIMIT

    return real_number("MiB", at_least=MIN_MEMORY_LIMIT, at_most=MAX_MEMORY_LIMIT)(text)


def whole_number(low: int, high: int | None = None, shown: str | None = None):
    """An argparse type for a whole number in low..high (no upper bound when high is None); ``shown`` writes the
    range in the error (e.g. '2**63-1'). One factory, so every count and seed argument says the same thing."""
    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
        if high is None and v < low:
            raise argparse.ArgumentTypeError(f"must be >= {low}, got {v}")
        if high is not None and not low <= v <= high:
            raise argparse.ArgumentTypeError(f"must be between {low} and {shown or f'{high:,}'}, got {text}")
        return v

    return parse


run_seed = whole_number(0, SEED_MAX, "2**63-1")  # a run seed, used whole, never reduced
workers = whole_number(1)  # worker processes


def one_line(fn):
    """A command whose store or output fails underneath it (a damaged page, a full disk, `ulimit -f`, a read-only
    file) ends with one line naming the file, as any other bad input, not with an internal error."""
    @functools.wraps(fn)
    def run(args) -> int:
        import sqlite3

        from planbench.errors import PlanbenchError

        try:
            return fn(args)
        except sqlite3.DatabaseError as exc:
            from planbench.harness.store import sqlite_error

            raise sqlite_error(_store_of(args), exc, writing=True) from None
        except OSError as exc:
            if isinstance(exc, (BrokenPipeError, ConnectionError)):
                raise
            where = exc.filename or getattr(args, "output", None) or getattr(args, "store", None) or ""
            raise PlanbenchError(f"{where}: cannot write ({exc.strerror or exc}); check the disk, the folder's "
                                 "permissions and `ulimit -f`") from None
    return run


def _store_of(args) -> FsPath:
    """The store a command uses: --store, else the one its spec names by default."""
    if getattr(args, "store", None):
        return FsPath(args.store)
    spec = getattr(args, "spec", None)
    if spec:
        return FsPath(spec).with_suffix(".tune.sqlite" if getattr(args, "command", "") == "tune" else ".sqlite")
    return FsPath("the store")
