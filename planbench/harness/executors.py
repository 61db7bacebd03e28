"""Executors: serial (in-process), a local pool of sandboxed workers (default), and Dask distributed.

Each yields (task, record) pairs as runs finish; the caller stores them. Workers receive everything
through the task, so results depend on the task alone, whichever executor runs it.
"""
from __future__ import annotations

import os
import queue
import sys
import threading
import uuid
from typing import Iterable, Iterator

from planbench.errors import HarnessError, PlanbenchError
from planbench.harness.execute import execute_task
from planbench.harness.sandbox import Sandbox, can_fork, compare_fingerprints, plugin_fingerprint
from planbench.harness.tasks import Task
from planbench.plaintext import clipped

DASK_CONNECT_TIMEOUT = 10.0
STARTUP_WAIT = 300.0
# The embedded cluster's workers are threads of this process that only wait on their sandboxes: Dask's statistical
# profiler (every 10 ms per worker), its 20-ms event-loop tick and its 500-ms system monitor would watch nothing
# useful, yet cost about 0.1 s of this process's CPU per second of campaign (measured: 0.40-0.50 s CPU in 6 s of an
# idle 2-worker cluster), CPU the sandboxes' runs lose on a machine they saturate. A remote cluster keeps its own.
LOCAL_CLUSTER_CONFIG = {
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "1s",
    "distributed.admin.system-monitor.interval": "5s",
}


def _expected_plugins() -> dict:
    from planbench.registry import registry

    return plugin_fingerprint(registry())


class PluginExit(BaseException):
    """``os._exit`` called by plugin code under ``--serial``: the run's error instead of the campaign's silent end."""


def _refuse_exit(code: int = 0) -> None:
    raise PluginExit(f"os._exit({code}) called by plugin code (not allowed under --serial)")


class SerialExecutor:
    """In this process, one run after another, for debugging: no time limit, no memory limit, no isolation.

    A plugin's ``os._exit`` becomes that run's error (the campaign goes on and prints its summary); a real crash
    (a segfault) or a hang still ends or stops the campaign: use the default pool for protection."""

    name = "serial"

    def map(self, tasks: Iterable[Task]) -> Iterator[tuple[Task, dict]]:
        for t in tasks:
            real = os._exit
            os._exit = _refuse_exit
            try:
                rec = execute_task(t)
            finally:
                os._exit = real
            yield t, rec


def _check_workers(workers: int | None) -> int:
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise PlanbenchError(f"--workers must be a whole number >= 1, got {workers!r}")
    return workers or os.cpu_count() or 1


class PoolExecutor:
    """N sandboxed worker processes fed by N threads; a hung or crashed run costs only itself.

    Every worker starts and checks its plugins before it takes a task, so a worker that cannot load
    them stops the campaign (HarnessError) before any run is computed or stored.
    """

    name = "pool"

    def __init__(self, workers: int | None = None) -> None:
        self.workers = _check_workers(workers)
        self._ready: list[Sandbox] = []

    def prepare(self) -> None:
        """Before the store is touched: start the workers and check their plugins (each then serves one thread).

        Started here, from one thread, they are forks of this process and reuse what it imported."""
        _start_sandboxes(self._ready, self.workers if can_fork() else 1)

    def map(self, tasks: Iterable[Task]) -> Iterator[tuple[Task, dict]]:
        todo: queue.Queue = queue.Queue()
        done: queue.Queue = queue.Queue()
        n = 0
        for t in tasks:
            todo.put(t)
            n += 1
        if n == 0 or len(self._ready) > n:
            while len(self._ready) > n:
                self._ready.pop().close()
            if n == 0:
                return
        stop = threading.Event()
        expect = _expected_plugins()
        ready = threading.Barrier(min(self.workers, n))

        def work() -> None:
            box = self._ready.pop() if self._ready else Sandbox(expect)
            try:
                try:
                    box.start()
                except Exception as exc:  # HarnessError, or the child could not even be spawned (OSError)
                    done.put(exc if isinstance(exc, HarnessError) else
                             HarnessError(f"a worker process could not be started: {type(exc).__name__}: {exc}"))
                    stop.set()
                ready.wait()  # no task runs until every worker has loaded the same plugins
                while not stop.is_set():
                    try:
                        t = todo.get_nowait()
                    except queue.Empty:
                        return
                    try:
                        rec = box.execute(t)
                    except HarnessError as exc:  # a restarted worker no longer loads the plugins
                        done.put(exc)
                        stop.set()
                        return
                    done.put((t, rec))
            finally:
                box.close()

        threads = [threading.Thread(target=work, daemon=True) for _ in range(min(self.workers, n))]
        for th in threads:
            th.start()
        try:
            for _ in range(n):
                item = done.get()
                if isinstance(item, HarnessError):
                    raise item
                yield item
        finally:
            stop.set()
            for th in threads:
                th.join(timeout=10)


