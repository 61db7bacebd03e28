"""Output paths checked before any work: a command that would plan or compute for minutes first makes sure it can
write its result where it was asked (a missing, read-only, full or invalid path is one line, exit 2)."""
from __future__ import annotations

import errno
import os
import tempfile
from pathlib import Path as FsPath

from planbench.errors import PlanbenchError


def _why(exc: OSError) -> str:
    if exc.errno == errno.ENAMETOOLONG:
        return "a name in the path is too long"
    if exc.errno == errno.ENOTDIR:
        return "a part of the path is a file, not a folder"
    return exc.strerror or str(exc)


def _refuse(option: str, target: str | FsPath, why: str) -> PlanbenchError:
    shown = str(target) if len(str(target)) <= 120 else str(target)[:117] + "..."
    return PlanbenchError(f"{option} {shown!r}: cannot write there ({why}); choose a path you can write")


def require_writable_file(target: str | FsPath, option: str) -> FsPath:
    """``target`` as a file this process can create or replace (nothing is left behind by the check)."""
    try:
        return _writable_file(FsPath(target), option, target)
    except OSError as exc:  # a stat of an invalid path (a name too long, a loop) fails before any write
        raise _refuse(option, target, _why(exc)) from None


def _writable_file(p: FsPath, option: str, target) -> FsPath:
    if str(target) == "" or "\x00" in str(target):
        raise _refuse(option, target, "not a file name")
    if p.is_dir():
        raise _refuse(option, target, "it is a folder; give a file name")
    if not p.parent.is_dir():
        raise _refuse(option, target, f"folder {str(p.parent)[:80]!r} does not exist" if not p.parent.exists()
                      else f"{str(p.parent)[:80]!r} is not a folder")
    existed = p.exists() or p.is_symlink()
    try:
        fd = os.open(p, os.O_WRONLY | os.O_APPEND | (0 if existed else os.O_CREAT | os.O_EXCL), 0o644)
        os.close(fd)
    except OSError as exc:
        raise _refuse(option, target, _why(exc)) from None
    if not existed:
        os.unlink(p)
    _probe(p.parent, option, target)
    return p


def require_writable_dir(target: str | FsPath, option: str) -> FsPath:
    """``target`` as a folder this process can create (if missing) and write files in; a folder the check had to create
    is removed again, so a refused command leaves nothing."""
    p = FsPath(target)
    if str(target) == "" or "\x00" in str(target):
        raise _refuse(option, target, "not a folder name")
    made: list[FsPath] = []
    try:
        if p.exists() and not p.is_dir():
            raise _refuse(option, target, "it exists and is not a folder")
        q = p
        while not q.exists():
            if q.is_symlink():  # mkdir would say "File exists" of a link whose target is missing
                raise _refuse(option, target, f"{str(q)[:80]!r} is a symbolic link to {os.readlink(q)[:80]!r}, which "
                              "does not exist; remove the link or give another folder")
            made.append(q)
            q = q.parent
        for d in reversed(made):
            d.mkdir()
        _probe(p, option, target)
    except OSError as exc:
        raise _refuse(option, target, _why(exc)) from None
    finally:
        for d in made:
            try:
                d.rmdir()
            except OSError:
                pass
    return p


def _probe(folder: FsPath, option: str, target) -> None:
    """Create and remove one file in ``folder`` (permissions, a read-only or immutable folder, a full disk)."""
    try:
        fd, name = tempfile.mkstemp(prefix=".planbench-probe-", dir=folder)
        try:
            os.write(fd, b"x")
        finally:
            os.close(fd)
            os.unlink(name)
    except OSError as exc:
        raise _refuse(option, target, _why(exc)) from None
