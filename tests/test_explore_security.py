"""The explorer is safe to share: a store's text never becomes markup (export and live app), an export folder's
manifest or links never reach outside it, a failed export damages nothing, and hand-made requests to the live
server get a 4xx and one log line, never a traceback."""
from __future__ import annotations

import errno
import http.client
import json
import os
import re
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest

from planbench.cli import main

MAPS = Path(__file__).resolve().parents[1] / "maps"

SPEC = """
[campaign]
name = "sec"
seed = 0
time_limit = 60
[[experiments]]
name = "e"
runs = 2
  [[experiments.maps]]
  generate = "random"
  name = "rnd"
  size = [12, 12]
  density = 0.2
  count = 1
  problems = 2
  seed = 4
  [[experiments.planners]]
  name = "astar"
  label = "A*"
  runs = 1
  smoother = "shortcut"
  [[experiments.planners]]
  name = "acs"
  label = "ACS"
  params = { ants = 1, iterations = 1 }
"""

# Each payload sets window.pwned when a browser runs it as markup; as text it is harmless.
PAYLOADS = {"script": "<script>window.pwned=1</script>",
            "img": "<img src=x onerror=\"window.pwned=1\">",
            "svg": "<svg onload=\"window.pwned=1\">"}
RAW = {"script": "<script>window.pwned", "img": "<img src=x", "svg": "<svg onload"}
PAYLOADS["all"] = "".join(PAYLOADS[k] for k in sorted(PAYLOADS))  # one store for the live and browser checks
# Every text field of a store the explorer shows (the JSON columns are data, never shown as text).
TEXT_FIELDS = ("campaign", "experiment", "map", "grid", "problem", "planner", "label", "smoother", "reason",
               "smoothed_reason", "key")


@pytest.fixture(scope="module")
def clean_store(tmp_path_factory):
    from planbench import registry
    from planbench.harness import SerialExecutor, load_spec, run_campaign

    d = tmp_path_factory.mktemp("sec")
    (d / "spec.toml").write_text(SPEC)
    reg = registry()
    run_campaign(load_spec(d / "spec.toml", reg), d / "s.sqlite", SerialExecutor(), reg, quiet=True)
    return d / "s.sqlite"


def _poison(src: Path, dst: Path, kind: str) -> Path:
    """A copy of ``src`` whose every text field holds the payload (tagged with the field's name)."""
    import shutil

    shutil.copy(src, dst)
    p = PAYLOADS[kind]
    with sqlite3.connect(dst) as db:
        sets = ", ".join(f"{c} = {c} || ?" if c not in ("reason", "smoothed_reason") else f"{c} = coalesce({c}, '') || ?"
                         for c in TEXT_FIELDS)
        db.execute("UPDATE runs SET valid = 0, status = 'error', reason = 'planner raised' WHERE rowid = (SELECT max(rowid) FROM runs)")
        db.execute(f"UPDATE runs SET {sets}", [f" {c}{p}" for c in TEXT_FIELDS])
        db.execute("UPDATE maps SET campaign = campaign || ?, name = name || ?", [" campaign" + p, " grid" + p])
        db.execute("UPDATE campaigns SET name = name || ?", [" campaign" + p])
        db.execute("DELETE FROM current")
    return dst


@pytest.fixture(scope="module", params=sorted(PAYLOADS))
def poisoned(request, clean_store, tmp_path_factory):
    d = tmp_path_factory.mktemp(f"poison-{request.param}")
    store = _poison(clean_store, d / f"x{PAYLOADS[request.param][:8]}.sqlite", request.param)
    return request.param, store


def _outside_scripts(text: str) -> str:
    """The page without its script elements' bodies (Plotly's figure JSON holds the text as data, escaped as JSON)."""
    return re.sub(r"(<script[^>]*>).*?(</script>)", r"\1\2", text, flags=re.S)


def test_export_escapes_every_text_field(poisoned, tmp_path):
    kind, store = poisoned
    out = tmp_path / "site"
    assert main(["explore", str(store), "--export", str(out)]) == 0
    pages = sorted(out.glob("*.html"))
    assert len(pages) == 5  # index, failures, one experiment, two problems
    for page in pages:
        text = page.read_text()
        assert not any(RAW[k] in _outside_scripts(text) for k in RAW if kind in (k, "all")), page.name
        # inside the figures' JSON a payload cannot close the script element
        for body in re.findall(r"<script[^>]*>(.*?)</script>", text, flags=re.S):
            assert "</script" not in body and "<script" not in body.replace("<\\/", "")
    index = (out / "index.html").read_text()
    assert html_escaped(PAYLOADS[kind]) in index  # shown, as text
    fails = (out / "failures.html").read_text()
    assert html_escaped(" reason" + PAYLOADS[kind]) in fails


