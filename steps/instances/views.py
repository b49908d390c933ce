"""The training frames that see each instance, ranked by a goal-like view score.

Visibility is decided from the recorded frames themselves (the agent's own depth and poses; no
semantic ids, no rendering), in two directions:

- *Members into the frame*: every member centre is projected with the frame's pose and the
  sensor intrinsics. ``whole`` = share of the instance's members that land inside the image in
  front of the camera (1 when nothing is cut by the frame border or lies behind the camera).
  A member is *unoccluded* when its camera depth is at most the sensor depth at its pixel plus
  ``occlusion_tolerance``, *hidden by another surface* when it is farther and the pixel does not
  show the instance itself (see the mask below), and *self-hidden* otherwise (the back of the
  object, behind its own front). ``visible`` = unoccluded / (unoccluded + hidden by another
  surface): 1 for an object nothing stands in front of, whatever side of it the view shows.
  Members at pixels without valid depth count for neither.
- *Frame pixels onto the instance*: the depth image, sampled every ``stride``-th pixel, is
  back-projected to world points; a point within ``surface_radius`` of a member centre (nearest
  member by k-d tree) is a pixel of that instance. This is the instance's visible mask, occlusion
  included: its ``pixels`` (in sensor pixels), ``coverage`` (share of the frame) and its centroid.

Score of a view (each factor in [0, 1]):

    score = min(1, coverage / target_coverage) * whole * visible * centrality * distance_factor

with ``centrality = 1 - |mask centroid - image centre| / half diagonal`` and ``distance_factor``
1 for camera-to-centroid distances inside ``distance_range`` (the goal images' 0.5-2.0 m) and
``exp(-excess^2 / (2 falloff^2))`` outside. Views with fewer than ``min_pixels`` instance pixels
or no unoccluded member are not candidates. Ties break by the smaller frame index.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from ..geometry import c2w_habitat_to_w2c_opencv
from .cluster import Instance
from .params import ViewParams

NEAR = 1e-3  # metres: member centres nearer than this to the camera plane are "behind" it
DEPTH_CLIP_MARGIN = 1e-3  # metres: depth within this of the sensor's clip bounds is invalid (docs/mapping.md)

VIEW_FIELDS = ("frame", "score", "coverage", "pixels", "whole", "visible", "centrality", "distance",
               "distance_factor")


@dataclass(frozen=True)
class SensorCamera:
    """The recorded frames' pinhole camera (sensor resolution) and valid depth range."""

    intrinsics: np.ndarray  # [3, 3] pixels, origin top-left, pixel centres at +0.5
    width: int
    height: int
    depth_min: float  # metres, sensor clip bounds: depth at either bound is invalid
    depth_max: float


@dataclass(frozen=True)
class DepthFrame:
    index: int  # observation-store frame index
    c2w: np.ndarray  # [4, 4] habitat camera-to-world
    depth: np.ndarray  # float32 [H, W], planar camera z, metres


@dataclass(frozen=True)
class ViewScore:
    frame: int  # observation-store frame index
    score: float
    coverage: float  # share of the frame's pixels showing the instance
    pixels: int  # sensor pixels showing the instance (sampled count x stride^2)
    whole: float  # share of members projecting into the image, in front of the camera
    visible: float  # share of the in-image members not hidden by another surface (self-hiding excluded)
    centrality: float
    distance: float  # metres, camera centre to instance centroid
    distance_factor: float


@dataclass(frozen=True)
class Projection:
    """Member centres of all instances projected into one frame."""

    in_image: np.ndarray  # bool [M]
    valid: np.ndarray  # bool [M], in_image with valid sensor depth at the pixel
    unoccluded: np.ndarray  # bool [M] (subset of valid)
    rows: np.ndarray  # int64 [M] pixel row (valid where in_image)
    cols: np.ndarray  # int64 [M]


def project_points(points: np.ndarray, c2w: np.ndarray, depth: np.ndarray, camera: SensorCamera,
                   occlusion_tolerance: float) -> Projection:
    """Project world points [M, 3] into a frame and test them against its sensor depth."""
    w2c = c2w_habitat_to_w2c_opencv(np.asarray(c2w, np.float64))
    p = points @ w2c[:3, :3].T + w2c[:3, 3]
    z = p[:, 2]
    k = camera.intrinsics
    front = z > NEAR
    zs = np.where(front, z, 1.0)
    u = k[0, 0] * p[:, 0] / zs + k[0, 2]
    v = k[1, 1] * p[:, 1] / zs + k[1, 2]
    in_image = front & (u >= 0) & (u < camera.width) & (v >= 0) & (v < camera.height)
    cols = np.clip(np.floor(u), 0, camera.width - 1).astype(np.int64)
    rows = np.clip(np.floor(v), 0, camera.height - 1).astype(np.int64)
    d = depth[rows, cols].astype(np.float64)
    valid = (d > camera.depth_min + DEPTH_CLIP_MARGIN) & (d < camera.depth_max - DEPTH_CLIP_MARGIN)
    unoccluded = in_image & valid & (z <= d + occlusion_tolerance)
    return Projection(in_image, in_image & valid, unoccluded, rows, cols)


