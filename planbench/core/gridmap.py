"""The grid map: occupancy, the corner-cutting rule, neighbours, segment checks, clearance."""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from functools import cached_property
from typing import Literal

import numpy as np

from planbench.errors import ProblemError
from planbench.core.raycast import as_points, clearance_at, min_clearance_at, polyline_collides, segment_collides

CornerRule = Literal["no-cut", "cut"]
CORNER_RULES: tuple[str, ...] = ("no-cut", "cut")
SQRT2 = math.sqrt(2.0)
# The 8 moves, counter-clockwise from east in screen axes (x right, y down): index = direction code.
MOVES = np.array([(1, 0), (1, 1), (0, 1), (-1, 1), (-1, 0), (-1, -1), (0, -1), (1, -1)], dtype=np.int64)
_CODE = {(int(dx), int(dy)): d for d, (dx, dy) in enumerate(MOVES)}
MOVE_COST = np.array([1.0, SQRT2, 1.0, SQRT2, 1.0, SQRT2, 1.0, SQRT2])


def check_corner_rule(rule: str) -> str:
    """Return the rule when it is known, else say which rules exist."""
    if rule not in CORNER_RULES:
        raise ProblemError(f"unknown corner rule {rule!r}; use one of: {', '.join(CORNER_RULES)}")
    return rule


