"""Shared fixtures: the external maps in ../shared/maps (skipped with a reason when absent)."""
from __future__ import annotations

import os
import pathlib
import shutil
import subprocess
import sys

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


@pytest.fixture(scope="session")
def toy_site(tmp_path_factory):
    """The out-of-tree toy plugin distribution, built and installed by pip into its own folder."""
    target = tmp_path_factory.mktemp("site")
    src = tmp_path_factory.mktemp("src") / "toy"
    shutil.copytree(TOY, src)  # pip builds in the source tree; keep the checkout clean
    r = subprocess.run(
        [sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--no-build-isolation", "--target", str(target), str(src)],
        capture_output=True, text=True,
    )
    assert r.returncode == 0, r.stderr
    assert any(p.name.startswith("planbench_toy-0.1.0") for p in target.iterdir())
    return target


def toy_env(site) -> dict:
    """Environment in which planbench (and its worker processes) see the toy plugin."""
    return dict(os.environ, PYTHONPATH=str(site))
