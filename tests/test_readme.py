"""The README's commands work in a fresh copy of the repository with no ../shared beside it."""
from __future__ import annotations

import json
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _block(heading: str) -> list[str]:
    """The commands of the first ```sh block after ``heading``: continuations joined, comments and activate dropped."""
    text = (ROOT / "README.md").read_text()
    body = text[text.index(heading):]
    block = body[body.index("```sh") + 5: body.index("```", body.index("```sh") + 5)]
    block = re.sub(r"\\\n\s*", " ", block)
    cmds = []
    for line in block.splitlines():
        line = line.split(" #")[0].strip()
        if line and not line.startswith(". "):
            cmds.append(line)
    return cmds


def _planbench() -> list[str]:
    exe = Path(sys.executable).with_name("planbench")
    return [str(exe)] if exe.is_file() else [sys.executable, "-m", "planbench.cli"]


@pytest.fixture(scope="module")
def clone(tmp_path_factory) -> Path:
    """The files git would give a fresh clone (tracked and new, not ignored), copied where no ../shared exists."""
    dest = tmp_path_factory.mktemp("fresh") / "planbench"
    files = subprocess.run(["git", "ls-files", "--cached", "--others", "--exclude-standard", "-z"], cwd=ROOT,
                           capture_output=True, text=True, check=True).stdout.split("\0")
    for rel in filter(None, files):
        src = ROOT / rel
        if src.is_file():
            (dest / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dest / rel)
    assert not (dest.parent / "shared").exists()
    return dest


def _run(cmd: str, cwd: Path) -> subprocess.CompletedProcess:
    args = shlex.split(cmd)
    assert args[0] == "planbench", cmd
    return subprocess.run(_planbench() + args[1:], cwd=cwd, capture_output=True, text=True)


def test_readme_using_it_commands_run_in_a_fresh_copy(clone):
    cmds = _block("## Using it")
    assert len(cmds) >= 5 and not any("../shared" in c or "some.txt" in c for c in cmds)
    out = {}
    for cmd in cmds:
        r = _run(cmd, clone)
        assert r.returncode == 0, f"{cmd}: {r.stderr}"
        out[cmd] = r.stdout
    check = next(v for k, v in out.items() if "check-map maps/map1.txt" in k)
    assert "cut     (0, 0) -> (29, 29): reachable, optimum 42.183766" in check  # maps/README.md's table
    plan = json.loads(next(v for k, v in out.items() if "--json" in k))
    assert plan["valid"] and plan["length"] == pytest.approx(59.840620, abs=1e-6)  # map2's optimum with corner cutting
    assert (clone / "path.png").read_bytes().startswith(b"\x89PNG")
    assert "nms-eaco (planner" in next(v for k, v in out.items() if k.endswith("plugins nms-eaco"))


@pytest.mark.slow
def test_readme_campaign_commands_run_the_example_spec(clone):
    """`reports/example.toml` as shipped: run, results, report, export (the Campaigns block, alternatives dropped)."""
    cmds = [re.sub(r"\s*\[[^\]]*\]", "", c) for c in _block("## Campaigns")]
    cmds = [c for c in cmds if c.startswith("planbench ") and " reproduce " not in c]
    assert [c.split()[1] for c in cmds] == ["run", "results", "report", "export"]
    for cmd in cmds:
        r = _run(cmd, clone)
        assert r.returncode == 0, f"{cmd}: {r.stderr}"
        if cmd.startswith("planbench run"):
            assert "27 runs" in r.stdout and "0 failed or invalid" in r.stdout
    assert (clone / "out" / "report.md").is_file() and list((clone / "out" / "tables").glob("*.tex"))
    assert list(clone.glob("run*.log"))