@dataclass(frozen=True, eq=False)
class GridMap:
    """Occupancy grid; row = y, column = x, cell (x, y) is the unit square [x, x+1) x [y, y+1).

    ``diagonal`` is the corner-cutting rule: ``no-cut`` (default, Moving AI and a safe robot) forbids
    a diagonal move when either orthogonal neighbour is blocked; ``cut`` (paper-style ACO grids)
    allows every diagonal move between two free cells.
    """

    occupied: np.ndarray
    name: str = "map"
    resolution: float = 1.0
    origin: tuple[float, float] = (0.0, 0.0)
    diagonal: CornerRule = "no-cut"
    source: str = ""
    meta: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        occ = np.ascontiguousarray(np.asarray(self.occupied, dtype=np.bool_))
        if occ.ndim != 2 or occ.shape[0] == 0 or occ.shape[1] == 0:
            raise ProblemError(f"map {self.name!r} must be a non-empty 2-D grid, got shape {occ.shape}")
        occ.setflags(write=False)
        object.__setattr__(self, "occupied", occ)
        check_corner_rule(self.diagonal)

    @property
    def height(self) -> int:
        return int(self.occupied.shape[0])

    @property
    def width(self) -> int:
        return int(self.occupied.shape[1])

    @property
    def obstacle_ratio(self) -> float:
        return float(self.occupied.mean())

    @property
    def cut(self) -> bool:
        return self.diagonal == "cut"

    def with_diagonal(self, rule: str) -> "GridMap":
        """The same map under another corner rule."""
        return replace(self, diagonal=check_corner_rule(rule))

    def in_bounds(self, x: int, y: int) -> bool:
        return 0 <= x < self.width and 0 <= y < self.height

    def is_free(self, x: int, y: int) -> bool:
        return self.in_bounds(x, y) and not bool(self.occupied[y, x])

    def move_allowed(self, x: int, y: int, dx: int, dy: int) -> bool:
        """Whether the 8-connected move from (x, y) by (dx, dy) is legal: read from ``move_mask``, so on a disc
        robot's map (``inflated``) it is the disc's move, not merely one between two free cells."""
        if max(abs(dx), abs(dy)) != 1 or not self.is_free(x, y):
            return False
        return bool((int(self.move_mask[y * self.width + x]) >> _CODE[(dx, dy)]) & 1)

    def neighbours(self, x: int, y: int) -> list[tuple[int, int]]:
        """Cells reachable in one legal move (``move_mask``: the disc's moves on an inflated map), in direction-code order."""
        if not self.is_free(x, y):
            return []
        bits = int(self.move_mask[y * self.width + x])
        return [(x + int(dx), y + int(dy)) for d, (dx, dy) in enumerate(MOVES) if bits >> d & 1]

    def segment_free(self, p, q) -> bool:
        """Exact check of the continuous segment p-q (map coordinates, cell centre = x + 0.5)."""
        return not segment_collides(self.occupied, float(p[0]), float(p[1]), float(q[0]), float(q[1]), not self.cut)

    def first_collision(self, points) -> int:
        """Index of the first colliding segment of a polyline, or -1."""
        pts = as_points(points)
        if pts.shape[0] == 1:
            pts = np.vstack([pts, pts])
        return int(polyline_collides(self.occupied, pts, not self.cut))

    @cached_property
    def move_mask(self) -> np.ndarray:
        """uint8 [H*W]: bit d set when move d (see MOVES) is legal from that cell under this rule.

        Computed once per map so the compiled searches test one byte per cell instead of up to
        three occupancy look-ups and four bounds checks per neighbour.
        """
        h, w = self.occupied.shape
        free = np.zeros((h + 2, w + 2), dtype=bool)
        free[1:-1, 1:-1] = ~self.occupied
        here = free[1:-1, 1:-1]
        mask = np.zeros((h, w), dtype=np.uint8)
        for d, (dx, dy) in enumerate(MOVES):
            ok = here & free[1 + dy : h + 1 + dy, 1 + dx : w + 1 + dx]
            if dx and dy and not self.cut:
                ok &= free[1 : h + 1, 1 + dx : w + 1 + dx] & free[1 + dy : h + 1 + dy, 1 : w + 1]
            mask |= ok.astype(np.uint8) << d
        mask = mask.reshape(-1)
        mask.setflags(write=False)
        return mask

    @cached_property
    def _inflations(self) -> dict:
        return {}

    def inflated(self, radius: float) -> "GridMap":
        """This map as a disc robot of ``radius`` sees it (cached per map): a cell is free when its centre keeps
        clearance ``radius``, a move is legal when its whole segment does (exact segment-to-square distances;
        the map edge counts as an obstacle, as in ``clearance``). Grid planners search it and the oracle's
        optimum for the disc is A* on it; ``radius`` 0 is this map itself."""
        r = float(radius)
        if r <= 0:
            return self
        got = self._inflations.get(r)
        if got is None:
            got = self._inflations[r] = _inflate(self, r)
        return got

    def clearance(self, points) -> np.ndarray:
        """Exact distance from each point to the nearest occupied square (or the map edge)."""
        return clearance_at(self.occupied, as_points(points))

    @cached_property
    def centre_distance(self) -> np.ndarray:
        """float [H, W]: distance from each cell centre to the nearest occupied cell centre (inf without any).

        One Euclidean distance transform per map (scipy.ndimage, imported here, not at start-up, so commands that
        referee nothing never load it), so ``min_clearance`` bounds every point in O(1) and measures exactly only the
        few that can hold the minimum. scipy's transform is kept rather than a compiled one of our own: it costs
        ``plan`` about 0.7 s CPU of import, which is not worth a second implementation to keep exact.
        """
        if not self.occupied.any():
            dist = np.full(self.occupied.shape, np.inf)
        else:
            from scipy.ndimage import distance_transform_edt

            dist = np.ascontiguousarray(distance_transform_edt(~self.occupied), dtype=np.float64)
        dist.setflags(write=False)
        return dist

    def min_clearance(self, points) -> float:
        """``clearance(points).min()`` exactly (inf for no points), without measuring points that cannot be the minimum."""
        pts = as_points(points)
        if not np.isfinite(pts).all():
            return float(self.clearance(pts).min()) if len(pts) else math.inf
        return float(min_clearance_at(self.occupied, self.centre_distance, pts))

    def cell_of(self, point) -> tuple[int, int]:
        return int(math.floor(point[0])), int(math.floor(point[1]))

    def require_free(self, cell: tuple[int, int], what: str) -> None:
        """Raise a ProblemError saying why ``cell`` cannot be a start or goal."""
        x, y = cell
        if not self.in_bounds(x, y):
            raise ProblemError(
                f"{what} ({x},{y}) is outside map {self.name!r} (x in 0..{self.width - 1}, y in 0..{self.height - 1})"
            )
        if self.occupied[y, x]:
            raise ProblemError(f"{what} ({x},{y}) is on an obstacle in map {self.name!r}; pick a free cell")