def html_escaped(s: str) -> str:
    import html

    return html.escape(s)


def _export(store: Path, out: Path) -> int:
    return main(["explore", str(store), "--export", str(out)])


def _manifest_files(out: Path) -> list[str]:
    doc = json.loads((out / ".planbench-explore.json").read_text())
    return doc["files"] if isinstance(doc, dict) else doc


def _set_manifest(out: Path, files: list) -> None:
    m = out / ".planbench-explore.json"
    doc = json.loads(m.read_text())
    if isinstance(doc, dict):
        doc["files"] = files
    else:
        doc = files
    m.write_text(json.dumps(doc))


def test_forged_manifest_deletes_nothing_outside(clean_store, tmp_path):
    out = tmp_path / "site"
    assert _export(clean_store, out) == 0
    victim = tmp_path / "victim"
    victim.mkdir()
    (victim / "secret.txt").write_text("secret")
    elsewhere = tmp_path / "elsewhere.txt"
    elsewhere.write_text("mine")
    (out / "sub").mkdir()
    (out / "sub" / "keep.txt").write_text("keep")
    _set_manifest(out, _manifest_files(out) + ["../victim/secret.txt", str(elsewhere), ".", "..", "sub/", "sub",
                                               "sub/keep.txt"])
    assert _export(clean_store, out) == 0
    assert (victim / "secret.txt").read_text() == "secret" and elsewhere.read_text() == "mine"
    assert (out / "sub" / "keep.txt").read_text() == "keep" and tmp_path.is_dir()
    assert "../victim/secret.txt" not in _manifest_files(out)


def test_export_never_writes_through_a_link(clean_store, tmp_path, capsys):
    out = tmp_path / "site"
    assert _export(clean_store, out) == 0
    target = tmp_path / "precious.txt"
    target.write_text("precious")
    (out / "failures.html").unlink()
    (out / "failures.html").symlink_to(target)
    before = {p.name: p.read_bytes() for p in out.glob("*.html") if not p.is_symlink()}
    capsys.readouterr()
    assert _export(clean_store, out) == 2
    assert target.read_text() == "precious" and (out / "failures.html").is_symlink()
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "link" in err[0] and "failures.html" in err[0]
    assert {p.name: p.read_bytes() for p in out.glob("*.html") if not p.is_symlink()} == before  # nothing rewritten


def test_manifest_that_is_not_json_is_one_line_before_any_page(clean_store, tmp_path, capsys):
    out = tmp_path / "site"
    assert _export(clean_store, out) == 0
    (out / ".planbench-explore.json").write_text("{not json")
    os.utime(out / "index.html", (1, 1))
    capsys.readouterr()
    assert _export(clean_store, out) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and ".planbench-explore.json" in err[0] and "internal error" not in err[0]
    assert (out / "index.html").stat().st_mtime == 1  # no page rewritten


def test_full_disk_is_one_line_and_the_old_site_stays_whole(clean_store, tmp_path, capsys, monkeypatch):
    from planbench.explore import export

    out = tmp_path / "site"
    assert _export(clean_store, out) == 0
    before = {p.relative_to(out).as_posix(): p.read_bytes() for p in out.rglob("*") if p.is_file()}
    real = export._write_bytes
    calls = {"n": 0}

    def full(path, data):
        calls["n"] += 1
        if calls["n"] >= 4:
            raise OSError(errno.ENOSPC, "No space left on device")
        return real(path, data)

    monkeypatch.setattr(export, "_write_bytes", full)
    capsys.readouterr()
    assert _export(clean_store, out) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "No space left on device" in err[0] and "internal error" not in err[0]
    after = {p.relative_to(out).as_posix(): p.read_bytes() for p in out.rglob("*") if p.is_file()}
    assert after == before  # every page as it was, no half-written page, no staging left


