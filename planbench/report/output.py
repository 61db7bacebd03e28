"""The report folder: which files the report owns (a manifest), so it never overwrites or deletes a user's files.

`report -o DIR` writes into an empty or new folder, or into one that holds a manifest of an earlier
report (DIR/.planbench-report.json); any other non-empty folder is refused unless ``force``. Only
files listed in the previous manifest are replaced or, when a new report no longer writes them,
removed; everything else in DIR stays untouched. The manifest lists relative paths only (no times,
no hashes), so regenerating a committed report changes it only when the set of files changes.

The manifest is rewritten (atomically) each time the report claims a file, so a report killed half-way
still owns what it wrote and its rerun replaces it. Nothing is written or removed through a symbolic
link, and a manifest entry is believed only when it names a file of the shape a report writes
(report.md, index.html, figures/NAME.png|svg|pdf, tables/NAME.csv|tex) that is a regular file here.
"""
from __future__ import annotations

import hashlib
import json
import os
import re
import tempfile
from dataclasses import dataclass, field
from pathlib import Path as FsPath
from typing import Iterable

from planbench.errors import ReportError

MANIFEST = ".planbench-report.json"
FORMATS = ("png", "svg", "pdf")
MANIFEST_KIND = "planbench-report"
SUBFOLDERS = ("figures", "tables")
OWNED = re.compile(r"(report\.md|index\.html|figures/[A-Za-z0-9][A-Za-z0-9._-]*\.(png|svg|pdf|csv)|"
                   r"tables/[A-Za-z0-9][A-Za-z0-9._-]*\.(csv|tex))")


@dataclass(frozen=True)
class FolderRule:
    """What a tool's output folder holds: its manifest's name and kind, the shape of the files it owns, its
    subfolders; the report's and the explorer's export share one folder-handling code under two rules."""

    manifest: str
    kind: str
    owned: re.Pattern
    subfolders: tuple[str, ...]
    tool: str


REPORT = FolderRule(MANIFEST, MANIFEST_KIND, OWNED, SUBFOLDERS, "planbench report")


def slug(text: str) -> str:
    """Lower-case ASCII words joined by '-': the readable part of a file name."""
    return re.sub(r"[^a-z0-9]+", "-", text.lower()).strip("-")


