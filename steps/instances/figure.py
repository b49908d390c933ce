"""Top-down figure of the instances: Gaussians (x right, z down) coloured by instance, boxes, ids."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..atomic import atomic_path
from .cluster import Instance

MAX_BACKGROUND_POINTS = 60_000


def write_topdown(path: Path | str, means: np.ndarray, labels: np.ndarray, instances: Sequence[Instance],
                  title: str, matched: dict[int, bool] | None = None) -> None:
    """PNG: all Gaussians grey, goal-labelled ones outside instances black, members by instance colour.

    ``matched`` (evaluation only, optional) marks each instance's box solid (correct) or dashed.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    means = np.asarray(means, np.float64)
    labels = np.asarray(labels)
    rng = np.random.default_rng(0)
    background = np.flatnonzero(labels == 0)
    if background.shape[0] > MAX_BACKGROUND_POINTS:
        background = np.sort(rng.choice(background, MAX_BACKGROUND_POINTS, replace=False))
    in_instance = np.zeros(means.shape[0], bool)
    for inst in instances:
        in_instance[inst.members] = True
    stray = np.flatnonzero((labels > 0) & ~in_instance)
    fig, ax = plt.subplots(figsize=(9, 9), dpi=110)
    ax.scatter(means[background, 0], means[background, 2], s=0.2, c="0.8", linewidths=0, rasterized=True)
    ax.scatter(means[stray, 0], means[stray, 2], s=0.6, c="black", linewidths=0, rasterized=True,
               label="goal label, no instance")
    cmap = plt.get_cmap("tab20")
    for inst in instances:
        colour = cmap(inst.id % 20)
        pts = means[inst.members]
        ax.scatter(pts[:, 0], pts[:, 2], s=1.0, color=colour, linewidths=0, rasterized=True)
        x0, _, z0 = inst.box_min
        x1, _, z1 = inst.box_max
        style = "-" if matched is None or matched.get(inst.id, False) else "--"
        ax.add_patch(plt.Rectangle((x0, z0), x1 - x0, z1 - z0, fill=False, edgecolor=colour, linewidth=1.2,
                                   linestyle=style))
        ax.text(x0, z0, f"{inst.id} {inst.category}", fontsize=7, color=colour, va="bottom",
                bbox={"facecolor": "white", "alpha": 0.7, "linewidth": 0, "pad": 0.5})
    ax.set_aspect("equal")
    ax.invert_yaxis()  # z grows downwards, like the navigation grid's rows
    ax.set_xlabel("x (m)")
    ax.set_ylabel("z (m)")
    ax.set_title(title, fontsize=9)
    if stray.shape[0]:
        ax.legend(loc="upper right", fontsize=7, markerscale=8)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png")
    plt.close(fig)
