"""Pictures of a synthetic scene: a top-down map and a contact sheet of goal images."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from ..atomic import atomic_path
from ..datasets.iin import GOAL_CATEGORIES, SceneEpisodes
from .navgrid import NavGrid

CATEGORY_COLOURS = {
    "chair": "#e41a1c", "sofa": "#377eb8", "plant": "#4daf4a", "bed": "#984ea3", "toilet": "#ff7f00", "tv_monitor": "#a65628",
}


def _save(fig, path: Path) -> None:
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, bbox_inches="tight")


def topdown_map(path: Path, metadata: dict, grid: NavGrid, content: SceneEpisodes | None) -> None:
    """Rooms, navigable floor, objects by category and episode starts, as a PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Rectangle

    rows, cols = grid.shape
    extent = (grid.origin_x - grid.cell / 2, grid.origin_x + (cols - 0.5) * grid.cell,
              grid.origin_z + (rows - 0.5) * grid.cell, grid.origin_z - grid.cell / 2)
    image = np.ones((rows, cols, 3))
    image[grid.navigable] = (0.86, 0.92, 0.86)
    if grid.obstacles is not None:
        image[grid.obstacles] = (0.45, 0.45, 0.45)
    fig, ax = plt.subplots(figsize=(8, 8 * rows / max(cols, 1) + 0.6))
    ax.imshow(image, extent=extent, interpolation="nearest")
    for room in metadata["rooms"]:
        ax.add_patch(Rectangle((room["x0"], room["z0"]), room["x1"] - room["x0"], room["z1"] - room["z0"], fill=False, lw=1.5, ec="black"))
        ax.text((room["x0"] + room["x1"]) / 2, room["z0"] + 0.3, room["kind"], ha="center", va="top", fontsize=8, style="italic")
    for obj in metadata["objects"]:
        if obj["category"] not in GOAL_CATEGORIES:
            continue
        lo, hi = obj["aabb_min"], obj["aabb_max"]
        colour = CATEGORY_COLOURS[obj["category"]]
        ax.add_patch(Rectangle((lo[0], lo[2]), hi[0] - lo[0], hi[2] - lo[2], fc=colour, alpha=0.55, ec=colour))
        ax.text((lo[0] + hi[0]) / 2, (lo[2] + hi[2]) / 2, str(obj["object_id"]), ha="center", va="center", fontsize=6)
    if content is not None and content.episodes:
        starts = np.array([e.start_position for e in content.episodes])
        ax.scatter(starts[:, 0], starts[:, 2], marker="^", s=22, c="black", label="episode starts", zorder=5)
        for e in content.episodes:
            g = e.goal.position
            ax.plot([e.start_position[0], g[0]], [e.start_position[2], g[2]], lw=0.4, c="black", alpha=0.35)
    handles = [Rectangle((0, 0), 1, 1, fc=c, alpha=0.55) for c in CATEGORY_COLOURS.values()]
    ax.legend(handles + ([ax.collections[-1]] if content is not None and content.episodes else []),
              list(CATEGORY_COLOURS) + (["episode starts"] if content is not None and content.episodes else []),
              loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("z (m)")
    ax.set_title(f"{metadata['scene_id']}: {grid.navigable_area:.1f} m$^2$ navigable")
    ax.set_aspect("equal")
    _save(fig, path)
    plt.close(fig)


def contact_sheet(path: Path, tiles: list[tuple[np.ndarray, str]], columns: int = 6, tile: int = 192) -> None:
    """Goal images with captions in a grid, as a PNG."""
    if not tiles:
        canvas = np.full((tile, tile * 2, 3), 255, np.uint8)
        cv2.putText(canvas, "no goal images", (10, tile // 2), cv2.FONT_HERSHEY_SIMPLEX, 0.7, (0, 0, 0), 1, cv2.LINE_AA)
    else:
        rows = (len(tiles) + columns - 1) // columns
        canvas = np.full((rows * (tile + 22), min(columns, len(tiles)) * tile, 3), 255, np.uint8)
        for k, (image, caption) in enumerate(tiles):
            r, c = divmod(k, columns)
            y, x = r * (tile + 22), c * tile
            canvas[y : y + tile, x : x + tile] = cv2.resize(image, (tile, tile), interpolation=cv2.INTER_AREA)
            cv2.putText(canvas, caption[:30], (x + 3, y + tile + 15), cv2.FONT_HERSHEY_SIMPLEX, 0.42, (0, 0, 0), 1, cv2.LINE_AA)
    with atomic_path(path) as tmp:
        cv2.imwrite(str(tmp), cv2.cvtColor(canvas, cv2.COLOR_RGB2BGR))
