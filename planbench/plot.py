"""Drawing maps and paths with matplotlib (headless), for the CLI and the reports."""
from __future__ import annotations

from pathlib import Path as FsPath
from typing import Sequence

import numpy as np


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def draw_map(ax, grid, cells: bool = True) -> None:
    """Obstacles grey on white; cell (x, y) covers [x, x+1] x [y, y+1], y grows downwards.

    Axes are in cells, with faint cell lines on maps small enough to count cells, so a reader can
    locate a waypoint (x = column, y = row, as the CLI takes them); ``cells=False`` leaves them out (small multiples).
    """
    from matplotlib.ticker import MaxNLocator, MultipleLocator

    ax.imshow(grid.occupied, cmap="gray_r", vmin=0, vmax=1.6, origin="upper",
              extent=(0, grid.width, grid.height, 0), interpolation="nearest")
    ax.set_xlim(0, grid.width)
    ax.set_ylim(grid.height, 0)
    ax.set_aspect("equal")
    ax.set_xlabel("x (cells)")
    ax.set_ylabel("y (cells)")
    side = max(grid.width, grid.height)
    for axis in (ax.xaxis, ax.yaxis):
        axis.set_major_locator(MultipleLocator(5 if side <= 60 else 10) if side <= 150 else MaxNLocator(nbins=10, integer=True))
    if cells and max(grid.width, grid.height) <= 80:
        # One collection of cell lines, not a minor tick per cell: 160 ticks (each with its lines and labels)
        # made a 64x64 map take 0.6 s to draw; this draws the same lines at the grid's place, under the paths.
        from matplotlib.collections import LineCollection

        w, h = grid.width, grid.height
        lines = [((x, 0), (x, h)) for x in range(w + 1)] + [((0, y), (w, y)) for y in range(h + 1)]
        ax.add_collection(LineCollection(lines, colors="0.5", alpha=0.18, linewidths=0.4, zorder=1.5), autolim=False)


def offset_polyline(points: np.ndarray, d: float) -> np.ndarray:
    """The polyline shifted sideways by ``d`` (mitred joins, capped at 2d), so coinciding paths draw side by side."""
    pts = np.asarray(points, dtype=float)
    if d == 0 or len(pts) < 2:
        return pts
    seg = np.diff(pts, axis=0)
    length = np.linalg.norm(seg, axis=1)
    keep = length > 1e-12
    if not keep.any():
        return pts
    normal = np.zeros_like(seg)
    normal[keep] = np.stack([-seg[keep, 1], seg[keep, 0]], axis=1) / length[keep, None]
    # A repeated waypoint has no direction: borrow its neighbour's normal.
    for i in range(1, len(normal)):
        if not keep[i]:
            normal[i] = normal[i - 1]
    for i in range(len(normal) - 2, -1, -1):
        if not keep[i] and keep[i + 1:].any():
            normal[i] = normal[i + 1]
    vn = np.vstack([normal[:1], normal[:-1] + normal[1:], normal[-1:]])
    norm = np.linalg.norm(vn, axis=1)
    vn = np.where(norm[:, None] > 1e-9, vn / np.maximum(norm, 1e-9)[:, None], np.vstack([normal[:1], normal])[: len(vn)])
    cos_half = np.abs((vn[1:-1] * normal[1:]).sum(axis=1)) if len(pts) > 2 else np.zeros(0)
    scale = np.ones(len(pts))
    scale[1:-1] = 1 / np.maximum(cos_half, 0.5)
    return pts + d * scale[:, None] * vn


def draw_paths(ax, paths: Sequence[tuple[str, np.ndarray]], problem=None) -> None:
    """Polylines in map coordinates (cell centre = x + 0.5) with labels; start and goal marked."""
    for label, pts in paths:
        pts = np.asarray(pts, dtype=float)
        ax.plot(pts[:, 0], pts[:, 1], lw=1.6, label=label)
    if problem is not None:
        ax.plot(*problem.start_point, "o", color="tab:green", ms=7, label="start")
        ax.plot(*problem.goal_point, "*", color="tab:red", ms=10, label="goal")


def save_path_plot(file: str | FsPath, problem, paths: Sequence[tuple[str, np.ndarray]], title: str = "") -> None:
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6, 6))
    draw_map(ax, problem.map)
    draw_paths(ax, paths, problem)
    ax.set_title(title or problem.label)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.1), ncol=2, fontsize=8, frameon=False)  # below the map
    fig.savefig(file, dpi=110, bbox_inches="tight")
    plt.close(fig)