def md_text(text: str) -> str:
    """Markdown text with HTML taken literally: names from a spec (labels, maps) may hold ``<script>``; `code spans` are
    already literal and stay as written."""
    parts = re.split(r"(`[^`]*`)", str(text))
    return "".join(p if p.startswith("`") and p.endswith("`") and len(p) > 1 else
                   p.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;") for p in parts)


def file_stems(keys: Iterable[tuple[str, str | None]]) -> dict[tuple[str, str | None], str]:
    """A file-name stem per (experiment, entry) (entry None: the experiment's own files), unique within one report.

    The stem is slug("experiment-entry"); where two keys share a slug ("Map A" and "map-a"; experiments "" and "!!") or
    the slug is empty, each of them gets a short hash of its exact names as well, so no report file stands for two."""
    keys = list(dict.fromkeys(keys))
    base = {k: slug(k[0] if k[1] is None else f"{k[0]}-{k[1]}") for k in keys}
    count: dict[str, int] = {}
    for b in base.values():
        count[b] = count.get(b, 0) + 1
    out = {}
    for k, b in base.items():
        if count[b] > 1 or not b:
            tag = hashlib.sha256(json.dumps(list(k)).encode()).hexdigest()[:8]
            b = f"{b}-{tag}" if b else tag
        out[k] = b
    return out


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


def read_manifest(out: FsPath, rule: FolderRule = REPORT) -> list[str] | None:
    """The files an earlier report wrote into ``out`` (relative paths), or None when it holds no manifest."""
    f = out / rule.manifest
    if not f.is_file():
        return None
    try:
        doc = json.loads(f.read_text(encoding="utf-8"))
        files = doc["files"]
        if doc.get("kind") != rule.kind or not all(isinstance(x, str) for x in files):
            raise ValueError
    except (ValueError, KeyError, TypeError, OSError):
        raise ReportError(f"{f}: not a {rule.tool} manifest; remove it or choose another folder") from None
    return [x for x in files if _inside(out, x, rule)]


def _inside(out: FsPath, rel: str, rule: FolderRule = REPORT) -> bool:
    """A manifest entry is believed only for a file of the shape a report writes (a tampered '../x', 'tables/../../x' or
    an entry below another folder is ignored); whether it is a regular file here is checked where it is used."""
    return bool(rule.owned.fullmatch(rel))


def _no_links(root: FsPath, rule: FolderRule = REPORT) -> None:
    """The report folder's own parts must not be symbolic links: writing or removing through one reaches outside."""
    for sub in (rule.manifest, *rule.subfolders):
        if (root / sub).is_symlink():
            raise ReportError(f"{root / sub}: is a symbolic link; {rule.tool} never writes or removes through a "
                              "link (it could reach outside its folder); remove the link or choose another folder")
    for sub in rule.subfolders:
        if (root / sub).exists() and not (root / sub).is_dir():
            raise ReportError(f"{root / sub}: exists and is not a folder; {rule.tool} writes its {sub} there")


@dataclass
class ReportFolder:
    """Claims files in the report folder and records them; ``finish`` writes the manifest and drops stale own files."""

    root: FsPath
    force: bool = False
    previous: set[str] = field(default_factory=set)
    written: list[str] = field(default_factory=list)
    stems: dict = field(default_factory=dict)
    rule: FolderRule = REPORT

    @classmethod
    def open(cls, out: str | FsPath, force: bool = False, rule: FolderRule = REPORT) -> "ReportFolder":
        root = FsPath(out)
        if root.exists() and not root.is_dir():
            raise ReportError(f"{root}: exists and is not a folder")
        if root.is_dir():
            _no_links(root, rule)
        previous = read_manifest(root, rule) if root.is_dir() else None
        if previous is None and root.is_dir() and any(root.iterdir()) and not force:
            raise ReportError(f"{root}: folder is not empty and holds no earlier {rule.tool} output "
                              f"({rule.manifest}); choose a new folder, or pass --force to write beside its files")
        try:
            for sub in rule.subfolders:
                (root / sub).mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise ReportError(f"{root}: cannot create the folder ({exc.strerror or exc}); choose one you can write") from None
        folder = cls(root, force, set(previous or ()), rule=rule)
        folder._write(folder.previous)  # from now on the folder is a report's: a killed report's rerun needs no --force
        return folder

    def name(self, experiment: str, entry: str | None = None) -> str:
        """The file-name stem of an experiment's (or one of its entries') tables and figures; unique per report once
        ``reserve`` has seen every (experiment, entry) of it."""
        key = (experiment, entry)
        if key not in self.stems:
            self.stems = file_stems([*self.stems, key])
        return self.stems[key]

    def reserve(self, keys: Iterable[tuple[str, str | None]]) -> None:
        """Every (experiment, entry) this report will name, so that colliding names are told apart from the start."""
        self.stems = file_stems(keys)

    def claim(self, rel: str) -> FsPath:
        """The path to write ``rel`` to; refuses to overwrite a file that an earlier report did not write."""
        path = self.root / rel
        if path.is_symlink():
            raise ReportError(f"{path}: is a symbolic link; {self.rule.tool} never writes through a link (it could reach "
                              "outside its folder); remove it")
        if path.exists() and rel not in self.previous and rel not in self.written and not self.force:
            raise ReportError(f"{path}: exists and was not written by {self.rule.tool}; move it or pass --force")
        if rel not in self.written:
            self.written.append(rel)
            self._write(set(self.written) | self.previous)
        return path

    def finish(self) -> list[str]:
        """Write the manifest and remove files only an earlier report wrote (never a user's); returns the removed ones."""
        removed = []
        for rel in sorted(self.previous - set(self.written)):
            p = self.root / rel
            if _inside(self.root, rel, self.rule) and not p.is_symlink() and not p.parent.is_symlink() and p.is_file():
                p.unlink()
                removed.append(rel)
        self._write(self.written)
        return removed

    def abort(self) -> None:
        """After a failed report: keep owning what this and the earlier report wrote, so a rerun may replace it."""
        self._write(set(self.written) | self.previous)

    def _write(self, files) -> None:
        doc = {"kind": self.rule.kind, "note": f"files written by `{self.rule.tool}`; it replaces or removes only these",
               "files": sorted(files)}
        fd, tmp = tempfile.mkstemp(prefix=f".{self.rule.kind}-", suffix=".tmp", dir=self.root)
        try:
            with os.fdopen(fd, "w", encoding="utf-8") as fh:
                fh.write(json.dumps(doc, indent=1) + "\n")
            os.replace(tmp, self.root / self.rule.manifest)  # atomic: a killed report leaves the old manifest or the new one
        except BaseException:
            if os.path.exists(tmp):
                os.unlink(tmp)
            raise