def segment_box_distance(p, q, lo, hi) -> float:
    """Exact distance between the segment p-q and the closed box [lo, hi] (0 when they meet)."""
    (px, py), (qx, qy) = p, q
    t0, t1 = 0.0, 1.0  # Liang-Barsky clip of the segment against the box
    for d, a, low, high in ((qx - px, px, lo[0], hi[0]), (qy - py, py, lo[1], hi[1])):
        if d == 0:
            if not low <= a <= high:
                t0, t1 = 1.0, 0.0
                break
            continue
        ta, tb = (low - a) / d, (high - a) / d
        if ta > tb:
            ta, tb = tb, ta
        t0, t1 = max(t0, ta), min(t1, tb)
    if t0 <= t1:
        return 0.0

    def point_box(x, y):
        return math.hypot(max(lo[0] - x, 0.0, x - hi[0]), max(lo[1] - y, 0.0, y - hi[1]))

    def point_segment(x, y):
        dx, dy = qx - px, qy - py
        n = dx * dx + dy * dy
        t = 0.0 if n == 0 else min(1.0, max(0.0, ((x - px) * dx + (y - py) * dy) / n))
        return math.hypot(x - px - t * dx, y - py - t * dy)

    # Two disjoint convex polygons in the plane: the closest pair has a vertex of one of them.
    return min(point_box(px, py), point_box(qx, qy),
               *(point_segment(x, y) for x in (lo[0], hi[0]) for y in (lo[1], hi[1])))


def _near_squares(p, q, r: float) -> list[tuple[int, int]]:
    """Offsets (ox, oy) of the unit squares closer than ``r`` to the segment p-q (given relative to cell (0, 0))."""
    k = int(math.ceil(r)) + 2
    return [(ox, oy) for oy in range(-k, k + 1) for ox in range(-k, k + 1)
            if segment_box_distance(p, q, (ox, oy), (ox + 1, oy + 1)) < r]


def _inflate(grid: GridMap, r: float) -> GridMap:
    """The disc-robot view of ``grid`` (see ``GridMap.inflated``): one shifted AND per nearby square and move."""
    h, w = grid.occupied.shape
    k = int(math.ceil(r)) + 2
    free = np.zeros((h + 2 * k, w + 2 * k), dtype=bool)  # the padding is the map edge: an obstacle
    free[k:-k, k:-k] = ~grid.occupied

    def all_free(offsets) -> np.ndarray:
        ok = np.ones((h, w), dtype=bool)
        for ox, oy in offsets:
            ok &= free[k + oy : k + oy + h, k + ox : k + ox + w]
        return ok

    centre_ok = all_free(_near_squares((0.5, 0.5), (0.5, 0.5), r))
    base = grid.move_mask.reshape(h, w)
    mask = np.zeros((h, w), dtype=np.uint8)
    for d, (dx, dy) in enumerate(MOVES):
        ok = ((base >> d) & 1).astype(bool) & all_free(_near_squares((0.5, 0.5), (0.5 + dx, 0.5 + dy), r))
        mask |= ok.astype(np.uint8) << d
    mask = mask.reshape(-1)
    mask.setflags(write=False)
    out = GridMap(grid.occupied | ~centre_ok, name=grid.name, resolution=grid.resolution, origin=grid.origin,
                  diagonal=grid.diagonal, source=grid.source, meta={**grid.meta, "robot_radius": r})
    out.__dict__["move_mask"] = mask  # the disc's moves, not the ones the inflated cells alone would allow
    return out
