"""ROS map_server maps: a YAML file (image, resolution, origin, negate, thresholds) beside a PGM/PNG.

Occupancy follows map_server: p = (1 - grey) (or grey when negate is 1); p > occupied_thresh is
occupied, p < free_thresh is free. In between is unknown (``mode: trinary``, the default) or a
partial cost (``mode: scale``); a planbench grid is binary, so both block, because a planner must not
drive through what the robot never saw or only half trusts: the two modes give the same grid.
``mode: raw`` (pixel values as occupancy) is refused.
"""
from __future__ import annotations

import math
from pathlib import Path as FsPath

from planbench.core.gridmap import GridMap
from planbench.errors import MapFormatError
from planbench.formats import MapFormat
from planbench_formats.image import load_gray

REQUIRED = ("image", "resolution", "origin")
MODES = ("trinary", "scale")


class RosMapFormat(MapFormat):
    """ROS map_server YAML + image; resolution and origin are kept on the map."""

    name = "ros"
    suffixes = (".yaml", ".yml")

    def read(self, path: FsPath) -> GridMap:
        import yaml

        try:
            doc = yaml.safe_load(path.read_text(encoding="utf-8"))
        except (yaml.YAMLError, UnicodeDecodeError) as exc:
            raise MapFormatError(f"{path}: not valid YAML ({str(exc).splitlines()[0]})") from None
        if not isinstance(doc, dict):
            raise MapFormatError(f"{path}: a ROS map YAML is a mapping with keys {', '.join(REQUIRED)}")
        missing = [k for k in REQUIRED if k not in doc]
        if missing:
            raise MapFormatError(f"{path}: missing key {missing[0]!r}; a ROS map needs {', '.join(REQUIRED)}")
        if not isinstance(doc["origin"], list) or not 2 <= len(doc["origin"]) <= 3:
            raise MapFormatError(f"{path}: origin must be a list [x, y, yaw] of numbers, got {doc['origin']!r}")
        mode = doc.get("mode", "trinary")
        if mode not in MODES:
            raise MapFormatError(f"{path}: mode {mode!r} is not supported; use one of {', '.join(MODES)} "
                                 "(raw occupancy values cannot be thresholded into a grid)")
        try:
            resolution = float(doc["resolution"])
            origin = [float(v) for v in doc["origin"]]
            occ_t = float(doc.get("occupied_thresh", 0.65))
            free_t = float(doc.get("free_thresh", 0.196))
            if any(isinstance(v, bool) or isinstance(v, str) for v in
                   (doc["resolution"], *doc["origin"], doc.get("occupied_thresh", 0), doc.get("free_thresh", 0))):
                raise TypeError
        except (TypeError, ValueError, OverflowError):
            raise MapFormatError(f"{path}: resolution and thresholds must be numbers and origin a list of numbers [x, y, yaw]") from None
        negate = doc.get("negate", 0)
        if negate not in (0, 1) or isinstance(negate, float) and not negate.is_integer():
            raise MapFormatError(f"{path}: negate must be 0 or 1")
        negate = int(negate)
        if not (math.isfinite(resolution) and resolution > 0):
            raise MapFormatError(f"{path}: resolution must be a finite number > 0 (metres per cell)")
        if len(origin) < 2 or not all(math.isfinite(v) for v in origin):
            raise MapFormatError(f"{path}: origin must be finite numbers [x, y, yaw]")
        if not 0 <= free_t <= occ_t <= 1:
            raise MapFormatError(f"{path}: need 0 <= free_thresh <= occupied_thresh <= 1")
        image = path.parent / str(doc["image"])
        if not image.is_file():
            raise MapFormatError(f"{path}: image {doc['image']!r} not found at {image}")
        gray = load_gray(image)
        p = gray if negate else 1.0 - gray
        occupied = ~(p < free_t)  # occupied and unknown both block
        return GridMap(
            occupied,
            name=path.stem,
            resolution=resolution,
            origin=(origin[0], origin[1]),
            source=str(path),
            meta={"occupied_thresh": occ_t, "free_thresh": free_t, "negate": negate, "mode": mode},
        )
