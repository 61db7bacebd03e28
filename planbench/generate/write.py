"""Write a family as Moving AI files: NAME-i.map and NAME-i.scen (optimal lengths from the oracle), and its keys."""
from __future__ import annotations

import json
import os
import shutil
import tempfile
import tomllib
from pathlib import Path as FsPath

from planbench.core.model import Problem
from planbench.errors import SpecError
from planbench.generate.family import KINDS, MAX_COUNT, Family, generate_family
from planbench.generate.problems import bucket_of


def scen_lines(map_file: str, gm, optimum_of) -> list[str]:
    """Moving AI scenario lines (bucket, map, width, height, start, goal, optimum) for one generated map."""
    lines = ["version 1"]
    for start, goal in gm.problems:
        best = float(optimum_of(Problem(gm.grid, start, goal)))
        lines.append("\t".join(map(str, (bucket_of(best), map_file, gm.grid.width, gm.grid.height, *start, *goal,
                                         f"{best:.8f}"))))
    return lines


def write_family(f: Family, out_dir: str | FsPath, force: bool = False) -> list[FsPath]:
    """Write every map of the family and its scenarios into ``out_dir``; returns the files written.

    The .scen optima are under the family's corner rule (Moving AI's own are no-cut): NAME.family.toml
    records the keys, a ready [[experiments.maps]] entry per map included, so the files say how they were made.
    Existing files are never overwritten unless ``force``."""
    from planbench.oracle import optimum
    from planbench.registry import registry

    writer = registry().formats["movingai"]
    out = FsPath(out_dir)
    if out.exists() and not out.is_dir():
        raise SpecError(f"{out}: is a file; give a folder for the generated maps")
    maps = generate_family(f)
    targets = [out / f"{gm.grid.name}{ext}" for gm in maps for ext in (".map", ".scen")] + [out / f"{f.name}.family.toml"]
    clash = [t for t in targets if t.exists()]
    if clash and not force:
        raise SpecError(f"{clash[0]}: already exists ({len(clash)} of the {len(targets)} files would be replaced); "
                        "choose another folder or name, or pass --force")
    created = not out.exists()
    try:
        out.mkdir(parents=True, exist_ok=True)
        stage = FsPath(tempfile.mkdtemp(prefix=f".{f.name}.partial-", dir=out))
    except OSError as exc:
        raise SpecError(f"{out}: cannot write the family there ({exc.strerror or exc}); choose a folder you can write") from None
    try:  # every file is written in a staging folder first: a full disk or `ulimit -f` leaves no partial family
        entries = []
        for gm in maps:
            mp, sc = stage / f"{gm.grid.name}.map", stage / f"{gm.grid.name}.scen"
            writer.write(gm.grid, mp)
            sc.write_text("\n".join(scen_lines(mp.name, gm, optimum)) + "\n", encoding="utf-8")
            entries.append(f"[[experiments.maps]]\nscen = {json.dumps(sc.name)}\nname = {json.dumps(gm.grid.name)}\n"
                           f"corner = {json.dumps(f.corner)}\n")
        key = KINDS[f.kind][0]
        keys = (f"# planbench generate {f.kind}: these keys regenerate the files bit for bit.\n"
                f"generate = {json.dumps(f.kind)}\nname = {json.dumps(f.name)}\nsize = [{f.width}, {f.height}]\n{key} = {f.shape!r}\n"
                f"count = {f.count}\nproblems = {f.problems}\nseed = {f.seed}\ncorner = {json.dumps(f.corner)}\n\n"
                "# The same problems from the files, for a spec beside them:\n" + "\n".join("# " + ln for e in entries for ln in e.splitlines()))
        (stage / f"{f.name}.family.toml").write_text(keys + "\n", encoding="utf-8")
        stale = _stale_maps(out, f) if force else []
        for t in targets:  # renames within one folder: they cannot run out of space
            os.replace(stage / t.name, t)
        for old in stale:  # maps only the earlier family of this name wrote, beyond this family's count
            old.unlink()
    except OSError as exc:
        raise SpecError(f"{out}: cannot write the family there ({exc.strerror or exc}); choose a folder you can write; "
                        "no file of the family was left behind") from None
    finally:
        shutil.rmtree(stage, ignore_errors=True)
        if created and not any(out.iterdir()):
            out.rmdir()
    return targets


def _stale_maps(out: FsPath, f: Family) -> list[FsPath]:
    """NAME-k.map/.scen that the earlier family of this name wrote (its NAME.family.toml says how many maps it had)
    and this one does not: a file of the user's that matches the pattern is never among them."""
    meta = out / f"{f.name}.family.toml"
    try:
        doc = tomllib.loads(meta.read_text(encoding="utf-8"))
        before = doc["count"] if doc.get("name") == f.name and isinstance(doc.get("count"), int) else 0
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError, KeyError):
        return []
    return [p for k in range(f.count, min(before, MAX_COUNT)) for p in (out / f"{f.name}-{k}.map", out / f"{f.name}-{k}.scen")
            if p.is_file() and not p.is_symlink()]
