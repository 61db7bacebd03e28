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


def dask_execute(task: Task) -> dict:
    """Run a task inside a Dask worker, through a sandbox owned by the worker thread."""
    box = getattr(_local, "sandbox", None)
    if box is None:
        box = _local.sandbox = Sandbox()
    return box.execute(task)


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
            futures = {client.submit(dask_execute, t, key=f"planbench-run-{t.key}", pure=False, retries=0): t for t in tasks}
            for fut in as_completed(futures):
                t = futures[fut]
                try:
                    rec = fut.result()
                except Exception as exc:  # a Dask worker died or the task could not be shipped
                    rec = failure_record(t, "crashed", f"Dask task failed: {type(exc).__name__}: {exc}")
                yield t, rec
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
