"""Image maps (PNG, PGM, BMP): a pixel darker than the threshold is an obstacle."""
from __future__ import annotations

from pathlib import Path as FsPath

import numpy as np

from planbench.core.gridmap import GridMap
from planbench.errors import MapFormatError
from planbench.formats import MapFormat

DEFAULT_THRESHOLD = 0.5
MAX_PIXELS = 64_000_000  # 8000 x 8000 cells: far beyond any grid benchmark, far below a decompression bomb


def load_gray(path: FsPath) -> np.ndarray:
    """The image as grey levels in [0, 1] (row 0 = top), or a MapFormatError naming the file."""
    from PIL import Image, UnidentifiedImageError

    try:
        with Image.open(path) as im:  # reads only the header: the size is checked before any pixel is decoded
            w, h = im.size
            if w * h > MAX_PIXELS:
                raise MapFormatError(f"{path}: the image is {w}x{h} pixels, more than the {MAX_PIXELS:,} a map may have")
            im.load()
            if im.mode in ("I", "I;16", "I;16B", "F"):
                arr = np.asarray(im, dtype=np.float64)
                top = 65535.0 if arr.max() > 255 else 255.0
                return arr / top
            return np.asarray(im.convert("L"), dtype=np.float64) / 255.0
    except (UnidentifiedImageError, OSError, ValueError, Image.DecompressionBombError) as exc:
        raise MapFormatError(f"{path}: not a readable image ({exc})") from None


class ImageFormat(MapFormat):
    """Grey-level image, one pixel per cell; grey < 0.5 (dark) is an obstacle, as on a printed map."""

    name = "image"
    suffixes = (".png", ".pgm", ".bmp")

    def __init__(self, threshold: float = DEFAULT_THRESHOLD) -> None:
        self.threshold = threshold

    def read(self, path: FsPath) -> GridMap:
        gray = load_gray(path)
        return GridMap(gray < self.threshold, name=path.stem, source=str(path))
