"""Pure pieces of the match table: candidate instances of an episode, re-scoring choice, i_max.

The paper's selection: i_max = argmax_i max_{s in S_i} Omega(s), where S_i are the renders of
candidate instance i and Omega(s) the matched keypoints of the goal image and render s. Here only
re-scored renders have an Omega (the full matcher's matches, or their RANSAC inliers); ties go to
the higher first-pass score of the instance's best render, then to the lower instance id.
"""

from __future__ import annotations

from dataclasses import dataclass

from .inputs import GoalPrediction

NO_INSTANCE = -1


@dataclass
class RenderRow:
    """One row of the match table: the goal image of an episode against one render."""

    render: int  # row in renders.h5
    instance: int
    first_pass: int  # first-pass matches (mutual nearest neighbours + ratio test)
    matches: int = -1  # the full matcher's matches; -1 = not re-scored
    inliers: int = -1  # RANSAC fundamental-matrix inliers of those; -1 = not computed
    rescored: bool = False
    object_inliers: int = -1  # those inliers whose render keypoint lies on the instance (its object mask); -1 = not computed
    first_pass_inliers: int = -1  # their RANSAC F inliers (first_pass.geometric_top); -1 = not computed

    def omega(self, score: str) -> int:
        if score == "object_inliers":
            return self.object_inliers
        return self.inliers if score == "inliers" else self.matches


@dataclass(frozen=True)
class Selection:
    instance: int  # i_max, NO_INSTANCE if none
    best: int  # Omega of i_max's best render (-1 if none)
    second: int  # best Omega among the other instances (-1 if none)


def candidate_instances(prediction: GoalPrediction | None, instance_categories: dict[int, str],
                        fallback: str, top_categories: int = 1) -> tuple[str, list[int], bool]:
    """(category matched against, candidate instance ids ascending, whether the fallback was used).

    No prediction (classifier off): every instance, category "". Otherwise the instances of the
    predicted category and, with ``top_categories`` k > 1, of the next k - 1 most probable ones
    (``p_<category>``; the category string then joins them with "+"). None of them with instances:
    ``fallback`` "none" gives no candidates, "next_category" the most probable category that has
    instances, "all" every instance."""
    every = sorted(instance_categories)
    if prediction is None:
        return "", every, False
    wanted = [prediction.category]
    if top_categories > 1:
        ranked = sorted(prediction.probabilities.items(), key=lambda t: (-t[1], t[0]))
        wanted += [c for c, _ in ranked if c != prediction.category][: top_categories - 1]
    chosen = [i for i in every if instance_categories[i] in wanted]
    if chosen and len(wanted) > 1:
        return "+".join(wanted), chosen, False
    if chosen or fallback == "none":
        return prediction.category, chosen, False
    if fallback == "all":
        return prediction.category, every, True
    if fallback != "next_category":
        raise ValueError(f"unknown candidate fallback {fallback!r}")
    present = set(instance_categories.values())
    ranked = sorted(((p, c) for c, p in prediction.probabilities.items() if c in present), key=lambda t: (-t[0], t[1]))
    if not ranked:
        return prediction.category, [], True
    category = ranked[0][1]
    return category, [i for i in every if instance_categories[i] == category], True


def first_pass_order(rows: list[RenderRow]) -> list[int]:
    """Positions in ``rows``, best first pass first: rows with first-pass inliers by those, before
    every row without; then by first-pass matches; ties: lower render index."""
    return sorted(range(len(rows)), key=lambda k: (-rows[k].first_pass_inliers, -rows[k].first_pass, rows[k].render))


def rescore_choice(rows: list[RenderRow], top_k: int, max_per_instance: int) -> list[int]:
    """Positions in ``rows`` to re-score in :func:`first_pass_order`, at most
    ``max_per_instance`` per instance (0 = no limit), ``top_k`` in all (0 = every row)."""
    order = first_pass_order(rows)
    chosen: list[int] = []
    per_instance: dict[int, int] = {}
    for k in order:
        instance = rows[k].instance
        if max_per_instance and per_instance.get(instance, 0) >= max_per_instance:
            continue
        chosen.append(k)
        per_instance[instance] = per_instance.get(instance, 0) + 1
        if top_k and len(chosen) >= top_k:
            break
    return chosen


def select_instance(rows: list[RenderRow], score: str) -> Selection:
    """i_max over the re-scored rows (see the module docstring)."""
    best: dict[int, tuple[int, int]] = {}  # instance -> (max Omega, max first pass)
    for row in rows:
        if not row.rescored:
            continue
        omega = row.omega(score)
        current = best.get(row.instance, (-1, -1))
        best[row.instance] = (max(current[0], omega), max(current[1], row.first_pass))
    if not best:
        return Selection(NO_INSTANCE, -1, -1)
    winner = min(best, key=lambda i: (-best[i][0], -best[i][1], i))
    others = [v[0] for i, v in best.items() if i != winner]
    return Selection(winner, best[winner][0], max(others) if others else -1)


def rank_instances(rows: list[RenderRow], score: str, selected: int) -> list[int]:
    """Candidate instances best first, for a verifying agent's fallbacks: ``selected`` (i_max) first,
    then the other re-scored instances by Omega, then the rest by their best first-pass score (ties:
    the lower id). Empty when nothing was selected."""
    if selected == NO_INSTANCE:
        return []
    best: dict[int, tuple[int, int]] = {}  # instance -> (max Omega of re-scored renders or -1, max first pass)
    for row in rows:
        omega = row.omega(score) if row.rescored else -1
        current = best.get(row.instance, (-1, -1))
        best[row.instance] = (max(current[0], omega), max(current[1], row.first_pass))
    others = sorted((i for i in best if i != selected), key=lambda i: (-best[i][0], -best[i][1], i))
    return [selected, *others]


def weigh_by_prior(visibility: dict[int, float], prior: dict[int, float], power: float) -> dict[int, float]:
    """Visibility x p(category)^``power`` per instance (``prior``: the classifier's probability of
    each candidate's category); ``power`` 0 or no prior leaves ``visibility`` as it is."""
    if power <= 0 or not prior:
        return dict(visibility)
    return {i: v * prior[i] ** power for i, v in visibility.items()}


def rank_by_visibility(visibility: dict[int, float], min_visible: float) -> list[int]:
    """Instances whose visibility in the localized goal view is at least ``min_visible``, most
    visible first (ties: the lower id); empty when none is (the selection then falls back to Omega)."""
    seen = [i for i, v in visibility.items() if v >= min_visible]
    return sorted(seen, key=lambda i: (-visibility[i], i))
