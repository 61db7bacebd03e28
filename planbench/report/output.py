"""The report folder: which files the report owns (a manifest), so it never overwrites or deletes a user's files.

`report -o DIR` writes into an empty or new folder, or into one that holds a manifest of an earlier
report (DIR/.planbench-report.json); any other non-empty folder is refused unless ``force``. Only
files listed in the previous manifest are replaced or, when a new report no longer writes them,
removed; everything else in DIR stays untouched. The manifest lists relative paths only (no times,
no hashes), so regenerating a committed report changes it only when the set of files changes.
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path as FsPath

from planbench.errors import ReportError

MANIFEST = ".planbench-report.json"
FORMATS = ("png", "svg", "pdf")
MANIFEST_KIND = "planbench-report"


@dataclass(frozen=True)
class ReportOptions:
    """Figure formats (the first one is embedded in index.html when it is PNG or SVG) and raster resolution."""

    formats: tuple[str, ...] = ("png",)
    dpi: int = 100
    force: bool = False
    show: tuple[str, ...] = ()  # problems a multi-problem entry's figures show (its problem names), over the spec's

    def __post_init__(self) -> None:
        fmts = tuple(dict.fromkeys(f.strip().lower().lstrip(".") for f in self.formats if f.strip()))
        bad = [f for f in fmts if f not in FORMATS]
        if not fmts or bad:
            raise ReportError(f"figure format {bad[0] if bad else '(none)'!r} is not one of {', '.join(FORMATS)}")
        object.__setattr__(self, "formats", fmts)
        if isinstance(self.dpi, bool) or not isinstance(self.dpi, int) or not 10 <= self.dpi <= 1200:
            raise ReportError(f"--dpi {self.dpi!r} must be a whole number from 10 to 1200")


def parse_formats(text: str) -> tuple[str, ...]:
    """'png,svg' or 'svg pdf' -> ('png', 'svg')."""
    return tuple(p for p in text.replace(",", " ").split() if p)


def read_manifest(out: FsPath) -> list[str] | None:
    """The files an earlier report wrote into ``out`` (relative paths), or None when it holds no manifest."""
    f = out / MANIFEST
    if not f.is_file():
        return None
    try:
        doc = json.loads(f.read_text(encoding="utf-8"))
        files = doc["files"]
        if doc.get("kind") != MANIFEST_KIND or not all(isinstance(x, str) for x in files):
            raise ValueError
    except (ValueError, KeyError, TypeError, OSError):
        raise ReportError(f"{f}: not a planbench report manifest; remove it or choose another folder") from None
    return [x for x in files if _inside(out, x)]


def _inside(out: FsPath, rel: str) -> bool:
    """A manifest entry may name only a file below the report folder (a tampered '../x' is ignored)."""
    p = FsPath(rel)
    return not p.is_absolute() and ".." not in p.parts and rel != MANIFEST


@dataclass
class ReportFolder:
    """Claims files in the report folder and records them; ``finish`` writes the manifest and drops stale own files."""

    root: FsPath
    force: bool = False
    previous: set[str] = field(default_factory=set)
    written: list[str] = field(default_factory=list)

    @classmethod
    def open(cls, out: str | FsPath, force: bool = False) -> "ReportFolder":
        root = FsPath(out)
        if root.exists() and not root.is_dir():
            raise ReportError(f"{root}: exists and is not a folder")
        previous = read_manifest(root) if root.is_dir() else None
        if previous is None and root.is_dir() and any(root.iterdir()) and not force:
            raise ReportError(f"{root}: folder is not empty and holds no earlier planbench report "
                              f"({MANIFEST}); choose a new folder, or pass --force to write beside its files")
        for sub in ("figures", "tables"):
            (root / sub).mkdir(parents=True, exist_ok=True)
        return cls(root, force, set(previous or ()))

    def claim(self, rel: str) -> FsPath:
        """The path to write ``rel`` to; refuses to overwrite a file that an earlier report did not write."""
        path = self.root / rel
        if path.exists() and rel not in self.previous and rel not in self.written and not self.force:
            raise ReportError(f"{path}: exists and was not written by planbench report; move it or pass --force")
        if rel not in self.written:
            self.written.append(rel)
        return path

    def finish(self) -> list[str]:
        """Write the manifest and remove files only an earlier report wrote (never a user's); returns the removed ones."""
        removed = []
        for rel in sorted(self.previous - set(self.written)):
            p = self.root / rel
            if p.is_file():
                p.unlink()
                removed.append(rel)
        self._write(self.written)
        return removed

    def abort(self) -> None:
        """After a failed report: keep owning what this and the earlier report wrote, so a rerun may replace it."""
        self._write(set(self.written) | self.previous)

    def _write(self, files) -> None:
        doc = {"kind": MANIFEST_KIND, "note": "files written by `planbench report`; it replaces or removes only these",
               "files": sorted(files)}
        (self.root / MANIFEST).write_text(json.dumps(doc, indent=1) + "\n", encoding="utf-8")
