"""Picture of an exploration run: the agent's exploration and obstacle maps with its trajectory."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..atomic import atomic_path
from .occupancy import ExplorationMaps


def exploration_map(path: Path, maps: ExplorationMaps, trajectory: np.ndarray, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows, cols = np.nonzero(maps.explored | maps.obstacles)
    r0, r1 = rows.min() - 10, rows.max() + 10
    c0, c1 = cols.min() - 10, cols.max() + 10
    window = (slice(max(r0, 0), r1), slice(max(c0, 0), c1))
    image = np.ones(maps.explored[window].shape + (3,))
    image[maps.explored[window]] = (0.80, 0.90, 1.0)
    image[maps.obstacles[window]] = (0.15, 0.15, 0.15)
    x0, z0 = maps.frame.cell_to_world(window[0].start, window[1].start)
    x1, z1 = maps.frame.cell_to_world(window[0].stop, window[1].stop)
    fig, ax = plt.subplots(figsize=(8, 8 * image.shape[0] / max(image.shape[1], 1) + 0.5))
    ax.imshow(image, extent=(x0, x1, z1, z0), interpolation="nearest")
    if len(trajectory):
        ax.plot(trajectory[:, 0], trajectory[:, 2], lw=1.0, c="tab:red", label="trajectory")
        ax.scatter([trajectory[0, 0]], [trajectory[0, 2]], c="tab:green", s=40, zorder=5, label="start")
        ax.scatter([trajectory[-1, 0]], [trajectory[-1, 2]], c="black", marker="x", s=40, zorder=5, label="end")
    ax.set_title(title)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("z (m)")
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)
    ax.set_aspect("equal")
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, bbox_inches="tight")
    plt.close(fig)
