"""Object instances from the Semantic Gaussians: DBSCAN per goal label over the 3D centres.

For each goal class (label 1..C-1 of the checkpoint), the Gaussians carrying that label whose
opacity is at least ``opacity_floor`` and whose class probability is at least ``min_class_score``
are clustered by their centres with scikit-learn's DBSCAN (``eps`` metres, ``min_samples``).
With ``voxel_size > 0`` the centres are first pooled into cubic voxels (one point per occupied voxel
at the mean of its centres, weighted by its count), so the cost does not grow with the map's
density while ``min_samples`` keeps counting Gaussians. Noise points are dropped.

With ``merge_gap > 0`` the DBSCAN clusters are fragments to be joined: a small ``eps`` keeps the
copies of a dining set (chairs a hand's width apart) apart but cuts single objects into parts (a
seat, a back, the legs), so same-label clusters whose nearest members are within ``merge_gap``
are merged, nearest pair first (single linkage), as long as the union's largest horizontal box
side stays within the category's ``max_extent`` (the size of one object: two chairs side by side
exceed it, a chair's seat and back do not). Copies that touch can still share one fine cluster;
with ``split_min_eps > 0`` a cluster wider than ``max_extent`` is first re-clustered by DBSCAN at
``split_factor`` x its eps, then smaller, down to ``split_min_eps``, until it falls apart into two
or more parts (points left as noise join their nearest part), recursively for parts still too wide
(:func:`split_oversize`); the merge then rejoins the parts that fit one object. Then clusters with
fewer than ``min_gaussians`` Gaussians or whose largest box side is below ``min_extent`` are dropped.

Instances are numbered 0.. in the checkpoint's class order, then by their smallest member index:
the same map gives the same instances.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import math

import numpy as np
from scipy.spatial import cKDTree
from sklearn.cluster import DBSCAN

from .params import InstanceParams


@dataclass(frozen=True)
class Instance:
    """One object instance: a cluster of same-label Gaussians."""

    id: int
    category: str
    label: int  # class index in the checkpoint's ``classes``
    members: np.ndarray  # int64 [M], ascending indices into the checkpoint's Gaussians
    centroid: np.ndarray  # float64 [3], mean of the member centres (world, metres)
    box_min: np.ndarray  # float64 [3], axis-aligned box of the member centres
    box_max: np.ndarray  # float64 [3]

    @property
    def gaussian_count(self) -> int:
        return int(self.members.shape[0])

    @property
    def extent(self) -> np.ndarray:  # [3] metres
        return self.box_max - self.box_min


@dataclass
class ClusterStats:
    """Per category: Gaussians with the label, those clustered, noise, clusters dropped, kept."""

    per_category: dict[str, dict[str, int]] = field(default_factory=dict)


def dbscan_labels(points: np.ndarray, eps: float, min_samples: int, voxel_size: float) -> np.ndarray:
    """DBSCAN cluster label per point ([P] int64, -1 = noise) of ``points`` [P, 3]."""
    if points.shape[0] == 0:
        return np.zeros(0, np.int64)
    if voxel_size > 0:
        keys = np.floor(points / voxel_size).astype(np.int64)
        _, first, inverse, counts = np.unique(keys, axis=0, return_index=True, return_inverse=True,
                                              return_counts=True)
        inverse = inverse.reshape(-1)
        sums = np.zeros((counts.shape[0], 3))
        np.add.at(sums, inverse, points)
        centres = sums / counts[:, None]
        # order voxels by their first point, so the cluster numbering follows the input order
        order = np.argsort(first, kind="stable")
        rank = np.empty_like(order)
        rank[order] = np.arange(order.shape[0])
        model = DBSCAN(eps=eps, min_samples=min_samples).fit(centres[order], sample_weight=counts[order])
        return model.labels_[rank[inverse]].astype(np.int64)
    model = DBSCAN(eps=eps, min_samples=min_samples).fit(points)
    return model.labels_.astype(np.int64)


def horizontal_extent(points: np.ndarray) -> float:
    """The largest horizontal (x, z) side of the axis-aligned box of ``points`` [P, 3], metres."""
    side = points.max(axis=0) - points.min(axis=0)
    return float(max(side[0], side[2]))


def split_wide(points: np.ndarray, eps: float, min_samples: int, voxel_size: float, max_extent: float,
               factor: float, min_eps: float) -> np.ndarray:
    """Part labels [P] (0..) of one cluster's ``points`` [P, 3]: all 0 when it fits ``max_extent``
    or no DBSCAN at ``factor`` x ``eps`` (then smaller, down to ``min_eps``) splits it into two or
    more parts of at least ``min_samples`` points; otherwise those parts, the rest of the points
    joined to their nearest part, each split again while wider than ``max_extent``."""
    parts = np.zeros(points.shape[0], np.int64)
    if points.shape[0] < 2 * min_samples or horizontal_extent(points) <= max_extent:
        return parts
    radius = eps * factor
    while radius >= min_eps - 1e-12:
        labels = dbscan_labels(points, radius, min_samples, voxel_size)
        ids, counts = np.unique(labels[labels >= 0], return_counts=True)
        kept = ids[counts >= min_samples]
        if kept.shape[0] >= 2:
            inside = np.isin(labels, kept)
            _, nearest = cKDTree(points[inside]).query(points[~inside], k=1)
            labels[~inside] = labels[inside][nearest]
            return split_oversize(points, labels, radius, min_samples, voxel_size, max_extent, factor, min_eps)
        radius *= factor
    return parts


def split_oversize(points: np.ndarray, cluster: np.ndarray, eps: float, min_samples: int, voxel_size: float,
                   max_extent: float, factor: float, min_eps: float) -> np.ndarray:
    """Cluster labels [P] of ``cluster`` [P] (-1 = noise, kept) with every cluster wider than
    ``max_extent`` split by :func:`split_wide`; labels are renumbered 0.. in the order of the old
    labels, then of the parts."""
    out = np.full(cluster.shape[0], -1, np.int64)
    next_label = 0
    for c in np.unique(cluster[cluster >= 0]):
        mine = np.flatnonzero(cluster == c)
        sub = split_wide(points[mine], eps, min_samples, voxel_size, max_extent, factor, min_eps)
        out[mine] = sub + next_label
        next_label += int(sub.max()) + 1
    return out


def merge_fragments(points: np.ndarray, cluster: np.ndarray, gap: float, max_extent: float) -> np.ndarray:
    """Cluster labels [P] after merging the clusters of ``cluster`` [P] (-1 = noise, kept) whose
    nearest points (``points`` [P, 3]) are within ``gap`` metres, nearest pair first, while the
    merged box's largest horizontal (x, z) side stays within ``max_extent`` metres. A merged
    cluster takes the smallest label of its parts."""
    ids = np.unique(cluster[cluster >= 0])
    if ids.shape[0] < 2 or gap <= 0:
        return cluster
    parts = [points[cluster == c] for c in ids]
    lows = np.array([p.min(axis=0) for p in parts])  # [F, 3]
    highs = np.array([p.max(axis=0) for p in parts])  # [F, 3]
    trees = [cKDTree(p) for p in parts]
    pairs = []  # (distance of the nearest points, fragment a, fragment b)
    for a in range(len(parts)):
        for b in range(a + 1, len(parts)):
            box_gap = np.maximum(0.0, np.maximum(lows[a] - highs[b], lows[b] - highs[a]))
            if float(np.linalg.norm(box_gap)) > gap:
                continue
            small, large = (a, b) if parts[a].shape[0] <= parts[b].shape[0] else (b, a)
            distance = float(trees[large].query(parts[small], k=1, distance_upper_bound=gap)[0].min())
            if math.isfinite(distance) and distance <= gap:
                pairs.append((distance, a, b))
    root = list(range(len(parts)))

    def find(i: int) -> int:
        while root[i] != i:
            root[i] = root[root[i]]
            i = root[i]
        return i

    for _, a, b in sorted(pairs):
        ra, rb = find(a), find(b)
        if ra == rb:
            continue
        low, high = np.minimum(lows[ra], lows[rb]), np.maximum(highs[ra], highs[rb])
        if max(high[0] - low[0], high[2] - low[2]) > max_extent:
            continue
        keep, gone = min(ra, rb), max(ra, rb)
        root[gone] = keep
        lows[keep], highs[keep] = low, high
    merged = cluster.copy()
    for f, c in enumerate(ids):
        merged[cluster == c] = ids[find(f)]
    return merged


def cluster_instances(means: np.ndarray, opacities: np.ndarray, labels: np.ndarray, class_scores: np.ndarray | None,
                      classes: Sequence[str], params: InstanceParams) -> tuple[list[Instance], ClusterStats]:
    """Instances of every goal class (``classes[1:]``; class 0 is background).

    means [N, 3] metres, opacities [N] in [0, 1], labels [N] class indices, class_scores [N, C]
    (probabilities; None skips the ``min_class_score`` test).
    """
    means = np.asarray(means, np.float64)
    opacities = np.asarray(opacities, np.float64)
    labels = np.asarray(labels, np.int64)
    n = means.shape[0]
    if means.shape != (n, 3) or opacities.shape != (n,) or labels.shape != (n,):
        raise ValueError(f"cluster_instances: means {means.shape}, opacities {opacities.shape} and labels "
                         f"{labels.shape} must be [N, 3], [N], [N]")
    keep = opacities >= params.opacity_floor
    if class_scores is not None:
        scores = np.asarray(class_scores, np.float64)
        own = scores[np.arange(n), np.clip(labels, 0, scores.shape[1] - 1)]
        keep &= own >= params.min_class_score
    instances: list[Instance] = []
    stats = ClusterStats()
    for label in range(1, len(classes)):
        category = classes[label]
        of_label = labels == label
        idx = np.flatnonzero(of_label & keep)
        cl = dbscan_labels(means[idx], params.eps, params.min_samples, params.voxel_size)
        fragments = int(np.unique(cl[cl >= 0]).shape[0])
        max_extent = float(params.max_extent.get(category, math.inf))
        if params.split_min_eps > 0 and math.isfinite(max_extent):
            cl = split_oversize(means[idx], cl, params.eps, params.min_samples, params.voxel_size, max_extent,
                                params.split_factor, params.split_min_eps)
        split_fragments = int(np.unique(cl[cl >= 0]).shape[0])
        if params.merge_gap > 0:
            cl = merge_fragments(means[idx], cl, params.merge_gap, max_extent)
        row = {"labelled": int(of_label.sum()), "clustered": int(idx.shape[0]), "noise": int((cl < 0).sum()),
               "fragments": fragments, "split_fragments": split_fragments, "clusters": 0, "dropped_small": 0,
               "instances": 0}
        found = []
        for c in np.unique(cl[cl >= 0]):
            members = idx[cl == c]  # ascending (idx is)
            pts = means[members]
            box_min, box_max = pts.min(axis=0), pts.max(axis=0)
            row["clusters"] += 1
            if members.shape[0] < params.min_gaussians or float((box_max - box_min).max()) < params.min_extent:
                row["dropped_small"] += 1
                continue
            found.append((int(members[0]), members, pts.mean(axis=0), box_min, box_max))
        found.sort(key=lambda f: f[0])
        for _, members, centroid, box_min, box_max in found:
            instances.append(Instance(len(instances), category, label, members.astype(np.int64), centroid,
                                      box_min, box_max))
        row["instances"] = len(found)
        stats.per_category[category] = row
    return instances, stats
