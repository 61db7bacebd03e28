"""One writer per store, recorded in the store itself: the lock file beside it can be deleted, its claim cannot.

``store_lock`` (an flock on ``STORE.lock``) tells a second ``planbench run`` at once that the store is busy. A lock file
removed by hand (or by a clean-up script) during a run let a second run take a fresh lock and compute every run again
beside the first; so the writer also records itself in the store's ``writers`` table (host, pid, heartbeat), and a
second writer finds that row and is refused while its process lives (same host) or beats (another host).
"""
from __future__ import annotations

import contextlib
import os
import socket
import sqlite3
import time
from pathlib import Path as FsPath
from typing import Iterator

from planbench.errors import StoreError

SCHEMA = "CREATE TABLE IF NOT EXISTS writers (host TEXT NOT NULL, pid INTEGER NOT NULL, started REAL, beat REAL, PRIMARY KEY (host, pid))"
STALE_S = 900.0  # a writer on another host that has not stored a run for this long is taken to be gone
_depth: dict[str, int] = {}  # store -> nesting depth in this process (a tune's rounds each run a campaign)


def _me() -> tuple[str, int]:
    return socket.gethostname(), os.getpid()


def _alive(host: str, pid: int, beat: float, now: float) -> bool:
    """Whether a recorded writer still writes: its process exists (this host) or it beat recently (another host)."""
    if host != socket.gethostname():
        return now - (beat or 0.0) < STALE_S
    try:
        os.kill(int(pid), 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OverflowError, ValueError):
        return True
    return True


def _claim(db: sqlite3.Connection, path: FsPath) -> None:
    host, pid = _me()
    now = time.time()
    with db:
        db.execute("BEGIN IMMEDIATE")
        db.execute(SCHEMA)
        for other_host, other_pid, started, beat in db.execute("SELECT host, pid, started, beat FROM writers").fetchall():
            if (other_host, other_pid) == (host, pid):
                continue
            if _alive(other_host, other_pid, beat, now):
                since = time.strftime("%H:%M:%S", time.localtime(started or now))
                raise StoreError(f"{path}: the store is busy: process {other_pid} on {other_host} has been writing it since "
                                 f"{since} (its lock file may have been removed); wait for it to finish, or give another --store")
            db.execute("DELETE FROM writers WHERE host = ? AND pid = ?", (other_host, other_pid))  # gone: its claim too
        db.execute("INSERT OR REPLACE INTO writers (host, pid, started, beat) VALUES (?, ?, ?, ?)", (host, pid, now, now))


def beat(db: sqlite3.Connection) -> None:
    """Refresh this process's claim (after each stored run), so a writer on another host is not taken for gone."""
    host, pid = _me()
    try:
        with db:
            db.execute("UPDATE writers SET beat = ? WHERE host = ? AND pid = ?", (time.time(), host, pid))
    except sqlite3.OperationalError:  # a store opened before the table existed (an older process): nothing to refresh
        pass


@contextlib.contextmanager
def writer_claim(path: str | FsPath) -> Iterator[None]:
    """Hold the store's writer claim for the block (re-entrant within a process); refused while another writer lives."""
    from planbench.harness.store import Store

    key = str(FsPath(path).resolve())
    if _depth.get(key):
        _depth[key] += 1
        try:
            yield
        finally:
            _depth[key] -= 1
        return
    with Store(path) as store:
        try:
            _claim(store.db, store.path)
        except sqlite3.DatabaseError as exc:
            from planbench.harness.store import sqlite_error

            raise sqlite_error(store.path, exc, writing=True) from None
    _depth[key] = 1
    try:
        yield
    finally:
        del _depth[key]
        host, pid = _me()
        with contextlib.suppress(sqlite3.DatabaseError, StoreError, OSError), Store(path) as store, store.db:
            store.db.execute("DELETE FROM writers WHERE host = ? AND pid = ?", (host, pid))
