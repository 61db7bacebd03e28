"""LaTeX tables beside the CSVs: pandas' Styler with booktabs rules, labels escaped, numbers as in the report."""
from __future__ import annotations

import re

import pandas as pd

from planbench.report.numbers import fmt_value


def latex_table(df: pd.DataFrame, caption: str = "", label: str = "") -> str:
    """A ``table`` environment with a booktabs ``tabular`` (\\toprule/\\midrule/\\bottomrule); text columns left-aligned.

    Cells are formatted by the report's one number rule (fmt_value) and then LaTeX-escaped, so a
    label such as "Alg.5 (NMS-EACO) & 50% $" is typeset as written.
    """
    text = pd.DataFrame({c: [fmt_value(v, str(c)) for v in df[c]] for c in df.columns}, columns=list(df.columns))
    numeric = [pd.api.types.is_numeric_dtype(df[c]) and not pd.api.types.is_bool_dtype(df[c]) for c in df.columns]
    styler = text.style.hide(axis="index").format(escape="latex").format_index(escape="latex", axis=1)
    return styler.to_latex(
        column_format="".join("r" if n else "l" for n in numeric),
        hrules=True,
        caption=_escape(caption) if caption else None,
        label=f"tab:{label}" if label else None,
        position_float="centering",
    )


_SPECIAL = re.compile(r"([&%$#_{}~^\\])")


def _escape(s: str) -> str:
    """Escape a caption's LaTeX specials (captions are prose, not cells, so Styler does not escape them)."""
    repl = {"\\": r"\textbackslash{}", "~": r"\textasciitilde{}", "^": r"\textasciicircum{}"}
    return _SPECIAL.sub(lambda m: repl.get(m.group(1), "\\" + m.group(1)), s)
