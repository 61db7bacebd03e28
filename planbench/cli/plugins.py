"""`planbench plugins [NAME] [--kind ...] [--json]`: a compact list of what is installed, or one plugin in full."""
from __future__ import annotations

import argparse
import json
import re
import sys
from typing import Any

KINDS = ("planners", "smoothers", "formats", "metrics")


_SENTENCE_END = re.compile(r"(?<=[.!?])\s+(?=[A-Z(`\"'])")


def first_sentence(obj: Any) -> str:
    """The first whole sentence of a docstring, even when it runs over several lines (never cut mid-sentence)."""
    doc = (getattr(obj, "__doc__", None) or "").strip()
    paragraph = " ".join(line.strip() for line in doc.split("\n\n", 1)[0].splitlines())
    return _SENTENCE_END.split(paragraph, 1)[0] if paragraph else ""


def _entries(reg) -> list[dict[str, Any]]:
    """Every registered plugin as a plain dict: kind, name, first sentence of its doc, distribution, details. A plugin
    that cannot be loaded or described (its doc or parameters raise, or are not text) is listed as broken, not shown."""
    from planbench.core.interfaces import describe_params
    from planbench.errors import PluginError

    def planner_like(kind, name, cls):
        params = [{"name": p, "type": t, "default": d, "doc": _text(doc)} for p, t, d, doc in describe_params(cls.Params)]
        return {"kind": kind, "name": name, "doc": _text(first_sentence(cls)),
                "distribution": reg.origins.get(f"{kind[:-1]}:{name}", ""), "params": params}

    def fmt_entry(name, fmt):
        return {"kind": "formats", "name": name, "doc": _text(first_sentence(type(fmt))),
                "distribution": reg.origins.get(f"format:{name}", ""), "suffixes": [_text(x) for x in fmt.suffixes],
                "writable": bool(fmt.writable)}

    def metric_entry(name, metric):
        return {"kind": "metrics", "name": name, "doc": _text(metric.doc), "distribution": reg.origins.get(f"metric:{name}", "")}

    jobs = [(kind, name, lambda k=kind, n=name, t=table: planner_like(k, n, t[n]))
            for kind, table in (("planners", reg.planners), ("smoothers", reg.smoothers)) for name in sorted(table)]
    jobs += [("formats", name, lambda n=name: fmt_entry(n, reg.formats[n])) for name in sorted(reg.formats)]
    jobs += [("metrics", name, lambda n=name: metric_entry(n, reg.metrics[n])) for name in sorted(reg.metrics)]
    out: list[dict[str, Any]] = []
    for kind, name, job in jobs:
        try:
            out.append(job())
        except PluginError as exc:  # a declared plugin that fails to load: its own one-line reason
            reg.broken[f"{kind[:-1]}:{name}"] = str(exc)
        except Exception as exc:  # a plugin's description is the plugin's: it must not take the listing down
            reg.broken[f"{kind[:-1]} {name}"] = f"cannot be described: {type(exc).__name__}: {str(exc)[:200]}"
    return out


def _text(v: Any) -> str:
    """A plugin's description as text; anything but a string (or None) is the plugin's mistake."""
    if v is None:
        return ""
    if not isinstance(v, str):
        raise TypeError(f"expected text, got {type(v).__name__}")
    return v


def _jsonable(v: Any) -> Any:
    """Parameter defaults as JSON values (a float NaN/inf or an odd object becomes its text)."""
    if isinstance(v, float) and v != v or v in (float("inf"), float("-inf")):
        return str(v)
    if v is None or isinstance(v, (bool, int, float, str)):
        return v
    if isinstance(v, (list, tuple)):
        return [_jsonable(x) for x in v]
    return repr(v)


def _print_one(e: dict[str, Any]) -> None:
    print(f"{e['name']} ({e['kind'][:-1]}, from {e['distribution'] or '?'})")
    if e["doc"]:
        print(f"  {e['doc']}")
    if "params" in e:
        if not e["params"]:
            print("  no parameters")
        for p in e["params"]:
            line = f"  {p['name']} ({p['type']}) = {p['default']!r}"
            print(line + (f"\n      {p['doc']}" if p["doc"] else ""))
    if "suffixes" in e:
        print(f"  suffixes {' '.join(e['suffixes'])}, {'read/write' if e['writable'] else 'read only'}")


def _print_list(entries: list[dict[str, Any]]) -> None:
    width = max((len(e["name"]) for e in entries), default=0)
    for kind in KINDS:
        group = [e for e in entries if e["kind"] == kind]
        if not group:
            continue
        print(f"{kind}:")
        for e in group:
            extra = f" ({' '.join(e['suffixes'])})" if "suffixes" in e else ""
            print(f"  {e['name']:<{width}}  {e['doc']}{extra}")
    print("`planbench plugins NAME` shows one plugin with its parameters.")


def cmd_plugins(args: argparse.Namespace) -> int:
    from planbench.errors import UnknownPluginError
    from planbench.registry import registry

    reg = registry()
    entries = _entries(reg)
    if args.kind:
        entries = [e for e in entries if e["kind"] == args.kind]
    if args.name:
        entries = [e for e in entries if e["name"] == args.name]
        if not entries:
            known = sorted({e["name"] for e in _entries(reg) if not args.kind or e["kind"] == args.kind})
            raise UnknownPluginError(f"no {args.kind or 'plugin'} named {args.name!r}; installed: {', '.join(known)}")
    if args.json:
        for e in entries:
            for p in e.get("params", ()):
                p["default"] = _jsonable(p["default"])
        print(json.dumps(entries[0] if args.name and len(entries) == 1 else entries, indent=1, allow_nan=False))
    elif args.name:
        for e in entries:
            _print_one(e)
    else:
        _print_list(entries)
    for ep, err in sorted(reg.broken.items()):
        print(f"broken plugin {ep}: {err}", file=sys.stderr)
    return 0


def add_command(sub) -> None:
    """Register `plugins` on the ``planbench`` parser."""
    s = sub.add_parser("plugins", help="list installed planners, smoothers, map formats and metrics, or show one")
    s.add_argument("name", nargs="?", help="one plugin's name: show it with its parameters")
    s.add_argument("--kind", choices=KINDS, help="only this kind of plugin")
    s.add_argument("--json", action="store_true", help="print JSON (a list, or one object when NAME is given)")
    s.set_defaults(func=cmd_plugins, leave_at_once=True)
