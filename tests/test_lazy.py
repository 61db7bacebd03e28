"""Commands import only what they use: `--help` no heavy library, `plugins` no OMPL/matplotlib, `plan` no pandas.

Each check runs the command in a fresh child and reads its ``sys.modules`` at exit (no timing involved)."""
from __future__ import annotations

import ast
import json
import pathlib
import subprocess
import sys
import textwrap

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
HEAVY = ("scipy", "pandas", "matplotlib", "numba", "ompl", "dask", "optuna", "seaborn", "numpy")


def loaded_after(argv: list[str], extra: str = "") -> tuple[set[str], subprocess.CompletedProcess]:
    """Top-level packages (and a few named submodules) in sys.modules after `planbench ARGV` ran in a child."""
    code = textwrap.dedent(f"""
        import atexit, json, sys
        def _dump():
            with open({str(ROOT / '.lazy-modules.json')!r} + str(__import__('os').getpid()), 'w') as f:
                json.dump(sorted(sys.modules), f)
        atexit.register(_dump)
        {extra}
        from planbench.cli import main
        try:
            code = main({argv!r})
        except SystemExit as e:
            code = e.code
        _dump()
        sys.exit(code)
    """)
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    dumps = sorted(ROOT.glob(".lazy-modules.json*"))
    try:
        mods = set(json.loads(dumps[-1].read_text())) if dumps else set()
    finally:
        for d in dumps:
            d.unlink()
    return mods, r


def _tops(mods: set[str]) -> set[str]:
    return {m.split(".")[0] for m in mods}


@pytest.mark.parametrize("argv", [["--help"], ["plan", "--help"], ["run", "--help"], ["report", "--help"]])
def test_help_imports_no_heavy_library(argv):
    mods, r = loaded_after(argv)
    assert r.returncode == 0, r.stderr
    assert "usage: planbench" in r.stdout
    assert _tops(mods) & set(HEAVY) == set()
    assert not any(m.startswith("planbench_") for m in mods)  # no plugin either


def test_plugins_listing_imports_no_ompl_or_matplotlib():
    mods, r = loaded_after(["plugins"])
    assert r.returncode == 0, r.stderr
    assert "ompl-rrtstar" in r.stdout and "astar" in r.stdout
    assert _tops(mods) & {"ompl", "matplotlib", "pandas", "seaborn", "dask", "optuna"} == set()


def test_plan_parent_imports_only_what_plan_needs():
    mods, r = loaded_after(["plan", "maps/map2.txt", "--start", "0,0", "--goal", "39,39", "--planner", "astar", "--json"])
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["valid"] is True
    assert _tops(mods) & {"pandas", "matplotlib", "ompl", "seaborn", "dask", "optuna"} == set()
    # numba itself loads the scipy package and scipy.linalg's BLAS; the referee's clearance field adds scipy.ndimage
    # (and the parts of scipy.special it loads)
    assert {m for m in mods if m.split(".")[:2][-1] in ("stats", "sparse", "interpolate", "spatial",
                                                        "optimize") and m.startswith("scipy.")} == set()
    # only the search plugin's implementation is imported, not ACO's engine, the smoothers or OMPL's planners
    assert "planbench_search.planners" in mods
    assert {"planbench_aco.engine", "planbench_smooth.bspline", "planbench_ompl.planners",
            "planbench_kinematic.curves"} & mods == set()


def test_read_map_uses_installed_formats_and_imports_no_planner():
    from planbench.registry import build_registry

    code = ("import sys, planbench as pb; g = pb.read_map('maps/map2.txt'); print(g.width, g.height);"
            "print(sorted(m for m in sys.modules if m.startswith('planbench_') and m.count('.')))")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    size, loaded = r.stdout.splitlines()
    assert size == "40 40"
    assert all(m.startswith("planbench_formats.") for m in eval(loaded))
    assert build_registry().formats["text"].name == "text"


def test_declared_plugins_load_to_their_names(reg):
    """Every lazily declared planner and smoother imports to an object carrying the declared name."""
    from planbench.registry import build_registry

    fresh = build_registry()
    declared = [n for n in fresh.planners if not fresh.planners.is_loaded(n)]
    assert {"astar", "nms-eaco", "ompl-rrtstar", "hybrid-astar"} <= set(declared)
    before = fresh.fingerprint()
    for name in fresh.planners:
        assert fresh.planner(name).name == name
    for name in fresh.smoothers:
        assert fresh.smoother(name).name == name
    assert all(fresh.planners.is_loaded(n) for n in fresh.planners)
    assert fresh.fingerprint() == before  # loading changes nothing a worker is compared on