def backproject_grid(c2w: np.ndarray, depth: np.ndarray, camera: SensorCamera, stride: int
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """World points of the valid-depth pixels of a ``stride`` grid.

    Grid cell (k, l) samples sensor pixel (k * stride + stride // 2, l * stride + stride // 2) and
    stands for the pixels [k * stride, (k + 1) * stride) x [l * stride, (l + 1) * stride).
    Returns (points [P, 3], u [P], v [P] pixel coordinates, valid [R, C] bool grid; points are its
    True cells in row-major order).
    """
    off = stride // 2
    rows = np.arange(off, camera.height, stride)
    cols = np.arange(off, camera.width, stride)
    d = depth[np.ix_(rows, cols)].astype(np.float64)
    vv, uu = np.meshgrid(rows + 0.5, cols + 0.5, indexing="ij")
    valid = (d > camera.depth_min + DEPTH_CLIP_MARGIN) & (d < camera.depth_max - DEPTH_CLIP_MARGIN)
    k = camera.intrinsics
    z = d[valid]
    u, v = uu[valid], vv[valid]
    cam = np.stack([(u - k[0, 2]) / k[0, 0] * z, (v - k[1, 2]) / k[1, 1] * z, z], axis=1)
    c2w_cv = np.linalg.inv(c2w_habitat_to_w2c_opencv(np.asarray(c2w, np.float64)))
    world = cam @ c2w_cv[:3, :3].T + c2w_cv[:3, 3]
    return world, u, v, valid


def distance_factor(distance: float, params: ViewParams) -> float:
    lo, hi = params.distance_range
    excess = max(lo - distance, 0.0, distance - hi)
    if excess == 0.0:
        return 1.0
    if params.distance_falloff <= 0:
        return 0.0
    return math.exp(-0.5 * (excess / params.distance_falloff) ** 2)


def rank_views(instances: Sequence[Instance], means: np.ndarray, frames: Iterable[DepthFrame], camera: SensorCamera,
               params: ViewParams) -> list[list[ViewScore]]:
    """Per instance (in order), its candidate views sorted best first, at most ``max_views``."""
    candidates: list[list[ViewScore]] = [[] for _ in instances]
    if not instances:
        for _ in frames:
            pass
        return candidates
    means = np.asarray(means, np.float64)
    member_idx = np.concatenate([inst.members for inst in instances])
    owner = np.concatenate([np.full(inst.gaussian_count, i, np.int64) for i, inst in enumerate(instances)])
    points = means[member_idx]
    n_inst = len(instances)
    n_members = np.bincount(owner, minlength=n_inst)
    centroids = np.stack([inst.centroid for inst in instances])
    tree = cKDTree(points)
    half_diag = 0.5 * math.hypot(camera.width, camera.height)
    centre = np.array([camera.width / 2.0, camera.height / 2.0])
    for frame in frames:
        proj = project_points(points, frame.c2w, frame.depth, camera, params.occlusion_tolerance)
        n_unocc = np.bincount(owner[proj.unoccluded], minlength=n_inst)
        if not n_unocc.any():
            continue
        n_in = np.bincount(owner[proj.in_image], minlength=n_inst)
        world, u, v, valid = backproject_grid(frame.c2w, frame.depth, camera, params.stride)
        if world.shape[0] == 0:
            continue
        grid = valid.size
        dist, nearest = tree.query(world, k=1, distance_upper_bound=params.surface_radius)
        hit = np.isfinite(dist)
        who = owner[nearest[hit]]
        pix = np.bincount(who, minlength=n_inst)
        sum_u = np.bincount(who, weights=u[hit], minlength=n_inst)
        sum_v = np.bincount(who, weights=v[hit], minlength=n_inst)
        # the instance each grid cell shows (-1: none), to tell self-hiding from occlusion
        cell_owner = np.full(valid.shape, -1, np.int64)
        flat_owner = np.full(world.shape[0], -1, np.int64)
        flat_owner[hit] = who
        cell_owner[valid] = flat_owner
        r = np.minimum(proj.rows // params.stride, valid.shape[0] - 1)
        c = np.minimum(proj.cols // params.stride, valid.shape[1] - 1)
        hidden = proj.valid & ~proj.unoccluded & (cell_owner[r, c] != owner)
        n_hidden = np.bincount(owner[hidden], minlength=n_inst)
        eye = np.asarray(frame.c2w, np.float64)[:3, 3]
        for i in np.flatnonzero((n_unocc > 0) & (pix > 0)):
            pixels = int(pix[i]) * params.stride**2
            if pixels < params.min_pixels:
                continue
            coverage = float(pix[i]) / grid
            whole = float(n_in[i]) / float(n_members[i])
            visible = float(n_unocc[i]) / float(n_unocc[i] + n_hidden[i])
            mask_centre = np.array([sum_u[i], sum_v[i]]) / pix[i]
            centrality = max(0.0, 1.0 - float(np.linalg.norm(mask_centre - centre)) / half_diag)
            distance = float(np.linalg.norm(eye - centroids[i]))
            dfac = distance_factor(distance, params)
            area = min(1.0, coverage / params.target_coverage) if params.target_coverage > 0 else 1.0
            score = area * whole * visible * centrality * dfac
            candidates[i].append(ViewScore(int(frame.index), score, coverage, pixels, whole, visible, centrality,
                                           distance, dfac))
    return [sorted(c, key=lambda s: (-s.score, s.frame))[: params.max_views] for c in candidates]