def test_export_of_a_folder_says_it_is_a_folder(tmp_path, capsys):
    assert main(["explore", str(tmp_path), "--export", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "is a folder" in err[0] and "no such result store" not in err[0]
    assert not (tmp_path / "x").exists()


# ---------------------------------------------------------------- the live server

def _serve(store: Path, err_file: Path):
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    err = err_file.open("w")
    proc = subprocess.Popen([sys.executable, "-m", "planbench.cli", "explore", str(store), "--port", "0"],
                            stdout=subprocess.PIPE, stderr=err, text=True, env=env)
    for _ in range(5):
        m = re.search(r"serving http://127\.0\.0\.1:(\d+)/", proc.stdout.readline())
        if m:
            return proc, int(m.group(1))
    proc.kill()
    raise AssertionError("no URL printed")


@pytest.fixture(scope="module")
def poisoned_all(clean_store, tmp_path_factory):
    return "all", _poison(clean_store, tmp_path_factory.mktemp("poison-all") / "x<script>.sqlite", "all")


@pytest.fixture(scope="module")
def live(poisoned_all, tmp_path_factory):
    kind, store = poisoned_all
    err = tmp_path_factory.mktemp("live") / "stderr.txt"
    proc, port = _serve(store, err)
    yield kind, port, err
    proc.send_signal(signal.SIGTERM)
    proc.wait(timeout=30)


def _get(port: int, path: str) -> tuple[int, bytes]:
    c = http.client.HTTPConnection("127.0.0.1", port, timeout=30)
    c.request("GET", path)  # http.client sends the path as is (no dot-segment removal)
    r = c.getresponse()
    return r.status, r.read()


def _post(port: int, path: str, body) -> tuple[int, bytes]:
    c = http.client.HTTPConnection("127.0.0.1", port, timeout=30)
    c.request("POST", path, body=json.dumps(body) if not isinstance(body, bytes) else body,
              headers={"Content-Type": "application/json"})
    r = c.getresponse()
    return r.status, r.read()


def _log_lines(err: Path, before: int) -> list[str]:
    time.sleep(0.2)
    return err.read_text().splitlines()[before:]


def test_live_title_is_escaped(live):
    kind, port, _ = live
    status, body = _get(port, "/")
    assert status == 200
    title = re.search(rb"<title>(.*?)</title>", body, flags=re.S).group(1).decode()
    assert not any(r in title for r in RAW.values()) and "&lt;" in title


@pytest.mark.parametrize("path", ["/_dash-component-suites/../../../../../etc/passwd",
                                  "/_dash-component-suites/dash/..%2f..%2f..%2f..%2fetc%2fpasswd",
                                  "/_dash-component-suites/dash/%2e%2e/%2e%2e/%2e%2e/etc/passwd",
                                  "/_dash-component-suites/nosuch/x.js"])
def test_path_traversal_is_4xx_and_one_log_line(live, path):
    _, port, err = live
    n = len(err.read_text().splitlines())
    status, body = _get(port, path)
    assert 400 <= status < 500 and b"root:" not in body
    lines = _log_lines(err, n)
    assert len(lines) <= 1 and not any("Traceback" in l for l in lines)


def _callback(port: int, output: str, inputs: list, state: list | None = None, changed: list | None = None):
    deps = json.loads(_get(port, "/_dash-dependencies")[1])
    spec = next(d for d in deps if d["output"] == output or d["output"].startswith(output))
    outs = [{"id": o.split(".")[0], "property": o.split(".")[1].split("@")[0]} for o in spec["output"].strip(".").split("...")]
    body = {"output": spec["output"], "outputs": outs if len(outs) > 1 else outs[0], "inputs": inputs,
            "state": state or [], "changedPropIds": changed or [f"{inputs[0]['id']}.{inputs[0]['property']}"]}
    return _post(port, "/_dash-update-component", body)


BAD_CALLBACKS = {
    "url.search is a number": ("..page.children", [{"id": "url", "property": "search", "value": 12345}],
                               [{"id": "page-state", "property": "data", "value": None}]),
    "page-state is a number": ("..page.children", [{"id": "url", "property": "search", "value": "?view=failures"}],
                               [{"id": "page-state", "property": "data", "value": 12}]),
    "legend index 5": ("url.search", [{"id": "map-graph", "property": "restyleData", "value": [{"visible": [False]}, [5]]}],
                       [{"id": "map-graph", "property": "figure", "value": {"data": [{"meta": ["A*", "best"]}]}},
                        {"id": "url", "property": "search", "value": "?view=problem&experiment=e&problem=x"}]),
    "legend index 'a'": ("url.search", [{"id": "map-graph", "property": "restyleData", "value": [{"visible": [False]}, ["a"]]}],
                         [{"id": "map-graph", "property": "figure", "value": {"data": [{"meta": ["A*", "best"]}]}},
                          {"id": "url", "property": "search", "value": "?view=problem&experiment=e&problem=x"}]),
    "trace meta [1]": ("url.search", [{"id": "map-graph", "property": "restyleData", "value": [{"visible": [False]}, [0]]}],
                       [{"id": "map-graph", "property": "figure", "value": {"data": [{"meta": [1]}]}},
                        {"id": "url", "property": "search", "value": "?view=problem&experiment=e&problem=x"}]),
    "figure 'notadict'": ("url.search", [{"id": "map-graph", "property": "restyleData", "value": [{"visible": [False]}, [0]]}],
                          [{"id": "map-graph", "property": "figure", "value": "notadict"},
                           {"id": "url", "property": "search", "value": "?view=problem&experiment=e&problem=x"}]),
    "fewer flags than indexes": ("url.search", [{"id": "map-graph", "property": "restyleData",
                                                 "value": [{"visible": [False]}, [0, 1, 2]]}],
                                 [{"id": "map-graph", "property": "figure", "value": {"data": [{"meta": ["A*", "best"]}] * 3}},
                                  {"id": "url", "property": "search", "value": "?view=problem&experiment=e&problem=x"}]),
}


@pytest.mark.parametrize("case", sorted(BAD_CALLBACKS))
def test_hand_made_callbacks_are_4xx_and_one_log_line(live, case):
    _, port, err = live
    output, inputs, state = BAD_CALLBACKS[case]
    n = len(err.read_text().splitlines())
    if output == "url.search":  # the legend callback: its output is the URL, written by several callbacks
        deps = json.loads(_get(port, "/_dash-dependencies")[1])
        spec = next(d for d in deps if d["inputs"] and d["inputs"][0]["id"] == "map-graph")
        body = {"output": spec["output"], "outputs": {"id": "url", "property": "search"}, "inputs": inputs,
                "state": state, "changedPropIds": ["map-graph.restyleData"]}
        status, _ = _post(port, "/_dash-update-component", body)
    else:
        status, _ = _callback(port, output, inputs, state)
    assert status == 400  # a bad request, never a server error (nor a silent 204)
    lines = _log_lines(err, n)
    assert len(lines) <= 1 and not any("Traceback" in l for l in lines), lines


def test_garbage_callback_body_is_400(live):
    _, port, err = live
    n = len(err.read_text().splitlines())
    status, _ = _post(port, "/_dash-update-component", b"{not json")
    assert status == 400
    lines = _log_lines(err, n)
    assert len(lines) <= 1 and not any("Traceback" in l for l in lines)


# ---------------------------------------------------------------- in Chromium: nothing of the store runs as markup

JS_PWNED = ("return [window.pwned === undefined, document.querySelectorAll('img[src=x], svg[onload]').length + "
            "[...document.scripts].filter(s => s.text.trim() === 'window.pwned=1').length, document.body.innerText.length];")
from test_explore import browser  # noqa: E402,F401  (the one headless Chromium fixture)


def _settled(drv, needle: str, timeout: float = 60.0) -> list:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if needle in drv.execute_script("return document.body.innerText"):
            time.sleep(1.0)  # let every figure draw
            return drv.execute_script(JS_PWNED)
        time.sleep(0.2)
    raise AssertionError(f"page never showed {needle!r}")


@pytest.mark.slow  # a dozen page loads in Chromium: 50-100 s on a loaded 2-core machine
def test_browser_live_views_show_payloads_as_text(live, browser):
    from urllib.parse import quote

    kind, port, _ = live
    base = f"http://127.0.0.1:{port}/"
    ex = " experiment" + PAYLOADS[kind]
    data_ex = f"e{ex}"
    for query, needle in (("", "Maps"), ("?view=failures", "planner raised"),
                          (f"?view=experiment&experiment={quote(data_ex)}", "Planners across problems"),
                          (f"?view=problem&experiment={quote(data_ex)}&problem={quote('rnd-0#0 problem' + PAYLOADS[kind])}",
                           "Runs")):
        browser.get(base + query)
        not_run, injected, _ = _settled(browser, needle)
        assert not_run and injected == 0, query


@pytest.mark.slow  # a dozen page loads in Chromium: 50-100 s on a loaded 2-core machine
def test_browser_exported_pages_show_payloads_as_text(poisoned_all, tmp_path, browser):
    kind, store = poisoned_all
    out = tmp_path / "site"
    assert main(["explore", str(store), "--export", str(out)]) == 0
    for page in sorted(out.glob("*.html")):
        browser.get(page.as_uri())
        not_run, injected, _ = _settled(browser, "planbench explore")
        assert not_run and injected == 0, page.name
