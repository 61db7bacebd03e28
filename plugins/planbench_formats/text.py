"""The 0/1 text matrix: one line per grid row (row 0 first), ``1`` = obstacle, ``0`` = free."""
from __future__ import annotations

import re
from pathlib import Path as FsPath

import numpy as np

from planbench.core.gridmap import GridMap
from planbench.errors import MapFormatError
from planbench.formats import MapFormat

_SEP = re.compile(r"[\s,;]+")


def read_text(path: FsPath) -> list[tuple[int, str]]:
    """Non-blank lines with their 1-based numbers; a file that is not UTF-8 text is a MapFormatError."""
    try:
        text = path.read_text(encoding="utf-8-sig")
    except UnicodeDecodeError:
        raise MapFormatError(f"{path}: not a text file (not UTF-8); is this the right format?") from None
    lines = [(i + 1, ln.rstrip("\r\n")) for i, ln in enumerate(text.splitlines())]
    lines = [(n, ln) for n, ln in lines if ln.strip()]
    if not lines:
        raise MapFormatError(f"{path}: the file is empty; a map needs at least one row")
    return lines


class TextMatrixFormat(MapFormat):
    """0/1 text matrix; cells may be written together (``0110``) or separated by spaces or commas."""

    name = "text"
    suffixes = (".txt", ".grid")
    writable = True

    def read(self, path: FsPath) -> GridMap:
        rows = []
        for lineno, line in read_text(path):
            body = line.strip()
            tokens = [t for t in _SEP.split(body) if t] if _SEP.search(body) else list(body)
            for col, tok in enumerate(tokens):
                if tok not in ("0", "1"):
                    raise MapFormatError(
                        f"{path}:{lineno}: unknown cell {tok!r} in column {col + 1}; text maps use only 0 (free) and 1 (obstacle)"
                    )
            if rows and len(tokens) != len(rows[0][1]):
                raise MapFormatError(
                    f"{path}:{lineno}: ragged rows: this row has {len(tokens)} cells, row 1 has {len(rows[0][1])}"
                )
            rows.append((lineno, tokens))
        occ = np.array([[t == "1" for t in toks] for _, toks in rows], dtype=bool)
        return GridMap(occ, name=path.stem, source=str(path))

    def write(self, grid: GridMap, path: FsPath) -> None:
        lines = ["".join("1" if v else "0" for v in row) for row in grid.occupied]
        FsPath(path).write_text("\n".join(lines) + "\n", encoding="utf-8")