def _start_sandboxes(boxes: list[Sandbox], n: int) -> None:
    """Start sandboxes into ``boxes`` until it holds ``n``, checking their plugins; on any failure close them all.

    Called while this process has one thread, so each is a fork of it (0.06 s, not a fresh interpreter's 4-6 s)."""
    expect = _expected_plugins()
    while len(boxes) < n:
        box = Sandbox(expect)
        try:
            box.start()
        except BaseException:
            box.close()
            while boxes:
                boxes.pop().close()
            raise
        boxes.append(box)


_local = threading.local()
_opened: list[Sandbox] = []  # every sandbox a Dask worker thread of this process opened (closed with a local cluster)
_spare: list[Sandbox] = []  # forked before a local cluster's threads existed, for its worker threads to take
_opened_lock = threading.Lock()


def _thread_sandbox() -> Sandbox:
    box = getattr(_local, "sandbox", None)
    if box is None:
        with _opened_lock:
            box = _spare.pop() if _spare else Sandbox()
            _opened.append(box)
        _local.sandbox = box
    return box


def _close_local_sandboxes() -> None:
    """Close the sandboxes that in-process Dask workers opened or did not take (their threads are gone with the
    cluster)."""
    with _opened_lock:
        boxes, _opened[:], _spare[:] = list(_opened) + list(_spare), [], []
    for box in boxes:
        box.close()


def dask_plugins() -> dict:
    """Inside a Dask worker: the plugins its sandbox child loaded (checked by the client before any run)."""
    box = _thread_sandbox()
    box.start()
    return box.hello.get("plugins", {})


def dask_execute(tasks: list[Task]) -> list[dict]:
    """Run a chunk of tasks inside a Dask worker, each through the sandbox owned by the worker thread."""
    box = _thread_sandbox()
    return [box.execute(t) for t in tasks]


def check_dask_address(address: str) -> str:
    """``local`` or ``tcp://HOST:PORT`` (PORT 1-65535); anything else is a one-line error before connecting."""
    if address == "local":
        return address
    from urllib.parse import urlsplit

    bad = PlanbenchError(f"--dask {address!r}: give 'local' or a scheduler address tcp://HOST:PORT, e.g. tcp://127.0.0.1:8786")
    try:
        u = urlsplit(address)
        port = u.port
    except ValueError:
        raise bad from None
    if u.scheme not in ("tcp", "tls") or not u.hostname or port is None or not 1 <= port <= 65535 or u.path not in ("", "/"):
        raise bad
    return address


