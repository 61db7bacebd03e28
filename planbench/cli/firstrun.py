"""The one-line note that numba is compiling (the first run after set-up takes a minute, and should say so)."""
from __future__ import annotations

import os
import sys

NOTE = "planbench: compiling planbench's kernels (first run only)"


def uncompiled_modules(prefixes: tuple[str, ...] = ("planbench",)) -> list[str]:
    """Loaded planbench modules with numba kernels (``cache=True``) none of which has an on-disk cache yet.

    A module counts as compiled once any of its kernels is cached (inlined helpers never are on their own).
    Reads numba's cache index path, an internal of numba: when it is not found the module is skipped, never
    an error (the note is a courtesy)."""
    found: dict[str, bool] = {}
    for name, module in list(sys.modules.items()):
        if not name.startswith(prefixes) or module is None:
            continue
        for obj in list(vars(module).values()):
            index = getattr(getattr(getattr(obj, "_cache", None), "_cache_file", None), "_index_path", None)
            if not isinstance(index, str) or getattr(getattr(obj, "py_func", None), "__module__", None) != name:
                continue
            found[name] = found.get(name, False) or os.path.exists(index)
    return sorted(n for n, cached in found.items() if not cached)


def note_compiling(stream=None) -> bool:
    """Print NOTE on stderr when a loaded kernel will be compiled; True when it did."""
    if not uncompiled_modules():
        return False
    print(NOTE, file=stream or sys.stderr, flush=True)
    return True
