"""Shared fixtures: the external maps in ../shared/maps (skipped with a reason when absent)."""
from __future__ import annotations

import os
import pathlib
import shutil
import socket
import subprocess
import sys
import time

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
SHARED_MAPS = ROOT.parent / "shared" / "maps"


def shared_map(rel: str) -> pathlib.Path:
    """Path of a file in ../shared/maps, or skip the test saying the folder is missing."""
    p = SHARED_MAPS / rel
    if not p.is_file():
        pytest.skip(f"external test map {p} is absent (../shared/maps is not checked out here)")
    return p


@pytest.fixture(scope="session")
def reg():
    from planbench.registry import registry

    return registry()


TOY = pathlib.Path(__file__).parent / "toy_plugin"


def pip_install(src, target) -> dict:
    """Build and install the distribution in ``src`` by pip into the folder ``target``; the environment that sees it."""
    r = subprocess.run(
        [sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--no-build-isolation", "--target", str(target), str(src)],
        capture_output=True, text=True,
    )
    assert r.returncode == 0, r.stderr
    return toy_env(target)


@pytest.fixture(scope="session")
def toy_site(tmp_path_factory):
    """The out-of-tree toy plugin distribution, built and installed by pip into its own folder."""
    target = tmp_path_factory.mktemp("site")
    src = tmp_path_factory.mktemp("src") / "toy"
    shutil.copytree(TOY, src)  # pip builds in the source tree; keep the checkout clean
    pip_install(src, target)
    assert any(p.name.startswith("planbench_toy-0.1.0") for p in target.iterdir())
    return target


def toy_env(site) -> dict:
    """Environment in which planbench (and its worker processes) see the toy plugin."""
    return dict(os.environ, PYTHONPATH=str(site))


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def dask_cluster():
    """A real `dask scheduler` and two `dask worker` processes on loopback, stopped afterwards."""
    port = _free_port()
    addr = f"tcp://127.0.0.1:{port}"
    procs = [subprocess.Popen([str(pathlib.Path(sys.executable).parent / "dask"), "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        from dask.distributed import Client

        deadline = time.time() + 60
        while True:
            try:
                client = Client(addr, timeout=2)
                break
            except OSError:
                if time.time() > deadline:
                    raise
                time.sleep(0.5)
        for _ in range(2):
            procs.append(subprocess.Popen(
                [str(pathlib.Path(sys.executable).parent / "dask"), "worker", addr, "--nthreads", "1", "--nworkers", "1", "--no-dashboard", "--host", "127.0.0.1"],
                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        client.wait_for_workers(2, timeout=90)
        assert len(client.scheduler_info()["workers"]) == 2
        client.close()
        yield addr
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
