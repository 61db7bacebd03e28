"""The second adversarial pass over inputs and outputs: every case a hostile user found, as a test that fails without
its fix. Bad input is one line and exit 2; nothing is silently accepted; nothing is written where it should not be.

The CLI runs in this process where only its exit status and message matter, and in a subprocess where the process
does (a file-size limit, a plugin that must be found through its entry point, an immutable file).
"""
from __future__ import annotations

import json
import math
import os
import resource
import shutil
import sqlite3
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from planbench.cli import main as cli_main
from planbench.errors import MapFormatError, PlanbenchError, PluginError, ReportError, SpecError, StoreError

ROOT = Path(__file__).resolve().parents[1]
MAP1 = ROOT / "maps" / "map1.txt"
SCEN3 = ROOT / "maps" / "movingai" / "map3.scen"


# ---------------------------------------------------------------------------------------------------------- helpers

def run_cli(capsys, *args) -> tuple[int, str, str]:
    """The CLI in this process: (exit status, stdout, stderr); argparse's own exits count as exit statuses."""
    try:
        rc = cli_main([str(a) for a in args])
    except SystemExit as exc:
        rc = exc.code if isinstance(exc.code, int) else 1
    out = capsys.readouterr()
    return rc, out.out, out.err


def one_line(rc: int, err: str) -> str:
    """The command failed as bad input must: exit 2 and one line on stderr, no traceback, no internal error."""
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert rc == 2, (rc, err)
    assert len(lines) == 1 and lines[0].startswith("planbench: error:"), err
    assert "Traceback" not in err and "internal error" not in err
    return lines[0]


def sub_cli(*args, env=None, cwd=None, fsize: int | None = None, timeout: float = 300) -> subprocess.CompletedProcess:
    """The CLI in a subprocess, optionally under `ulimit -f` (RLIMIT_FSIZE bytes)."""
    def limit():
        if fsize is not None:
            resource.setrlimit(resource.RLIMIT_FSIZE, (fsize, fsize))

    return subprocess.run([sys.executable, "-m", "planbench.cli", *map(str, args)], capture_output=True, text=True,
                          env=env, cwd=cwd, preexec_fn=limit, timeout=timeout)


def sub_one_line(r: subprocess.CompletedProcess) -> str:
    return one_line(r.returncode, r.stderr)


def plugin_site(tmp_path: Path, name: str, code: str) -> dict:
    """An environment in which a one-module plugin distribution is installed (module + dist-info with its entry point)."""
    site = tmp_path / f"site-{name}"
    site.mkdir()
    (site / f"{name}.py").write_text(textwrap.dedent(code), encoding="utf-8")
    info = site / f"{name}-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {name}\nVersion: 0.1\n", encoding="utf-8")
    (info / "entry_points.txt").write_text(f"[planbench]\n{name} = {name}\n", encoding="utf-8")
    return dict(os.environ, PYTHONPATH=os.pathsep.join([str(site), *filter(None, [os.environ.get("PYTHONPATH")])]))


def chattr(path: Path, flag: str) -> bool:
    """Set or clear the immutable attribute; False where the file system or the user cannot."""
    r = subprocess.run(["chattr", flag, str(path)], capture_output=True)
    return r.returncode == 0


@pytest.fixture
def immutable():
    """Make paths immutable (chattr +i: even root cannot write them); cleared again after the test."""
    made: list[Path] = []

    def make(path: Path) -> Path:
        if not chattr(path, "+i"):
            pytest.skip("chattr +i is not available here (needs root and ext4/xfs-like file systems)")
        made.append(path)
        return path

    yield make
    for p in reversed(made):
        chattr(p, "-i")


def write_spec(folder: Path, body: str, name: str = "spec.toml") -> Path:
    p = folder / name
    p.write_text(textwrap.dedent(body), encoding="utf-8")
    return p


BASIC = f"""
[campaign]
name = "basic"
time_limit = 60

[[maps]]
file = "{MAP1}"
start = [0, 0]
goal = [29, 29]

[[planners]]
name = "astar"
"""


@pytest.fixture(scope="module")
def store(tmp_path_factory) -> Path:
    """A small real store: A* on map1, serial (no worker processes needed for these cases)."""
    from planbench.harness import load_spec, make_executor, run_campaign
    from planbench.registry import registry

    d = tmp_path_factory.mktemp("store")
    spec = write_spec(d, BASIC)
    path = d / "basic.sqlite"
    run_campaign(load_spec(spec, registry()), path, make_executor(None, None, serial=True), registry(), quiet=True)
    return path


# ------------------------------------------------------------------------------------------------------- map formats

def _formats():
    from planbench.registry import registry

    return registry().formats


def _scen(tmp_path: Path, width: str = "5", line: str | None = None) -> Path:
    (tmp_path / "m.map").write_text("type octile\nheight 5\nwidth 5\nmap\n" + ".....\n" * 5, encoding="utf-8")
    p = tmp_path / "m.scen"
    p.write_text("version 1\n" + (line or f"0\tm.map\t{width}\t5\t0\t0\t4\t4\t5.65685425") + "\n", encoding="utf-8")
    return p


@pytest.mark.parametrize("field", ["5e1", "5.0", "٥"])
def test_scen_width_that_is_not_digits_is_one_line(tmp_path, capsys, field):
    scen = _scen(tmp_path, width=field)
    from planbench.formats import read_map

    with pytest.raises(MapFormatError, match="width field must be a whole number"):
        read_map(scen, _formats())
    msg = one_line(*run_cli(capsys, "plan", scen, "--planner", "astar")[::2])
    assert "width" in msg and str(scen) in msg


