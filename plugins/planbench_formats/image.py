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
            if im.mode.startswith("I") or im.mode == "F":
                arr = np.asarray(im, dtype=np.float64)
                return arr / _full_scale(path, im)
            return np.asarray(im.convert("L"), dtype=np.float64) / 255.0
    except (UnidentifiedImageError, OSError, ValueError, Image.DecompressionBombError) as exc:
        raise MapFormatError(f"{path}: not a readable image ({exc})") from None


def _full_scale(path: FsPath, im) -> float:
    """White of a wide-pixel image, from the file's declared depth (never from its pixels: an all-dark 16-bit image is
    dark): 65535 for 16-bit PNG and PGM (whatever its maxval), 2**depth - 1 for other wide PNGs, 1 for float images."""
    if im.mode == "F":
        return 1.0
    if im.mode.startswith("I;16"):
        return 65535.0
    if im.format == "PNG":
        with open(path, "rb") as fh:
            head = fh.read(26)
        return float(2 ** head[24] - 1) if len(head) == 26 and head[12:16] == b"IHDR" else 65535.0
    if im.format == "PPM":  # Pillow scales a PGM's maxval (256..65535) to 16 bits itself
        return 65535.0
    raise MapFormatError(f"{path}: {im.mode}-mode {im.format or ''} images are not supported; save it as 8- or 16-bit grey")


class ImageFormat(MapFormat):
    """Grey-level image, one pixel per cell; grey < 0.5 (dark) is an obstacle, as on a printed map."""

    name = "image"
    suffixes = (".png", ".pgm", ".bmp")

    def __init__(self, threshold: float = DEFAULT_THRESHOLD) -> None:
        self.threshold = threshold

    def read(self, path: FsPath) -> GridMap:
        gray = load_gray(path)
        return GridMap(gray < self.threshold, name=path.stem, source=str(path))