def test_lazy_declaration_errors_are_one_line():
    from planbench.errors import PluginError
    from planbench.registry import Registry, Register

    reg = Registry()
    Register(reg, "planner", reg.planners, "dist-x", "1.0").lazy("ghost", "no_such_module_xyz:Ghost")
    Register(reg, "planner", reg.planners, "dist-x", "1.0").lazy("renamed", "planbench_search.planners:AStar")
    assert "ghost" in reg.planners and not reg.planners.is_loaded("ghost")
    with pytest.raises(PluginError, match=r"planner 'ghost' \(dist-x\) cannot be loaded from 'no_such_module_xyz:Ghost'"):
        reg.planner("ghost")
    with pytest.raises(PluginError, match=r"declared as 'renamed' by dist-x is named 'astar'"):
        reg.planner("renamed")
    with pytest.raises(PluginError, match="must name 'module:attribute'"):
        Register(reg, "planner", reg.planners, "dist-x", "1.0").lazy("bad", "no_colon")
    with pytest.raises(PluginError, match="registered twice"):
        Register(reg, "planner", reg.planners, "dist-y", "1.0").lazy("ghost", "m:G")


# ---- the command layer's shape ----

CLI = ROOT / "planbench" / "cli"


def _imports(path: pathlib.Path) -> list[tuple[str, list[str]]]:
    """(module, names) of every import statement in a file, at any depth (inside functions too)."""
    out = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out += [(a.name, []) for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            out.append((node.module, [a.name for a in node.names]))
    return out


def test_cli_modules_form_no_import_circle():
    """The graph of planbench.cli modules importing each other (anywhere in a file) has no cycle."""
    mods = {f"planbench.cli.{p.stem}" if p.stem != "__init__" else "planbench.cli": p for p in CLI.glob("*.py")}
    graph = {m: set() for m in mods}
    for m, path in mods.items():
        for target, names in _imports(path):
            cands = [target] + [f"{target}.{n}" for n in names]
            graph[m] |= {c for c in cands if c in mods and c != m}
    graph.pop("planbench.cli.__main__", None)
    for deps in graph.values():
        deps.discard("planbench.cli.__main__")
    # the package's __init__ builds the parser from every command module; a command module must not import it back
    state: dict[str, int] = {}

    def visit(n: str, trail: list[str]) -> None:
        state[n] = 1
        for d in sorted(graph.get(n, ())):
            assert state.get(d) != 1, "import circle: " + " -> ".join(trail + [n, d])
            if d not in state:
                visit(d, trail + [n])
        state[n] = 2

    for n in sorted(graph):
        if n not in state:
            visit(n, [])
    assert len(graph) >= 9


def test_plugins_import_only_the_public_api():
    """Built-in plugins are written like third-party ones: `planbench` and its documented public modules only."""
    import planbench

    bad = []
    for path in sorted((ROOT / "plugins").rglob("*.py")):
        for module, names in _imports(path):
            if module != "planbench" and not module.startswith("planbench."):
                continue
            if module not in planbench.PUBLIC_MODULES:
                bad.append(f"{path.relative_to(ROOT)}: {module}")
            elif module == "planbench":
                bad += [f"{path.relative_to(ROOT)}: planbench.{n}" for n in names
                        if n not in planbench.__all__ and f"planbench.{n}" not in planbench.PUBLIC_MODULES]
    assert bad == []
    for name in planbench.__all__:  # every advertised name resolves
        assert getattr(planbench, name) is not None


def test_parser_constants_agree_with_their_sources():
    """`--help` repeats two tables so it imports no numpy; they must agree with the code they describe."""
    from planbench.cli import generate, report_options
    from planbench.generate.family import DEFAULT_PROBLEMS, KINDS
    from planbench.report.output import FORMATS

    assert generate.SHAPES == {k: (v[0], v[3]) for k, v in KINDS.items()}
    assert generate.DEFAULT_PROBLEMS == DEFAULT_PROBLEMS
    assert report_options.FORMATS == FORMATS


def test_first_run_note_when_numba_has_no_cache(tmp_path):
    """With an empty numba cache the note is printed; once a module's kernel is cached that module no longer counts."""
    code = textwrap.dedent("""
        import io, os, pathlib
        from planbench.cli.firstrun import NOTE, note_compiling, uncompiled_modules
        from planbench_search import kernels
        import planbench.core.raycast
        err = io.StringIO()
        print(note_compiling(err), err.getvalue().strip() == NOTE)
        before = uncompiled_modules()
        index = pathlib.Path(kernels.astar._cache._cache_file._index_path)
        index.parent.mkdir(parents=True, exist_ok=True)
        index.touch()
        print('planbench_search.kernels' in before, 'planbench_search.kernels' in uncompiled_modules(),
              'planbench.core.raycast' in uncompiled_modules())
    """)
    env = {**__import__("os").environ, "NUMBA_CACHE_DIR": str(tmp_path / "numba")}
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, env=env)
    assert r.returncode == 0, r.stderr
    assert r.stdout.split() == ["True", "True", "True", "False", "True"]

