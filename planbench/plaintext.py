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