@pytest.mark.parametrize("line, what", [
    ("0\tm.map\t5\t5\t0.5\t0\t4\t4\t5.6", "start x"),
    ("x\tm.map\t5\t5\t0\t0\t4\t4\t5.6", "bucket"),
    ("0\tm.map\t5\t5\t0\t0\t4\t4\tnan", "optimal length"),
    ("0\tm.map\t5\t5\t0\t0\t4\t4\tlots", "optimal length"),
])
def test_scen_fields_are_checked_by_name(tmp_path, line, what):
    scen = _scen(tmp_path, line=line)
    with pytest.raises(MapFormatError, match=what):
        _formats()["movingai-scen"].scenarios(scen)


def test_movingai_type_hex_is_refused(tmp_path):
    p = tmp_path / "hex.map"
    p.write_text("type hex\nheight 2\nwidth 2\nmap\n..\n..\n", encoding="utf-8")
    from planbench.formats import read_map

    with pytest.raises(MapFormatError, match="'hex' is not supported.*octile"):
        read_map(p, _formats())
    p.write_text("type octile\nheight 2\nwidth 2\nmap\n..\n..\n", encoding="utf-8")
    assert read_map(p, _formats()).width == 2


@pytest.mark.parametrize("value, free", [(200, 0), (65535 // 2 - 1, 0), (65535 // 2 + 2, 25), (60000, 25)])
def test_16_bit_png_is_read_by_its_depth_not_its_pixels(tmp_path, value, free):
    from PIL import Image

    from planbench.formats import read_map

    p = tmp_path / "deep.png"
    Image.fromarray(np.full((5, 5), value, dtype=np.uint16)).save(p)
    assert Image.open(p).mode.startswith("I")
    grid = read_map(p, _formats())
    assert int((~grid.occupied).sum()) == free


def test_16_bit_pgm_uses_its_maxval(tmp_path):
    from planbench.formats import read_map

    p = tmp_path / "deep.pgm"
    p.write_bytes(b"P5\n# a comment\n2 1\n1000\n" + np.array([100, 900], dtype=">u2").tobytes())
    grid = read_map(p, _formats())
    assert grid.occupied.tolist() == [[True, False]]


def _ros(tmp_path: Path, extra: str) -> Path:
    from PIL import Image

    Image.fromarray(np.array([[0, 255, 128]], dtype=np.uint8)).save(tmp_path / "m.pgm")
    p = tmp_path / "m.yaml"
    p.write_text("image: m.pgm\nresolution: 0.05\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n" + extra,
                 encoding="utf-8")
    return p


@pytest.mark.parametrize("origin", ['"12"', '"1,2,0"', "12", "[1]", "[1, 2, 3, 4]", '["a", 2, 0]', "[true, 2, 0]"])
def test_ros_origin_must_be_a_list_of_numbers(tmp_path, origin):
    from planbench.formats import read_map

    with pytest.raises(MapFormatError, match="origin"):
        read_map(_ros(tmp_path, f"origin: {origin}\n"), _formats())


def test_ros_modes_trinary_and_scale_agree_and_raw_is_refused(tmp_path):
    from planbench.formats import read_map

    fmts = _formats()
    trinary = read_map(_ros(tmp_path, "origin: [1.5, -2, 0]\n"), fmts)
    scale = read_map(_ros(tmp_path, "origin: [1.5, -2, 0]\nmode: scale\n"), fmts)
    assert trinary.occupied.tolist() == scale.occupied.tolist() == [[True, False, True]]
    assert trinary.origin == (1.5, -2.0) and scale.meta["mode"] == "scale"
    for mode in ("raw", "fancy"):
        with pytest.raises(MapFormatError, match=f"mode '{mode}' is not supported"):
            read_map(_ros(tmp_path, f"origin: [0, 0, 0]\nmode: {mode}\n"), fmts)


def test_symlink_loop_map_is_one_line(tmp_path, capsys):
    loop = tmp_path / "loop.txt"
    loop.symlink_to(tmp_path / "loop2.txt")
    (tmp_path / "loop2.txt").symlink_to(loop)
    msg = one_line(*run_cli(capsys, "check-map", loop)[::2])
    assert "loops" in msg
    spec = write_spec(tmp_path, BASIC.replace(str(MAP1), str(loop)))
    msg = one_line(*run_cli(capsys, "run", spec, "--serial", "--quiet")[::2])
    assert "loops" in msg and not (tmp_path / "spec.sqlite").exists()


def test_check_map_of_a_folder_says_it_is_a_folder(tmp_path, capsys):
    msg = one_line(*run_cli(capsys, "check-map", ROOT / "maps")[::2])
    assert "is a folder" in msg and "no such" not in msg


class _RaisingFormat:
    name, suffixes, writable = "boom", (".boom",), False

    def read(self, path):
        raise KeyError("the plugin's own bug")

    def scenarios(self, path):
        return []


class _SleepingFormat(_RaisingFormat):
    def read(self, path):
        import time

        time.sleep(30)


def test_a_format_plugin_that_raises_is_its_own_error(tmp_path):
    from planbench.formats import read_map

    p = tmp_path / "m.boom"
    p.write_text("x", encoding="utf-8")
    with pytest.raises(PluginError, match="map format 'boom' failed: KeyError"):
        read_map(p, {"boom": _RaisingFormat()})


def test_a_format_plugin_that_sleeps_is_bounded(tmp_path):
    from planbench.formats import read_map

    p = tmp_path / "m.boom"
    p.write_text("x", encoding="utf-8")
    with pytest.raises(PluginError, match="did not read the file within 0.5 s"):  # not after the plugin's 30 s sleep
        read_map(p, {"boom": _SleepingFormat()}, time_limit=0.5)


FORMAT_PLUGIN = """
    import time
    import planbench as pb
    from planbench.formats import MapFormat


    class Raising(MapFormat):
        name = "raising"
        suffixes = (".raise",)

        def read(self, path):
            return 1 / 0


    class Sleeping(MapFormat):
        name = "sleeping"
        suffixes = (".sleep",)

        def read(self, path):
            time.sleep(600)


    @pb.hookimpl
    def register_map_formats(register):
        register(Raising())
        register(Sleeping())
"""


def test_format_plugins_that_raise_or_sleep_through_the_cli(tmp_path):
    env = plugin_site(tmp_path, "pb_badformats", FORMAT_PLUGIN)
    (tmp_path / "m.raise").write_text("x", encoding="utf-8")
    (tmp_path / "m.sleep").write_text("x", encoding="utf-8")
    msg = sub_one_line(sub_cli("check-map", tmp_path / "m.raise", env=env))
    assert "map format 'raising' failed: ZeroDivisionError" in msg
    msg = sub_one_line(sub_cli("check-map", tmp_path / "m.sleep", "--time-limit", "1", env=env, timeout=120))
    assert "within 1 s" in msg


METRIC_PLUGIN = """
    import planbench as pb
    from planbench.formats import Metric


    class Loud:
        def __str__(self):
            raise RuntimeError("a doc that cannot be shown")

        __format__ = lambda self, spec: str(self)


    @pb.hookimpl
    def register_metrics(register):
        register(Metric("fine", lambda path, problem: 1.0, "a metric that works"))
        register(Metric("loud", lambda path, problem: 1.0, Loud()))


    @pb.hookimpl
    def register_map_formats(register):
        raise RuntimeError("cannot register")
"""


def test_a_metric_plugin_that_raises_while_listed(tmp_path):
    env = plugin_site(tmp_path, "pb_badmetric", METRIC_PLUGIN)
    for args in (["plugins"], ["plugins", "--kind", "metrics"], ["plugins", "--json"], ["plugins", "loud"]):
        r = sub_cli(*args, env=env)
        assert r.returncode in (0, 2) and "Traceback" not in r.stderr and "internal error" not in r.stderr, (args, r.stderr)
    r = sub_cli("plugins", "--kind", "metrics", env=env)
    assert r.returncode == 0 and "fine" in r.stdout and "a metric that works" in r.stdout
    assert "loud" in r.stderr and "broken" in r.stderr


# -------------------------------------------------------------------------------------------------------------- specs

def _parse(tmp_path: Path, body: str, tuned=None):
    from planbench.harness.spec import parse_spec
    from planbench.registry import registry

    return parse_spec(textwrap.dedent(body), tmp_path / "spec.toml", registry(), tuned)


def _planner_spec(extra: str, planner: str = "astar") -> str:
    return BASIC.replace('name = "astar"\n', f'name = "{planner}"\n{extra}\n')


@pytest.mark.parametrize("extra, match", [
    ('smoother_params = { samples = 5 }', "smoother_params without a smoother"),
    ('smoother = "none"\nsmoother_params = { samples = 5 }', "smoother_params without a smoother"),
    ('label = ""', "label '' is empty"),
    ('label = "   "', "is empty"),
    ('label = "A\\nB"', "control character"),
    ('label = "A\\tB"', "control character"),
    ('label = " A"', "starts or ends with blanks"),
])
def test_planner_entries_refused(tmp_path, extra, match):
    with pytest.raises(SpecError, match=match):
        _parse(tmp_path, _planner_spec(extra))


def test_a_visible_label_is_accepted(tmp_path):
    spec = _parse(tmp_path, _planner_spec('label = "A* (8-conn.)"'))
    assert spec.planners[0].label == "A* (8-conn.)"


def _experiment_spec(extra: str) -> str:
    return f"""
    [campaign]
    name = "ex"

    [[experiments]]
    name = "one"
    {extra}

      [[experiments.maps]]
      file = "{MAP1}"
      start = [0, 0]
      goal = [29, 29]

      [[experiments.planners]]
      name = "astar"
      label = "A*"
    """


@pytest.mark.parametrize("extra, match", [
    ('paper_table = "42"', "paper_table must be one of '3', '6-8'"),
    ('paper_table = ""', "paper_table must be one of"),
    ("turning_radius = -1", "turning_radius must be > 0"),
    ("turning_radius = 0", "turning_radius must be > 0"),
])
def test_experiment_keys_refused(tmp_path, extra, match):
    with pytest.raises(SpecError, match=match):
        _parse(tmp_path, _experiment_spec(extra))
    _parse(tmp_path, _experiment_spec('paper_table = "6-8"\nturning_radius = 1.5'))


@pytest.mark.parametrize("name", ["", " ", "a\nb"])
def test_campaign_name_must_be_visible(tmp_path, name):
    with pytest.raises(SpecError, match=r"\[campaign\]: name"):
        _parse(tmp_path, BASIC.replace('name = "basic"', f"name = {json.dumps(name)}"))


def test_huge_start_heading_is_refused_and_a_large_one_wrapped_for_planner_and_referee(tmp_path, reg):
    from planbench.harness.tasks import expand
    from planbench.oracle import optimum

    body = BASIC.replace("goal = [29, 29]", "goal = [29, 29]\nstart_heading = {h}")
    with pytest.raises(SpecError, match="start_heading = 1e\\+16 is not a usable angle"):
        _parse(tmp_path, body.format(h="1e16"))
    spec = _parse(tmp_path, body.format(h="7.0"))
    wrapped = spec.maps[0].start_heading
    assert wrapped == pytest.approx(7.0 - 2 * math.pi, abs=1e-12) and -math.pi <= wrapped < math.pi
    task = expand(spec, reg, optimum)[0]
    assert task.start_heading == wrapped and task.problem().start_heading == wrapped  # planner and referee alike
    assert _parse(tmp_path, body.format(h="-3.0")).maps[0].start_heading == -3.0  # within one turn: kept as written


def test_campaign_start_heading_is_checked_and_wrapped_like_a_map_entrys(tmp_path):
    body = BASIC.replace("time_limit = 60", "time_limit = 60\nstart_heading = {h}")
    with pytest.raises(SpecError, match="start_heading = 1e\\+16 is not a usable angle"):
        _parse(tmp_path, body.format(h="1e16"))
    ex = _parse(tmp_path, body.format(h="7.0")).experiments[0]
    assert ex.start_heading == pytest.approx(7.0 - 2 * math.pi, abs=1e-12)


def test_memory_limit_beyond_any_machine_is_refused(tmp_path):
    body = BASIC.replace("time_limit = 60", "time_limit = 60\nmemory_limit = {m}")
    with pytest.raises(SpecError, match="memory_limit = 1e\\+300 MiB is beyond"):
        _parse(tmp_path, body.format(m="1e300"))
    assert _parse(tmp_path, body.format(m="2048")).memory_limit == 2048.0


def test_a_tuned_file_without_the_labels_table(tmp_path):
    tuned = tmp_path / "tuned.toml"
    tuned.write_text('["Other"]\nplanner = "aco"\nparams = { alpha = 1.0 }\ntrials = 1\nobjective = 1.0\n'
                     'training_spec = "t"\nseed = 0\n', encoding="utf-8")
    with pytest.raises(SpecError, match="no table for any planner label"):
        _parse(tmp_path, _experiment_spec('tuned = "tuned.toml"'))
    with pytest.raises(SpecError, match="no table for any planner label"):
        _parse(tmp_path, _experiment_spec(""), tuned=tuned)
    tuned.write_text(tuned.read_text(encoding="utf-8").replace('["Other"]', '["A*"]').replace('"aco"', '"astar"')
                     .replace("{ alpha = 1.0 }", "{}"), encoding="utf-8")
    spec = _parse(tmp_path, _experiment_spec('tuned = "tuned.toml"'))
    assert spec.planners[0].label == "A*"


def test_a_spec_with_a_utf8_bom_is_read(tmp_path, reg):
    from planbench.harness import load_spec

    p = tmp_path / "bom.toml"
    p.write_bytes(b"\xef\xbb\xbf" + textwrap.dedent(BASIC).encode("utf-8"))
    spec = load_spec(p, reg)
    assert spec.name == "basic" and len(spec.maps) == 1 and not spec.source.startswith("\ufeff")


@pytest.mark.parametrize("selection, match", [
    ("buckets = [999]", "no line is in bucket 999"),
    ("lines = [1000]", "line 1000 does not exist"),
    ("lines = [-1]", "line -1 does not exist"),
    ("buckets = [4]\nlines = [999]", "line 999 does not exist"),
])
def test_scen_selections_that_select_nothing(tmp_path, reg, capsys, selection, match):
    from planbench.harness.tasks import expand
    from planbench.oracle import optimum

    body = f"""
    [[maps]]
    scen = "{SCEN3}"
    {selection}

    [[planners]]
    name = "astar"
    """
    with pytest.raises(SpecError, match=match):
        expand(_parse(tmp_path, body), reg, optimum)
    spec = write_spec(tmp_path, body)
    msg = one_line(*run_cli(capsys, "run", spec, "--serial", "--quiet")[::2])
    assert match.split()[0] in msg and not (tmp_path / "spec.sqlite").exists()


def test_scen_selection_of_lines_that_exist_but_another_bucket(tmp_path, reg):
    from planbench.harness.tasks import expand
    from planbench.oracle import optimum

    lines = _formats()["movingai-scen"].scenarios(SCEN3)
    other = next(s for s in lines if s.bucket != lines[0].bucket)
    body = f"""
    [[maps]]
    scen = "{SCEN3}"
    buckets = [{other.bucket}]
    lines = [0]

    [[planners]]
    name = "astar"
    """
    with pytest.raises(SpecError, match="picks no problem"):
        expand(_parse(tmp_path, body), reg, optimum)


def test_a_text_map_as_scen_is_refused(tmp_path, reg):
    from planbench.harness.tasks import expand
    from planbench.oracle import optimum

    body = f"""
    [[maps]]
    scen = "{MAP1}"

    [[planners]]
    name = "astar"
    """
    with pytest.raises(SpecError, match="'scen' needs a scenario file"):
        expand(_parse(tmp_path, body), reg, optimum)


# ------------------------------------------------------------------------------------------------------ CLI arguments

def test_negative_start_is_a_value_not_an_option(capsys):
    msg = one_line(*run_cli(capsys, "plan", MAP1, "--start", "-1,0", "--goal", "29,29", "--planner", "astar")[::2])
    assert "outside map" in msg and "expected one argument" not in msg


def test_scen_with_start_but_no_goal_is_refused(capsys):
    msg = one_line(*run_cli(capsys, "plan", SCEN3, "--start", "0,0", "--planner", "astar")[::2])
    assert "give both --start X,Y and --goal X,Y" in msg


def test_reproduce_needs_a_name(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    msg = one_line(*run_cli(capsys, "reproduce")[::2])
    assert "name one bundled spec" in msg and "paper" in msg
    msg = one_line(*run_cli(capsys, "reproduce", "paper", "--spec", tmp_path / "x.toml")[::2])
    assert "not both" in msg
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("option, value", [("--trials", "1e20"), ("--trials", "100000000000000000000"), ("--trials", "0"),
                                           ("--seed", "-1"), ("--seed", str(2**40)), ("--penalty", "nan"),
                                           ("--penalty", "-100"), ("--penalty", "inf"), ("--workers", "0")])
def test_tune_options_out_of_range(tmp_path, capsys, option, value):
    spec = write_spec(tmp_path, BASIC)
    msg = one_line(*run_cli(capsys, "tune", spec, "-o", tmp_path / "t.toml", option, value)[::2])
    assert option.lstrip("-") in msg
    assert not (tmp_path / "t.toml").exists() and not (tmp_path / "spec.tune.sqlite").exists()


def _bad_paths(tmp_path: Path, immutable) -> dict[str, Path]:
    (tmp_path / "a-file").write_text("x", encoding="utf-8")
    locked = tmp_path / "locked"
    locked.mkdir()
    immutable(locked)
    return {"under a file": tmp_path / "a-file" / "out", "name too long": tmp_path / ("n" * 300),
            "missing folder": tmp_path / "nowhere" / "deeper" / "x", "immutable folder": locked / "out"}


@pytest.mark.parametrize("case", ["under a file", "name too long", "immutable folder"])
def test_plot_into_an_unwritable_path_is_refused_before_planning(tmp_path, capsys, immutable, case):
    target = _bad_paths(tmp_path, immutable)[case].with_suffix(".png")
    msg = one_line(*run_cli(capsys, "plan", MAP1, "--start", "0,0", "--goal", "29,29", "--planner", "astar",
                            "--plot", target)[::2])
    assert "--plot" in msg


@pytest.mark.parametrize("case", ["under a file", "name too long", "immutable folder"])
def test_report_and_export_into_unwritable_paths(tmp_path, capsys, store, immutable, case):
    target = _bad_paths(tmp_path, immutable)[case]
    msg = one_line(*run_cli(capsys, "report", store, "-o", target)[::2])
    assert "-o" in msg or "cannot" in msg
    msg = one_line(*run_cli(capsys, "export", "ompl", store, "-o", target.with_suffix(".log"))[::2])
    assert "-o" in msg


@pytest.mark.parametrize("case", ["under a file", "name too long", "immutable folder"])
def test_tune_and_new_plugin_into_unwritable_paths(tmp_path, capsys, immutable, case):
    target = _bad_paths(tmp_path, immutable)[case]
    spec = write_spec(tmp_path, BASIC)
    msg = one_line(*run_cli(capsys, "tune", spec, "-o", target.with_suffix(".toml"), "--trials", "1", "--serial")[::2])
    assert "-o" in msg and not (tmp_path / "spec.tune.sqlite").exists()
    msg = one_line(*run_cli(capsys, "new-plugin", "my-planner", "-o", target)[::2])
    assert "-o" in msg


def test_a_300_character_plugin_name_leaves_nothing(tmp_path, capsys):
    name = "a" * 300
    msg = one_line(*run_cli(capsys, "new-plugin", name, "-o", tmp_path / "p")[::2])
    assert "300 characters" in msg and not (tmp_path / "p").exists()
    msg = one_line(*run_cli(capsys, "new-plugin", "my-planner\n", "-o", tmp_path / "q")[::2])
    assert "lower-case words" in msg and not (tmp_path / "q").exists()


def test_a_plugin_folder_that_fails_half_way_is_removed(tmp_path, monkeypatch):
    from planbench import scaffold

    calls = {"n": 0}
    real = Path.write_text

    def flaky(self, *a, **k):
        calls["n"] += 1
        if calls["n"] == 3:
            raise OSError(27, "File too large")
        return real(self, *a, **k)

    monkeypatch.setattr(Path, "write_text", flaky)
    with pytest.raises(PlanbenchError, match="nothing was left behind"):
        scaffold.write_plugin("my-planner", tmp_path / "p")
    assert not (tmp_path / "p").exists()


# ------------------------------------------------------------------------------------------------------------ stores

def test_a_corrupted_store_page_is_one_line(tmp_path, capsys, store):
    bad = tmp_path / "bad.sqlite"
    shutil.copy(store, bad)
    with sqlite3.connect(bad) as db:
        db.execute("PRAGMA wal_checkpoint(TRUNCATE)")
    data = bytearray(bad.read_bytes())
    page = 4096
    assert len(data) > 3 * page
    data[page:len(data)] = os.urandom(len(data) - page)  # every page after the schema's first one is garbage
    bad.write_bytes(bytes(data))
    for args in (["results", bad], ["report", bad, "-o", tmp_path / "rep"], ["export", "ompl", bad, "-o", tmp_path / "x.log"]):
        msg = one_line(*run_cli(capsys, *args)[::2])
        assert str(bad) in msg


def test_an_immutable_store_file_is_one_line_and_says_why(tmp_path, store, immutable):
    d = tmp_path / "ro"
    d.mkdir()
    copy = d / "basic.sqlite"
    shutil.copy(store, copy)
    spec = write_spec(tmp_path, BASIC)
    immutable(copy)
    r = sub_cli("run", spec, "--store", copy, "--serial", "--quiet")
    msg = sub_one_line(r)
    assert "not a planbench result store" not in msg and "cannot write the store" in msg


def test_a_valid_store_in_an_immutable_folder_reads(tmp_path, store, immutable):
    d = tmp_path / "ro"
    d.mkdir()
    copy = d / "basic.sqlite"
    src, dst = sqlite3.connect(store), sqlite3.connect(copy)
    src.backup(dst)
    src.close()
    dst.close()  # the last connection closed: no -wal or -shm file beside it, and the folder cannot make them
    assert sorted(p.name for p in d.iterdir()) == ["basic.sqlite"]
    immutable(d)
    r = sub_cli("results", copy)
    assert r.returncode == 0, r.stderr
    assert "astar" in r.stdout and "not a planbench result store" not in r.stderr
    spec = write_spec(tmp_path, BASIC.replace('name = "basic"', 'name = "more"'))
    msg = sub_one_line(sub_cli("run", spec, "--store", copy, "--serial", "--quiet"))
    assert "not a planbench result store" not in msg and "cannot write the store" in msg


def test_ulimit_during_run_and_report_is_one_line(tmp_path, store):
    spec = write_spec(tmp_path, BASIC)
    r = sub_cli("run", spec, "--store", tmp_path / "new.sqlite", "--serial", "--quiet", fsize=8192)
    msg = sub_one_line(r)
    assert "not a planbench result store" not in msg and ("ulimit" in msg or "cannot write" in msg)
    r = sub_cli("report", store, "-o", tmp_path / "rep", fsize=20000)
    sub_one_line(r)
    valid = tmp_path / "valid.sqlite"  # a valid store that cannot grow: not "not a planbench result store"
    src, dst = sqlite3.connect(store), sqlite3.connect(valid)
    src.backup(dst)
    src.close()
    dst.close()
    r = sub_cli("run", write_spec(tmp_path, BASIC.replace('name = "basic"', 'name = "other"'), "other.toml"), "--store", valid,
                "--serial", "--quiet", fsize=4096)
    msg = sub_one_line(r)
    assert "not a planbench result store" not in msg and "cannot write" in msg


def test_report_on_an_empty_store(tmp_path, capsys):
    from planbench.harness.store import Store

    Store(tmp_path / "empty.sqlite").close()
    msg = one_line(*run_cli(capsys, "report", tmp_path / "empty.sqlite", "-o", tmp_path / "rep")[::2])
    assert "holds no runs" in msg and "[]" not in msg


def _task():
    from planbench.harness.tasks import Task

    return Task(key="k", campaign="c", experiment="e", map_name="m", problem_name="m", shape=(2, 2), occupied=b"\x00",
                diagonal="no-cut", start=(0, 0), goal=(1, 1), planner="p", label="p", params={}, smoother=None,
                smoother_params={}, seed=0, budget=None, time_limit=1.0, optimum=1.0)


def test_a_plugin_made_status_is_stored_as_an_error(tmp_path):
    from planbench.evaluate import RunOutcome
    from planbench.harness.campaign import referee_again
    from planbench.harness.store import Store

    out = RunOutcome("awesome", True, "it went great")
    task = _task()
    referee_again(task, {"outcome": out}, {})
    assert out.status == "error" and not out.valid and "'awesome'" in out.reason
    with Store(tmp_path / "s.sqlite") as s:  # and the store refuses one that reached it another way
        s.add(task, {"status": "awesome", "reason": "no outcome"})
        row = s.db.execute("SELECT status, reason FROM runs").fetchone()
    assert row[0] == "error" and "'awesome'" in row[1]


def test_a_10_mb_message_is_capped(tmp_path):
    from planbench.harness.store import MAX_MESSAGE, Store

    with Store(tmp_path / "s.sqlite") as s:
        s.add(_task(), {"status": "error", "reason": "x" * 10_000_000})
        (reason,) = s.db.execute("SELECT reason FROM runs").fetchone()
    assert len(reason) < MAX_MESSAGE + 100 and reason.startswith("x" * MAX_MESSAGE)
    assert f"{10_000_000 - MAX_MESSAGE:,} more characters cut" in reason


def test_iterations_reason_shows_what_the_planner_returned():
    from planbench.evaluate import RunOutcome
    from planbench.harness.campaign import referee_again

    out = RunOutcome("solved", True, "", iterations=-5, path=[[0, 0], [1, 1]], grid_path=True)
    referee_again(_task(), {"outcome": out}, {})
    assert out.status == "invalid" and "iterations = -5" in out.reason


def test_reasons_print_plain_numbers():
    from planbench.core.gridmap import GridMap
    from planbench.core.model import Path as PbPath, Problem
    from planbench.referee import check_path

    grid = GridMap(np.zeros((30, 30), dtype=bool), name="open")
    verdict = check_path(PbPath(np.array([[29.5, 29.5], [28.5, 28.5]])), Problem(grid, (0, 0), (29, 29)))
    assert not verdict.valid and "np." not in verdict.reason and "(29, 29)" in verdict.reason


def test_tune_rows_and_campaign_rows_stay_apart(tmp_path, capsys, store):
    mixed = tmp_path / "mixed.sqlite"
    shutil.copy(store, mixed)
    spec = write_spec(tmp_path, BASIC)
    msg = one_line(*run_cli(capsys, "tune", spec, "-o", tmp_path / "t.toml", "--store", mixed, "--trials", "1", "--serial")[::2])
    assert "holds the runs of campaign 'basic'" in msg
    with sqlite3.connect(mixed) as db:
        db.execute("UPDATE runs SET campaign = 'tune:basic'")
    msg = one_line(*run_cli(capsys, "run", spec, "--store", mixed, "--serial", "--quiet")[::2])
    assert "tuning runs" in msg
    with sqlite3.connect(mixed) as db:
        assert db.execute("SELECT COUNT(*) FROM runs WHERE campaign = 'basic'").fetchone()[0] == 0


# ---------------------------------------------------------------------------------------------------- export, report

def test_export_has_the_memory_status_and_keeps_a_users_file(tmp_path, capsys, store):
    from planbench.export_ompl import STATUSES

    assert STATUSES[:6] == ("solved", "failed", "timeout", "error", "crashed", "invalid") and "memory" in STATUSES
    mine = tmp_path / "notes.log"
    mine.write_text("my own notes\n", encoding="utf-8")
    msg = one_line(*run_cli(capsys, "export", "ompl", store, "-o", mine)[::2])
    assert "not an OMPL log planbench wrote" in msg and mine.read_text(encoding="utf-8") == "my own notes\n"
    rc, _, err = run_cli(capsys, "export", "ompl", store, "-o", tmp_path / "run.log")
    assert rc == 0, err
    assert "status|" + "|".join(STATUSES) in (tmp_path / "run.log").read_text(encoding="utf-8")
    rc, _, err = run_cli(capsys, "export", "ompl", store, "-o", tmp_path / "run.log")  # its own log: replaced
    assert rc == 0, err
    rc, _, err = run_cli(capsys, "export", "ompl", store, "-o", mine, "--force")
    assert rc == 0 and mine.read_text(encoding="utf-8").startswith("planbench version")


COLLIDING = f"""
[campaign]
name = "names"
time_limit = 60

[[experiments]]
name = "??"  # an empty name is refused now (issue 30); "??" and "!!" both leave no letters for a file name

  [[experiments.maps]]
  file = "{MAP1}"
  name = "Map A"
  start = [0, 0]
  goal = [29, 29]

  [[experiments.maps]]
  file = "{MAP1}"
  name = "map-a"
  start = [0, 0]
  goal = [10, 0]

  [[experiments.planners]]
  name = "astar"
  label = "<script>alert(1)</script>"

[[experiments]]
name = "!!"

  [[experiments.maps]]
  file = "{MAP1}"
  name = "Map A"
  start = [0, 0]
  goal = [4, 0]

  [[experiments.planners]]
  name = "astar"
  label = "<script>alert(1)</script>"
"""


@pytest.fixture(scope="module")
def colliding_report(tmp_path_factory):
    from planbench.harness import load_spec, make_executor, run_campaign
    from planbench.registry import registry
    from planbench.report import build_report

    d = tmp_path_factory.mktemp("names")
    spec = write_spec(d, COLLIDING)
    run_campaign(load_spec(spec, registry()), d / "s.sqlite", make_executor(None, None, serial=True), registry(), quiet=True)
    out = build_report(d / "s.sqlite", d / "rep")
    return d / "s.sqlite", out


def test_report_file_names_are_unique_per_experiment_and_entry(colliding_report):
    from planbench.report.output import file_stems

    _, out = colliding_report
    stems = file_stems([("", "Map A"), ("", "map-a"), ("!!", "Map A"), ("", None), ("!!", None)])
    assert len(set(stems.values())) == 5 and all(stems.values())
    assert file_stems([("comparison", "Map-1")])[("comparison", "Map-1")] == "comparison-map-1"  # no clash: unchanged
    metrics = sorted(p.name for p in (out / "tables").glob("*-metrics.csv"))
    assert len(metrics) == 3, metrics
    texts = {(out / "tables" / m).read_text(encoding="utf-8") for m in metrics}
    assert len(texts) == 3  # three problems (different optima), three tables, none overwritten
    figures = sorted(p.name for p in (out / "figures").glob("*-paths.png"))
    assert len(figures) == 3, figures
    html = (out / "index.html").read_text(encoding="utf-8")
    assert html.count("data:image/png;base64,") == len(list((out / "figures").glob("*.png")))


def test_report_escapes_labels_in_markdown(colliding_report):
    _, out = colliding_report
    md = (out / "report.md").read_text(encoding="utf-8")
    assert "&lt;script&gt;alert(1)&lt;/script&gt;" in md and "<script>" not in md
    assert "<script>alert" not in (out / "index.html").read_text(encoding="utf-8")


def test_report_manifest_never_follows_a_link_out_of_the_folder(tmp_path, colliding_report):
    from planbench.report import build_report

    store_path, _ = colliding_report
    out = tmp_path / "rep"
    build_report(store_path, out)
    victim = tmp_path / "victim"
    victim.mkdir()
    (victim / "secret.txt").write_text("mine", encoding="utf-8")
    (victim / "secret.csv").write_text("mine", encoding="utf-8")
    shutil.rmtree(out / "tables")
    (out / "tables").symlink_to(Path("..") / "victim")
    manifest = json.loads((out / ".planbench-report.json").read_text(encoding="utf-8"))
    manifest["files"] += ["tables/secret.txt", "tables/secret.csv", "tables/../../victim/secret.txt", "../victim/secret.csv"]
    (out / ".planbench-report.json").write_text(json.dumps(manifest), encoding="utf-8")
    with pytest.raises(ReportError, match="symbolic link"):
        build_report(store_path, out)
    assert sorted(p.name for p in victim.iterdir()) == ["secret.csv", "secret.txt"]


def test_report_never_writes_through_a_linked_file(tmp_path, colliding_report):
    from planbench.report import build_report

    store_path, _ = colliding_report
    out = tmp_path / "rep"
    build_report(store_path, out)
    victim = tmp_path / "victim.md"
    victim.write_text("mine", encoding="utf-8")
    (out / "report.md").unlink()
    (out / "report.md").symlink_to(victim)
    with pytest.raises(ReportError, match="symbolic link"):
        build_report(store_path, out)
    assert victim.read_text(encoding="utf-8") == "mine"


def test_forged_manifest_entries_are_not_removed(tmp_path, colliding_report):
    from planbench.report import build_report

    store_path, _ = colliding_report
    out = tmp_path / "rep"
    build_report(store_path, out)
    (out / "notes").mkdir()
    keep = [out / "notes" / "plan.csv", out / "tables" / "mine.txt", out / "mine.md"]
    for k in keep:
        k.write_text("mine", encoding="utf-8")
    manifest = json.loads((out / ".planbench-report.json").read_text(encoding="utf-8"))
    manifest["files"] += ["notes/plan.csv", "tables/mine.txt", "mine.md"]
    (out / ".planbench-report.json").write_text(json.dumps(manifest), encoding="utf-8")
    build_report(store_path, out)
    assert all(k.read_text(encoding="utf-8") == "mine" for k in keep)


def test_a_killed_report_is_rerun_without_force(tmp_path):
    from planbench.report.output import MANIFEST, ReportFolder

    out = tmp_path / "rep"
    first = ReportFolder.open(out)
    assert (out / MANIFEST).is_file()  # the folder is the report's from the start
    first.claim("tables/a.csv").write_text("1", encoding="utf-8")
    first.claim("figures/a.png").write_bytes(b"png")
    # killed here (-9): no finish(), no abort()
    again = ReportFolder.open(out)
    again.claim("tables/a.csv").write_text("2", encoding="utf-8")
    again.finish()
    assert (out / "tables" / "a.csv").read_text(encoding="utf-8") == "2" and not (out / "figures" / "a.png").exists()
    assert not list(out.glob(".planbench-report-*"))  # no temporary manifest left


@pytest.mark.slow
def test_a_report_killed_with_sigkill_reruns(tmp_path, colliding_report):
    import signal
    import time

    store_path, _ = colliding_report
    out = tmp_path / "rep"
    proc = subprocess.Popen([sys.executable, "-m", "planbench.cli", "report", str(store_path), "-o", str(out)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    for _ in range(600):
        if list((out / "figures").glob("*.png")) if (out / "figures").is_dir() else []:
            break
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    r = sub_cli("report", store_path, "-o", out)
    assert r.returncode == 0, r.stderr


# ------------------------------------------------------------------------------------------------------------ generate

def test_generate_force_removes_only_what_the_earlier_family_wrote(tmp_path, capsys):
    out = tmp_path / "fam"
    base = ["generate", "random", "-o", out, "--name", "fam", "--size", "8", "8", "--problems", "1"]
    rc, _, err = run_cli(capsys, *base, "--count", "3")
    assert rc == 0, err
    (out / "fam-9.map").write_text("the user's own map\n", encoding="utf-8")
    rc, _, err = run_cli(capsys, *base, "--count", "2", "--force")
    assert rc == 0, err
    assert (out / "fam-9.map").read_text(encoding="utf-8") == "the user's own map\n"
    assert not (out / "fam-2.map").exists() and not (out / "fam-2.scen").exists()
    assert sorted(p.name for p in out.iterdir()) == ["fam-0.map", "fam-0.scen", "fam-1.map", "fam-1.scen", "fam-9.map",
                                                     "fam.family.toml"]


def test_generate_under_ulimit_leaves_no_partial_family(tmp_path):
    out = tmp_path / "fam"
    r = sub_cli("generate", "random", "-o", out, "--name", "big", "--size", "64", "64", "--count", "3", "--problems", "1",
                fsize=3000)
    sub_one_line(r)
    assert not out.exists() or sorted(p.name for p in out.iterdir()) == []
    out.mkdir(exist_ok=True)
    (out / "keep.txt").write_text("mine", encoding="utf-8")
    r = sub_cli("generate", "random", "-o", out, "--name", "big", "--size", "64", "64", "--count", "3", "--problems", "1",
                fsize=3000)
    sub_one_line(r)
    assert sorted(p.name for p in out.iterdir()) == ["keep.txt"]


SMOOTHER_PLUGIN = """
    import planbench as pb
    from planbench.errors import PluginError


    class Stubborn(pb.Smoother):
        \"\"\"A smoother that always says why it cannot smooth.\"\"\"

        name = "stubborn"

        def smooth(self, path, problem):
            raise PluginError("the corridor is too narrow for a curve")


    @pb.hookimpl
    def register_smoothers(register):
        register(Stubborn)
"""


def test_plan_prints_the_smoothers_failure_reason(tmp_path):
    env = plugin_site(tmp_path, "pb_stubborn", SMOOTHER_PLUGIN)
    r = sub_cli("plan", MAP1, "--start", "0,0", "--goal", "29,29", "--planner", "astar", "--smoother", "stubborn", env=env)
    assert r.returncode == 0, r.stderr
    line = next(ln for ln in r.stdout.splitlines() if "smoothed by stubborn" in ln)
    assert "valid False" in line and "the corridor is too narrow for a curve" in line
