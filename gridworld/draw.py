"""Pictures of grid-worlds (the seed's Fig. 5): colours, object and obstacle marks, paths.

matplotlib is imported inside the functions, with the non-interactive Agg backend.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from automata.atomic import atomic_writer
from gridworld.grid import Category, Colour, TemporalGridWorld

if TYPE_CHECKING:
    from matplotlib.figure import Figure

RGB: dict[Colour, tuple[float, float, float]] = {
    Colour.RED: (0.85, 0.15, 0.15),
    Colour.YELLOW: (0.98, 0.85, 0.2),
    Colour.WHITE: (0.97, 0.97, 0.97),
    Colour.PURPLE: (0.55, 0.35, 0.75),
    Colour.BLACK: (0.05, 0.05, 0.05),
}


def save_figure(fig: Figure, path: Path) -> None:
    """Save a matplotlib figure atomically, in the format of the path's suffix."""
    with atomic_writer(path) as handle:
        fig.savefig(
            handle,
            format=path.suffix.lstrip(".") or "png",
            dpi=110,
            bbox_inches="tight",
        )


def draw_grid(
    grid: TemporalGridWorld,
    path: Path | str,
    *,
    title: str | None = None,
    trajectories: Sequence[Sequence[int] | np.ndarray] = (),
) -> Path:
    """Draw a grid-world as a PNG.

    Cells are filled with their colour; O1/O2/O3 are written on their cells in a
    framed label, obstacles are crossed out in orange, and each trajectory (a
    sequence of MDP state indices, row-major) is drawn as a line from a circle
    (start) to a square (end), slightly offset so overlapping paths stay visible.

    Args:
        grid: the grid-world.
        path: the PNG file to write (atomically; parent folders are created).
        title: optional title.
        trajectories: state sequences to draw over the grid.

    Returns:
        The path written.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(path)
    height, width = grid.shape
    image = np.array([[RGB[Colour(int(v))] for v in row] for row in grid.colours])
    fig, ax = plt.subplots(figsize=(0.45 * width + 1, 0.45 * height + 1))
    try:
        ax.imshow(image, interpolation="nearest")
        ax.set_xticks(range(width))
        ax.set_yticks(range(height))
        ax.set_xticks(np.arange(-0.5, width), minor=True)
        ax.set_yticks(np.arange(-0.5, height), minor=True)
        ax.grid(which="minor", color=(0.6, 0.6, 0.6), linewidth=0.5)
        ax.tick_params(which="minor", length=0)
        ax.tick_params(labelsize=7)
        for category in (Category.O1, Category.O2, Category.O3):
            for r, c in grid.cells(category):
                ax.text(
                    c,
                    r,
                    category.name,
                    ha="center",
                    va="center",
                    fontsize=8,
                    fontweight="bold",
                    color="black",
                    bbox={"boxstyle": "round,pad=0.15", "fc": "white", "ec": "black"},
                )
        for r, c in grid.cells(Category.OB):
            ax.plot([c - 0.35, c + 0.35], [r - 0.35, r + 0.35], color="orange", lw=2)
            ax.plot([c - 0.35, c + 0.35], [r + 0.35, r - 0.35], color="orange", lw=2)
        cmap = plt.get_cmap("tab10")
        for i, states in enumerate(trajectories):
            cells = np.array([grid.cell(int(s)) for s in states], dtype=float)
            if cells.size == 0:
                continue
            offset = 0.25 * ((i % 5) / 4 - 0.5) if len(trajectories) > 1 else 0.0
            colour = cmap(i % 10)
            ax.plot(
                cells[:, 1] + offset, cells[:, 0] + offset, "-", color=colour, lw=1.8, alpha=0.9
            )
            ax.plot(cells[0, 1] + offset, cells[0, 0] + offset, "o", color=colour, ms=6)
            ax.plot(cells[-1, 1] + offset, cells[-1, 0] + offset, "s", color=colour, ms=6)
        if title:
            ax.set_title(title, fontsize=9)
        save_figure(fig, path)
    finally:
        plt.close(fig)
    return path
