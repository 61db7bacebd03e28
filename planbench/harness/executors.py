"""Executors: serial (in-process), a local pool of sandboxed workers (default), and Dask distributed.

Each yields (task, record) pairs as runs finish; the caller stores them. Workers receive everything
through the task, so results depend on the task alone, whichever executor runs it.
"""
from __future__ import annotations

import os
import queue
import threading
from typing import Iterable, Iterator

from planbench.errors import PlanbenchError
from planbench.harness.execute import execute_task, failure_record
from planbench.harness.sandbox import Sandbox
from planbench.harness.tasks import Task


class SerialExecutor:
    """In this process, one run after another: for debugging; no protection against hangs or crashes."""

    name = "serial"

    def map(self, tasks: Iterable[Task]) -> Iterator[tuple[Task, dict]]:
        for t in tasks:
            yield t, execute_task(t)


class PoolExecutor:
    """N sandboxed worker processes fed by N threads; a hung or crashed run costs only itself."""

    name = "pool"

    def __init__(self, workers: int | None = None) -> None:
        self.workers = max(1, workers or os.cpu_count() or 1)

    def map(self, tasks: Iterable[Task]) -> Iterator[tuple[Task, dict]]:
        todo: queue.Queue = queue.Queue()
        done: queue.Queue = queue.Queue()
        n = 0
        for t in tasks:
            todo.put(t)
            n += 1
        if n == 0:
            return
        stop = threading.Event()

        def work() -> None:
            box = Sandbox()
            try:
                while not stop.is_set():
                    try:
                        t = todo.get_nowait()
                    except queue.Empty:
                        return
                    try:
                        rec = box.execute(t)
                    except Exception as exc:  # the sandbox itself failed to start
                        rec = failure_record(t, "crashed", f"worker could not run the task: {type(exc).__name__}: {exc}")
                    done.put((t, rec))
            finally:
                box.close()

        threads = [threading.Thread(target=work, daemon=True) for _ in range(min(self.workers, n))]
        for th in threads:
            th.start()
        try:
            for _ in range(n):
                yield done.get()
        finally:
            stop.set()
            for th in threads:
                th.join(timeout=10)


_local = threading.local()


def dask_execute(tasks: list[Task]) -> list[dict]:
    """Run a chunk of tasks inside a Dask worker, each through the sandbox owned by the worker thread."""
    box = getattr(_local, "sandbox", None)
    if box is None:
        box = _local.sandbox = Sandbox()
    return [box.execute(t) for t in tasks]


def chunks(tasks: list[Task], workers: int, most: int = 16) -> list[list[Task]]:
    """Group tasks so each Dask worker gets at least 4 chunks: fewer scheduler round trips per run."""
    size = max(1, min(most, len(tasks) // (4 * workers)))
    return [tasks[i : i + size] for i in range(0, len(tasks), size)]


class DaskExecutor:
    """Dask distributed: an existing scheduler (``tcp://HOST:PORT``) or an embedded LocalCluster (``local``)."""

    name = "dask"

    def __init__(self, address: str, workers: int | None = None) -> None:
        self.address = address
        self.workers = max(1, workers or os.cpu_count() or 1)

    def map(self, tasks: Iterable[Task]) -> Iterator[tuple[Task, dict]]:
        try:
            from dask.distributed import Client, LocalCluster, as_completed
        except ImportError as exc:
            raise PlanbenchError(f"Dask is not installed ({exc}); pip install 'dask[distributed]'") from None
        tasks = list(tasks)
        if not tasks:
            return
        cluster = None
        try:
            if self.address == "local":
                cluster = LocalCluster(n_workers=self.workers, threads_per_worker=1, processes=True,
                                       dashboard_address=None, silence_logs=40)
                client = Client(cluster)
            else:
                client = Client(self.address, timeout=30)
        except (OSError, TimeoutError) as exc:
            raise PlanbenchError(f"cannot reach the Dask scheduler at {self.address!r}: {exc}") from None
        try:
            n_workers = max(1, len(client.scheduler_info().get("workers", {})) or self.workers)
            futures = {client.submit(dask_execute, c, key=f"planbench-runs-{c[0].key}-{len(c)}", pure=False, retries=0): c
                       for c in chunks(tasks, n_workers)}
            for fut in as_completed(futures):
                chunk = futures[fut]
                try:
                    recs = fut.result()
                except Exception as exc:  # a Dask worker died or the chunk could not be shipped
                    recs = [failure_record(t, "crashed", f"Dask task failed: {type(exc).__name__}: {exc}") for t in chunk]
                yield from zip(chunk, recs)
        finally:
            client.close()
            if cluster is not None:
                cluster.close()


def make_executor(workers: int | None, dask: str | None, serial: bool = False):
    """The executor the CLI options ask for."""
    if serial:
        return SerialExecutor()
    if dask:
        return DaskExecutor(dask, workers)
    return PoolExecutor(workers)
