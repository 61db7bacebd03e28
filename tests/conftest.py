"""Shared fixtures: the external maps in ../shared/maps (skipped with a reason when absent)."""
from __future__ import annotations

import pathlib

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
