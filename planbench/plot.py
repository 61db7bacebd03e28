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


def draw_map(ax, grid) -> None:
    """Obstacles black on white; cell (x, y) covers [x, x+1] x [y, y+1], y grows downwards."""
    ax.imshow(grid.occupied, cmap="gray_r", vmin=0, vmax=1.6, origin="upper",
              extent=(0, grid.width, grid.height, 0), interpolation="nearest")
    ax.set_xlim(0, grid.width)
    ax.set_ylim(grid.height, 0)
    ax.set_aspect("equal")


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
    ax.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    fig.savefig(file, dpi=110)
    plt.close(fig)
