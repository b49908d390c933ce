"""The match figure: for the first few episodes, the goal image, the map rendered from the localized
goal camera (``matching.localize``; the selected instance outlined), the best render of the selected
instance (its matches drawn, for the feature matchers) and of the runner-up instance."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .inputs import image_stack
from .matchers import FeatureMatcher, Matcher

MAX_EPISODES = 6
MAX_LINES = 80


def _best_render(rows, instance: int, score: str) -> tuple[int, str] | None:
    """(render, its label) of ``instance``: the best re-scored one, else the best first-pass one."""
    scored = [r for r in rows if r.instance == instance and r.rescored]
    if scored:
        best = max(scored, key=lambda r: (r.omega(score), r.first_pass, -r.render))
        return best.render, f"{score} {best.omega(score)}"
    seen = [r for r in rows if r.instance == instance]
    if not seen:
        return None
    best = max(seen, key=lambda r: (r.first_pass, -r.render))
    return best.render, f"first pass {best.first_pass}"


def _localized_view(ax, matcher: FeatureMatcher, result) -> None:
    """The map rendered from the localized goal camera, the selected instance's pixels outlined."""
    e, m, loc = result.episode, result.match, result.match.localization
    k, width = matcher.goal_intrinsics(e.goal_index)
    colour, weight = matcher.localizer.view(loc.pose.w2c, k, width, [m.selection.instance])
    ax.imshow(colour)
    ax.contour(weight[..., 0], levels=[0.5], colors="yellow", linewidths=1.0)
    ax.set_title(f"localized view: {loc.pose.inliers} PnP inliers, NCC {loc.agreement:.2f}\n"
                 f"selected by {m.selected_by}", fontsize=8)


def match_figure(path: Path, inputs, matcher: Matcher, results) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    shown = results[:MAX_EPISODES]
    fig, axes = plt.subplots(max(1, len(shown)), 4, figsize=(13, 3.2 * max(1, len(shown))), squeeze=False)
    for ax in axes.flat:
        ax.axis("off")
    feature = isinstance(matcher, FeatureMatcher)
    score = matcher.params.score if feature else "matches"
    renders = image_stack(inputs.renders, "renders") if feature and inputs.renders else None
    with image_stack(inputs.goal_images, "goals") as goals:
        for row_axes, result in zip(axes, shown):
            e, m = result.episode, result.match
            goal = goals[e.goal_index]
            row_axes[0].imshow(goal)
            row_axes[0].set_title(f"{e.episode_id}: goal ({m.status})", fontsize=8)
            if renders is None or m.selection.instance < 0:
                row_axes[1].set_title(f"selected {m.selection.instance}", fontsize=8)
                continue
            if m.localization is not None:
                _localized_view(row_axes[1], matcher, result)
            ranking = m.ranked()
            others = [i for i in ranking if i != m.selection.instance]
            for ax, instance, label in ((row_axes[2], m.selection.instance, "selected"),
                                        (row_axes[3], others[0] if others else None, "runner-up")):
                best = None if instance is None else _best_render(m.rows, instance, score)
                if best is None:
                    continue
                render, value = best
                image = renders[render]
                ax.imshow(image)
                ax.set_title(f"{label}: instance {instance}, render {render}, {value}", fontsize=8)
                if label == "selected":
                    _draw_matches(ax, matcher, e.goal_index, render, goal.shape, image.shape)
    if renders is not None:
        renders.close()
    fig.tight_layout()
    fig.savefig(path, dpi=80, format="png")
    plt.close(fig)


def _draw_matches(ax, matcher: FeatureMatcher, goal_index: int, render: int, goal_shape, render_shape) -> None:
    """Matched render keypoints on the render (dots), coloured by their goal keypoint's x position."""
    goal = matcher.goals.features(goal_index)
    image = matcher.renders.features(render)
    pairs = matcher.scorer(goal, image)[:MAX_LINES]
    if pairs.shape[0] == 0:
        return
    sx = render_shape[1] / image.image_size[0]
    sy = render_shape[0] / image.image_size[1]
    points = image.keypoints[pairs[:, 1]] * np.array([sx, sy], np.float32)
    colour = goal.keypoints[pairs[:, 0], 0] / max(goal.image_size[0], 1)
    ax.scatter(points[:, 0], points[:, 1], c=colour, s=6, cmap="viridis")