def chunks(tasks: list[Task], workers: int, most: int = 16) -> list[list[Task]]:
    """Group tasks for Dask workers: chunks of up to ``most`` (fewer scheduler round trips per run), shrinking
    towards single tasks at the end (each a quarter of what is left per worker), so no worker sits idle while
    another finishes a long last chunk."""
    out, i = [], 0
    while i < len(tasks):
        size = max(1, min(most, (len(tasks) - i) // (4 * workers)))
        out.append(tasks[i : i + size])
        i += size
    return out


def probe_scheduler(address: str, timeout: float) -> None:
    """Connect once ourselves: a Dask scheduler greets a new connection at once, so silence means it is not one.

    Without this, a client pointed at some other server waited for a handshake for about a minute."""
    import socket
    import time
    from urllib.parse import urlsplit

    u = urlsplit(address)
    t0 = time.monotonic()
    try:
        with socket.create_connection((u.hostname, u.port), timeout=timeout) as sock:
            sock.settimeout(max(0.5, timeout - (time.monotonic() - t0)))
            greeting = sock.recv(16)
    except socket.timeout:
        raise PlanbenchError(f"{address} accepted a connection but said nothing within {timeout:g} s: "
                             "it is not a Dask scheduler (start one with `dask scheduler`)") from None
    except OSError as exc:
        raise PlanbenchError(f"cannot reach a Dask scheduler at {address!r} ({exc.strerror or exc}); "
                             "start one with `dask scheduler` or use --dask local") from None
    if not greeting:
        raise PlanbenchError(f"{address} closed the connection at once: it is not a Dask scheduler")


class DaskExecutor:
    """Dask distributed: an existing scheduler (``tcp://HOST:PORT``) or an embedded LocalCluster (``local``)."""

    name = "dask"

    def __init__(self, address: str, workers: int | None = None) -> None:
        self.address = check_dask_address(address)
        self.workers = _check_workers(workers)

    def prepare(self) -> None:
        """Before the store is touched: a remote address must answer like a Dask scheduler; for a local cluster,
        its workers' sandboxes are started here, before the cluster's threads exist, so they are forks (the worker
        threads take them) instead of fresh interpreters started once Dask's threads exist (4-6 s each)."""
        if self.address != "local":
            probe_scheduler(self.address, DASK_CONNECT_TIMEOUT)
            return
        if can_fork():
            with _opened_lock:
                _start_sandboxes(_spare, self.workers)

    def map(self, tasks: Iterable[Task]) -> Iterator[tuple[Task, dict]]:
        try:
            from dask.distributed import Client, as_completed
        except ImportError as exc:
            raise PlanbenchError(f"Dask is not installed ({exc}); pip install 'dask[distributed]'") from None
        tasks = list(tasks)
        if not tasks:
            _close_local_sandboxes()  # the spares prepare() started for a local cluster, unused
            return
        import dask

        cluster = None
        quiet = _quiet_dask_logs()  # a lost scheduler is our one line, not distributed's tracebacks
        try:
            if self.address == "local":
                cluster = local_cluster(self.workers)
                client = Client(cluster)
            else:
                probe_scheduler(self.address, DASK_CONNECT_TIMEOUT)
                limit = f"{DASK_CONNECT_TIMEOUT:g}s"
                with dask.config.set({"distributed.comm.timeouts.connect": limit}):
                    client = Client(self.address, timeout=DASK_CONNECT_TIMEOUT)
        except PlanbenchError:
            _close_local_sandboxes()
            quiet.close()
            raise
        except Exception as exc:  # refused, timed out, or not a Dask scheduler at all
            _close_local_sandboxes()
            quiet.close()
            why = "no answer" if isinstance(exc, (TimeoutError, OSError)) else type(exc).__name__
            raise PlanbenchError(f"cannot reach a Dask scheduler at {self.address!r} within {DASK_CONNECT_TIMEOUT:g} s ({why}); "
                                 "start one with `dask scheduler` or use --dask local") from None
        try:
            workers = list(client.scheduler_info().get("workers", {}))
            if not workers:
                raise HarnessError(f"the Dask scheduler at {self.address!r} has no workers; start some with `dask worker ADDRESS`")
            expect = _expected_plugins()
            token = uuid.uuid4().hex  # this campaign's keys: a scheduler may serve other clients' planbench tasks
            hello = {w: client.submit(dask_plugins, key=f"planbench-plugins-{token}-{i}", pure=False, workers=[w], allow_other_workers=False)
                     for i, w in enumerate(workers)}
            for w, fut in hello.items():
                try:
                    diff = compare_fingerprints(expect, fut.result(timeout=STARTUP_WAIT))
                except HarnessError:
                    raise
                except Exception as exc:
                    raise HarnessError(f"Dask worker {w} could not start a planbench worker: "
                                       f"{type(exc).__name__}: {clipped(str(exc))}") from None
                if diff:
                    raise HarnessError(f"Dask worker {w}: {diff}")
            n_workers = len(workers)
            print(describe_cluster(client, cluster is not None), file=sys.stderr, flush=True)
            # A local cluster lives and dies with this process, so its chunks lose nothing a pool would not; a remote
            # scheduler may die alone, so there each run is its own task and comes back (is stored) as it finishes.
            parts = chunks(tasks, n_workers) if cluster is not None else [[t] for t in tasks]
            # One graph for all chunks: a submit per chunk cost 1-5 ms of this process's CPU each (measured). Keys
            # unique to this call and chunk: two experiments may share run keys, and a scheduler may serve others.
            sent = client.map(dask_execute, parts, key=[f"planbench-runs-{token}-{i}" for i in range(len(parts))],
                              pure=False, retries=0)
            futures = dict(zip(sent, parts))
            for fut in as_completed(futures):
                chunk = futures[fut]
                try:
                    recs = fut.result()
                except HarnessError:
                    raise
                except Exception as exc:  # a Dask worker died or the chunk could not be shipped: not the runs' fault
                    raise HarnessError(f"a Dask task failed ({type(exc).__name__}: {clipped(str(exc))}); finished runs "
                                       "are stored, rerun to compute the rest") from None
                yield from zip(chunk, recs)
        finally:
            try:
                client.close()
                if cluster is not None:
                    cluster.close()
                    _close_local_sandboxes()
            finally:
                quiet.close()


class _quiet_dask_logs:
    """While a campaign runs on Dask, distributed's own loggers say only what is fatal to them; what a campaign needs
    to know (a lost scheduler, a dead worker) reaches the user as planbench's one line. Restored by ``close``."""

    def __init__(self) -> None:
        import logging

        self._loggers = [logging.getLogger(n) for n in ("distributed", "distributed.client", "distributed.core",
                                                         "distributed.comm", "distributed.batched", "tornado")]
        self._levels = [lg.level for lg in self._loggers]
        for lg in self._loggers:
            lg.setLevel(logging.CRITICAL + 1)

    def close(self) -> None:
        for lg, level in zip(self._loggers, self._levels):
            lg.setLevel(level)


def local_cluster(workers: int):
    """The embedded cluster of ``--dask local``: ``workers`` in-process workers of one thread each.

    Workers in this process (threads), each feeding its own sandboxed child: the sandbox is what isolates a run, so
    worker processes of their own would only add start-up (an interpreter that imports dask and planbench, then
    starts the sandbox) and one more hop per batch. ``memory_limit=0``: no memory monitor, which would pause or kill
    this very process for its size, while each run's memory limit is its sandbox's."""
    import dask
    from dask.distributed import LocalCluster

    with dask.config.set(LOCAL_CLUSTER_CONFIG):
        return LocalCluster(n_workers=workers, threads_per_worker=1, processes=False, memory_limit=0,
                            dashboard_address=_dashboard_address(), silence_logs=40)


def _dashboard_address() -> str | None:
    """':0' (any free port) when Dask's dashboard can run (it needs bokeh), else None: no dashboard."""
    import importlib.util

    return ":0" if importlib.util.find_spec("bokeh") is not None else None


def describe_cluster(client, local: bool) -> str:
    """One line naming the cluster a campaign runs on: scheduler address, workers, dashboard."""
    info = client.scheduler_info()
    addresses = sorted(info.get("workers", {}))
    threads = sum(w.get("nthreads", 1) for w in info.get("workers", {}).values())
    served = "dashboard" in info.get("services", {}) and (not local or _dashboard_address() is not None)
    link = client.dashboard_link if served else None
    if link and not local and not _answers(link):  # `dask scheduler --no-dashboard` keeps an HTTP service that says 404
        link = None
    dash = f"dashboard {link}" if link else "no dashboard (it needs bokeh)" if local else "no dashboard"
    if local:
        return (f"dask: local cluster, scheduler {info.get('address', '?')}, {len(addresses)} in-process workers x 1 thread, "
                f"each run in a sandboxed child process; {dash}")
    shown = ", ".join(addresses[:4]) + (f", ... ({len(addresses)} in all)" if len(addresses) > 4 else "")
    return f"dask: scheduler {info.get('address', '?')}, {len(addresses)} workers ({threads} threads): {shown}; {dash}"


def _answers(url: str, timeout: float = 2.0) -> bool:
    """Whether a dashboard page answers 200 at ``url`` (the scheduler's HTTP service serves one only with bokeh)."""
    import urllib.error
    import urllib.request

    try:
        with urllib.request.urlopen(url, timeout=timeout) as r:
            return r.status == 200
    except (urllib.error.URLError, OSError, ValueError):
        return False


def make_executor(workers: int | None, dask: str | None, serial: bool = False):
    """The executor the CLI options ask for (options checked here, before any connection or run)."""
    _check_workers(workers)
    if serial:
        return SerialExecutor()
    if dask:
        return DaskExecutor(dask, workers)
    return PoolExecutor(workers)
