"""Values as a person reads them in a message: numpy scalars print as numbers, never as ``np.float64(29.0)``."""
from __future__ import annotations

import math
from typing import Any


def plain(value: Any) -> str:
    """``value`` for a one-line message: numbers short (29, 29.5), sequences as (a, b), anything else as str()."""
    if hasattr(value, "item") and type(value).__module__ == "numpy" and getattr(value, "ndim", 1) == 0:
        value = value.item()
    if isinstance(value, bool):
        return str(value)
    if isinstance(value, float):
        if math.isfinite(value) and value == int(value) and abs(value) < 1e15:
            return str(int(value))
        return f"{value:.6g}"
    if isinstance(value, (tuple, list)) or type(value).__module__ == "numpy" and hasattr(value, "tolist"):
        items = list(value)
        return "(" + ", ".join(plain(v) for v in items) + ")"
    return str(value)


SHOWN_MOST = 80  # characters of a value a message echoes


def shown(value: Any, most: int = SHOWN_MOST) -> str:
    """``repr(value)`` for a one-line message, cut to about ``most`` characters with the full length said, so a
    10,000-character label is named, not printed back."""
    text = repr(value)
    if len(text) <= most:
        return text
    size = f"{len(value)} characters" if isinstance(value, str) else f"{len(text)} characters as text"
    return f"{text[:most]}... ({size})"


def clipped(text: str, most: int = 300) -> str:
    """``text`` on one line for a terminal summary, cut to ``most`` characters with its full length said (the
    store keeps the whole reason)."""
    one = " ".join(str(text).split())
    return one if len(one) <= most else f"{one[:most]}... ({len(one)} characters in all)"
