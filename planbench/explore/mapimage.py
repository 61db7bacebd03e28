"""A stored map as one small PNG (1 bit per cell), so a problem view sends an image the browser caches, not a
z-matrix of every cell (a 512x512 heat map was 1.8 MB of JSON per view)."""
from __future__ import annotations

import base64
import hashlib
import io

import numpy as np

FREE_RGB, WALL_RGB = (255, 255, 255), (59, 59, 59)  # planbench.explore.figures' FREE and WALL


def map_png(occupied: np.ndarray) -> bytes:
    """The map, one pixel per cell (row 0 on top), free cells white and obstacles dark grey, as a 1-bit PNG."""
    from PIL import Image

    img = Image.fromarray(np.ascontiguousarray(occupied, dtype=np.uint8), mode="P")
    img.putpalette([*FREE_RGB, *WALL_RGB])
    buf = io.BytesIO()
    img.save(buf, "PNG", optimize=True, bits=1)
    return buf.getvalue()


def data_uri(png: bytes) -> str:
    """A PNG inline (for a figure shown on its own, with no server or folder to hold the image)."""
    return "data:image/png;base64," + base64.b64encode(png).decode("ascii")


def map_id(campaign: str, grid: str) -> str:
    """A file-name-safe, stable name of one stored map (its campaign and name may hold any text)."""
    return hashlib.sha256(f"{campaign}\x00{grid}".encode()).hexdigest()[:16]
