"""The committed reports describe the code they ship with: each records a clean commit (no +dirty) from which nothing
under planbench/, plugins/, maps/ or a report spec (reports/*.toml) changed up to HEAD.

It fails whenever code, maps or specs change after the reports were regenerated: regenerate them last
(`make report` from a clean checkout, then commit reports/).
"""
from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path as FsPath

import pytest

ROOT = FsPath(__file__).resolve().parents[1]
WATCHED = ("planbench", "plugins", "maps", "reports/*.toml")  # what a report's numbers depend on


def _git(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(["git", "-C", str(ROOT), *args], capture_output=True, text=True, timeout=60)


def recorded_commits(report_md: str) -> list[str]:
    """The git commit of every session in a report's "What ran" environment table ("-": not run from a checkout)."""
    lines = report_md[report_md.find("## What ran"):].splitlines()
    for i, line in enumerate(lines):
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if line.startswith("|") and "git commit" in cells:
            col = cells.index("git commit")
            rows = []
            for row in lines[i + 2:]:  # after the header's |---| line
                if not row.startswith("|"):
                    break
                rows.append([c.strip() for c in row.strip().strip("|").split("|")][col])
            return rows
    return []


def test_recorded_commits_are_read_from_the_environment_table():
    md = ("## What ran\n\n| session | runs | planbench | git commit | python |\n|---|---|---|---|---|\n"
          "| d | 3 | 0.1.0 | 1554950abcde | 3.11 |\n| e | 1 | 0.1.0 | e491bb949412+dirty | 3.11 |\n\n*caption*\n")
    assert recorded_commits(md) == ["1554950abcde", "e491bb949412+dirty"]
    assert recorded_commits("## What ran\n\nThe store records no environment.\n") == []


def _reports() -> list[FsPath]:
    return sorted(ROOT.glob("reports/*/report.md"))


@pytest.mark.parametrize("report", _reports(), ids=lambda p: p.parent.name)
def test_committed_report_was_made_at_the_code_it_ships_with(report):
    if shutil.which("git") is None or _git("rev-parse", "--git-dir").returncode != 0:
        pytest.skip("not a git checkout: the recorded commit cannot be compared")
    if _git("ls-files", "--error-unmatch", str(report.relative_to(ROOT))).returncode != 0:
        pytest.skip(f"{report} is not committed (a report regenerated here, not shipped)")
    commits = recorded_commits(report.read_text(encoding="utf-8"))
    assert commits, f"{report}: its What ran section records no git commit; regenerate it from a checkout"
    last = _git("log", "-1", "--format=%h", "--", *WATCHED).stdout.strip()
    for rec in commits:
        assert re.fullmatch(r"[0-9a-f]{7,40}", rec), (
            f"{report} was generated from {rec!r}, not a clean commit (+dirty: uncommitted changes; -: not a "
            "checkout); regenerate the reports from a clean checkout (`make report`) and commit them")
        assert _git("cat-file", "-e", f"{rec}^{{commit}}").returncode == 0, (
            f"{report} records commit {rec}, which is not in this history (rebased away?); regenerate the reports")
        changed = _git("diff", "--name-only", rec, "HEAD", "--", *WATCHED).stdout.split()
        assert not changed, (
            f"{report} records commit {rec}, but {len(changed)} files it depends on changed since (the last change: "
            f"{last}; e.g. {', '.join(changed[:3])}); regenerate the reports last (`make report`) and commit them")
