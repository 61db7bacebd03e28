"""How numbers print in tables (Markdown, HTML, LaTeX) and in `planbench results`: one rule everywhere.

p-values keep their magnitude (scientific notation below 1e-3, so 4e-6 is not "0.00"), a rounded
value never prints as negative zero, and planning time is in milliseconds wherever it is shown.
"""
from __future__ import annotations

import math
import re
from typing import Any

import numpy as np

P_SCIENTIFIC_BELOW = 1e-3


def is_p_column(column: str) -> bool:
    """'p', 'p (Holm)', 'p-value', 'Friedman p', 'Nemenyi p vs reference' hold probabilities; other columns are
    measurements (a "Friedman p" of 2.83e-06 printed as 0.00 before)."""
    c = column.strip().lower()
    return "p" in re.split(r"[\s()]+", c) or c.startswith("p-") or " p-" in c


def _no_negative_zero(text: str) -> str:
    """'-0.00' -> '0.00' (a tiny negative gap rounded to zero is zero)."""
    if text.startswith("-") and text[1:].replace("0", "").replace(".", "") == "":
        return text[1:]
    return text


def fmt_p(v: float) -> str:
    """A p-value: 3 decimals, or 2 significant digits in scientific notation below 1e-3 (0 stays 0)."""
    if v == 0:
        return "0"
    return f"{v:.2e}" if abs(v) < P_SCIENTIFIC_BELOW else f"{v:.3f}"


def fmt_value(v: Any, column: str = "", decimals: int = 2) -> str:
    """One table cell as text: '-' for missing, p-values by fmt_p, small values with 4 significant digits."""
    if v is None:
        return "-"
    if isinstance(v, (bool, np.bool_)):
        return str(bool(v))
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        v = float(v)
        if math.isinf(v) and not is_p_column(column):
            return "inf" if v > 0 else "-inf"  # an unbounded curvature (a polyline kink) is a value, not missing
        if not math.isfinite(v):
            return "-"
        if is_p_column(column):
            return fmt_p(v)
        if abs(v) < 5e-5:  # float noise (a gap of 1e-12 %) is zero, and never "-0"
            v = 0.0
        if v != 0 and abs(v) < 10 ** -decimals:
            return _no_negative_zero(f"{v:.3g}")
        return _no_negative_zero(f"{v:.{decimals}f}")
    return str(v)
