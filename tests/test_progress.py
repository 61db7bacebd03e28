"""Campaign ETA: a moving average of recent finishing gaps, sane from the first runs (start-up left out)."""
from __future__ import annotations

import io

import pytest

from planbench.harness import progress
from planbench.harness.progress import Progress


def _feed(p: Progress, times: list[float], monkeypatch) -> None:
    for t in times:
        monkeypatch.setattr(progress.time, "monotonic", lambda t=t: t)
        p.update(False)


def test_eta_ignores_start_up_and_follows_recent_rate(monkeypatch):
    monkeypatch.setattr(progress.time, "monotonic", lambda: 0.0)
    p = Progress(1000, stream=io.StringIO(), quiet=True)
    # 190 s of start-up (compiling) before the first run, then one run per 0.5 s.
    _feed(p, [190.0, 190.5], monkeypatch)
    assert p.eta_seconds() is None  # two runs say too little
    _feed(p, [191.0], monkeypatch)
    assert p.eta_seconds() == pytest.approx(997 * 0.5)  # not 997 * 191 / 3
    _feed(p, [191.5 + 0.5 * i for i in range(40)], monkeypatch)
    assert p.eta_seconds() == pytest.approx((1000 - 43) * 0.5)
    # The rate slows to one run per 2 s: within one window the estimate follows it.
    _feed(p, [211.0 + 2.0 * (i + 1) for i in range(25)], monkeypatch)
    assert p.eta_seconds() == pytest.approx((1000 - 68) * 2.0)


def test_eta_text(monkeypatch):
    monkeypatch.setattr(progress.time, "monotonic", lambda: 0.0)
    p = Progress(10000, stream=io.StringIO(), quiet=True)
    _feed(p, [5.0, 6.0, 7.0], monkeypatch)
    assert p._eta() == "2:46:37"  # 9997 runs at 1 s
    q = Progress(5, stream=io.StringIO(), quiet=True)
    assert q._eta() == "?"
