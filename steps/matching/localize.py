"""Goal localization by the goal camera's pose (beyond the paper; ``matching.localize``).

Picking the instance with the most matched keypoints fails where instances are copies of one
model in one room: the goal image's matches land on the room around the object, and every
candidate's renders see that room. The renders carry depth, though, so the matches of a re-scored
render are 2D (goal image) - 3D (world) correspondences:

1. Lift each re-scored pair's render keypoints with the render's depth to world points
   (:func:`lift_render_points`).
2. Solve the goal camera's pose by PnP + RANSAC (OpenCV EPnP, then Levenberg-Marquardt on the
   inliers), once on all pairs pooled and once per pair (:func:`solve_goal_pose`). Rooms with the
   same repetitive wall texture give large, self-consistent but wrong inlier sets, so the
   hypotheses are not ranked by inliers:
3. Render the Semantic Gaussian map from every hypothesis and keep the one whose colour agrees best
   with the goal image (normalised cross-correlation at ``resolution`` px, averaged over
   ``agreement_blocks`` x ``agreement_blocks`` tiles; :func:`colour_agreement`).
4. In that render, composite the candidates' member weights (one feature channel per candidate,
   occlusion by every other Gaussian included, as ``steps.renders.render`` does for one instance)
   and weight the pixels by a centred Gaussian (goal images aim at their object, with jitter):
   the candidate with the largest weighted visibility is the goal.
5. The goal-image fit test (``min_object_coverage``, ``min_frame_coverage``): an IIN goal image
   shows most of its object (the generator keeps views that show 0.7-0.95 of the object's
   projection and fill more than 0.02 + 0.0232 x its surface area of the frame). A candidate fits
   when the view from the hypothesis shows at least ``min_object_coverage`` of its unoccluded
   projection (:meth:`GoalLocalizer.coverage`: its visible member weight over that of its members
   rendered alone on an image plane three times as wide) and fills ``min_frame_coverage`` of the
   view. The hypothesis kept is the best-agreeing one among those with a fitting candidate (a
   wrong pose rarely frames any candidate as a goal image frames its object), and the candidate
   is chosen among the fitting ones; where no hypothesis has one, steps 3-4 decide alone.

Camera conventions: renders store habitat camera-to-world poses (+y up, looking along -z); PnP
and the rasterizer work in OpenCV axes (+y down, looking along +z), converted by
``steps.geometry.c2w_habitat_to_w2c_opencv``. Pixel centres sit at integer + 0.5, the pinhole
``steps.geometry.intrinsics`` has its principal point at (W/2, H/2).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np
import torch
from torch import Tensor

from ..geometry import c2w_habitat_to_w2c_opencv
from ..raster import Camera, RasterSettings, rasterize
from ..renders.render import MEMBER_LOGIT, MapTensors
from .pairs import pixel_indices
from .params import LocalizeParams

SETTINGS = RasterSettings(with_stats=False)
MIN_PNP_POINTS = 6  # EPnP needs at least 4; RANSAC with fewer than 6 is meaningless


@dataclass(frozen=True)
class PoseHypothesis:
    w2c: np.ndarray  # float64 [4, 4], OpenCV world-to-camera of the goal camera
    inliers: int  # RANSAC inliers of PnP
    source: int  # render row whose matches gave it; -1 = all re-scored pairs pooled

    @property
    def position(self) -> np.ndarray:
        """float64 [3]: the goal camera's centre in the world (metres)."""
        return -self.w2c[:3, :3].T @ self.w2c[:3, 3]


@dataclass(frozen=True)
class Localization:
    """The chosen pose hypothesis and each candidate's visibility in the map rendered from it."""

    pose: PoseHypothesis
    agreement: float  # colour NCC of the map's render and the goal image, in [-1, 1]
    hypotheses: int  # hypotheses tried
    visibility: dict[int, float]  # candidate instance -> centre-weighted visible member weight (pixels)
    coverage: dict[int, float] = field(default_factory=dict)  # candidate -> estimated object coverage (those tested)
    fitting: tuple[int, ...] = ()  # candidates that pass the goal-image fit test (empty: none, or no test)

    def selectable(self) -> dict[int, float]:
        """Visibility of the candidates the selection may pick: the fitting ones, or all without any."""
        return {i: self.visibility[i] for i in self.fitting} if self.fitting else dict(self.visibility)


def lift_render_points(points: np.ndarray, feature_size: tuple[int, int], depth: np.ndarray, intrinsics: np.ndarray,
                       c2w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World points of render keypoints. ``points`` float [M, 2] (x, y) in the render's feature image
    of ``feature_size`` (W, H); ``depth`` float [H, W] (metres along the camera axis, 0 = none) with
    pinhole ``intrinsics`` [3, 3]; ``c2w`` habitat camera-to-world [4, 4]. Returns (float64 [M, 3]
    world points, bool [M] valid: the keypoint's depth pixel has depth)."""
    h, w = depth.shape
    rows, cols = pixel_indices(points, (w / feature_size[0], h / feature_size[1]), depth.shape)  # [M] depth pixels
    z = depth[rows, cols].astype(np.float64)  # [M]
    x = (cols + 0.5 - intrinsics[0, 2]) / intrinsics[0, 0] * z
    y = (rows + 0.5 - intrinsics[1, 2]) / intrinsics[1, 1] * z
    camera = np.stack([x, y, z, np.ones_like(z)], axis=1)  # [M, 4] OpenCV camera
    c2w_cv = np.linalg.inv(c2w_habitat_to_w2c_opencv(np.asarray(c2w, np.float64)))
    return (camera @ c2w_cv.T)[:, :3], z > 0


def solve_goal_pose(world: np.ndarray, pixels: np.ndarray, intrinsics: np.ndarray, params: LocalizeParams,
                    seed: int, source: int = -1) -> PoseHypothesis | None:
    """The goal camera's pose from world points [M, 3] seen at goal pixels [M, 2] (continuous, pixel
    centres at + 0.5) of a pinhole ``intrinsics`` [3, 3]; None below ``min_inliers``. Seeded."""
    if world.shape[0] < max(MIN_PNP_POINTS, params.min_inliers):
        return None
    world = np.ascontiguousarray(world, np.float64)
    pixels = np.ascontiguousarray(pixels, np.float64)
    k = np.asarray(intrinsics, np.float64)
    cv2.setRNGSeed(int(seed) & 0x7FFFFFFF)
    ok, rvec, tvec, inliers = cv2.solvePnPRansac(world, pixels, k, None, iterationsCount=params.max_iters,
                                                 reprojectionError=params.reprojection_px,
                                                 confidence=params.confidence, flags=cv2.SOLVEPNP_EPNP)
    if not ok or inliers is None or len(inliers) < params.min_inliers:
        return None
    keep = inliers[:, 0]
    rvec, tvec = cv2.solvePnPRefineLM(world[keep], pixels[keep], k, None, rvec, tvec)
    rotation, _ = cv2.Rodrigues(rvec)
    w2c = np.eye(4)
    w2c[:3, :3] = rotation
    w2c[:3, 3] = tvec.reshape(3)
    return PoseHypothesis(w2c, int(len(keep)), source)


def centre_weights(size: int, sigma: float) -> np.ndarray:
    """float32 [size, size]: a Gaussian of ``sigma`` x size pixels about the image centre, 1 there."""
    centres = np.arange(size) + 0.5 - size / 2.0
    r2 = centres[None, :] ** 2 + centres[:, None] ** 2
    return np.exp(-r2 / (2.0 * (sigma * size) ** 2)).astype(np.float32)


def colour_agreement(render: np.ndarray, goal: np.ndarray, blocks: int = 1) -> float:
    """Normalised cross-correlation of two float colour images [H, W, 3] (all channels pooled), the
    mean over a ``blocks`` x ``blocks`` grid of tiles (1: the whole image). Local normalisation
    weighs every part of the view alike: one bright window or a dark unmapped corner decides a
    whole-image NCC, while each tile compares its own structure. A tile with no contrast in
    either image contributes 0."""
    scores = [_ncc(a, b)
              for rows_a, rows_b in zip(np.array_split(render, blocks, axis=0), np.array_split(goal, blocks, axis=0))
              for a, b in zip(np.array_split(rows_a, blocks, axis=1), np.array_split(rows_b, blocks, axis=1))]
    return float(np.mean(scores))


def _ncc(render: np.ndarray, goal: np.ndarray) -> float:
    a = render - render.mean()
    b = goal - goal.mean()
    denominator = float(np.sqrt((a * a).sum() * (b * b).sum()))
    return float((a * b).sum() / denominator) if denominator > 0 else 0.0


def reaching_view(tensors: MapTensors, w2c: np.ndarray, k: np.ndarray, width: int, height: int,
                  margin_px: float = 2.0) -> Tensor:
    """int64 [M], ascending: the Gaussians whose footprint may reach a ``width`` x ``height`` view
    from ``w2c`` (OpenCV, [4, 4]) with pinhole ``k`` [3, 3]; a superset of those the rasterizer
    draws (its centre in front of the near plane, its box of ``cutoff_sigma`` (+ 0.5) projected
    radii, by the mean focal length, plus ``margin_px`` overlapping the image)."""
    device = tensors.means.device
    e = torch.as_tensor(np.asarray(w2c, np.float64)[:3], dtype=torch.float32, device=device)  # [3, 4]
    p = tensors.means @ e[:, :3].T + e[:, 3]  # [N, 3] camera coordinates
    z = p[:, 2]
    focal = 0.5 * (float(k[0, 0]) + float(k[1, 1]))
    reach = (SETTINGS.cutoff_sigma + 0.5) * focal * tensors.log_radii.reshape(-1).exp() + margin_px * z  # [N] px x z
    u = float(k[0, 0]) * p[:, 0] + float(k[0, 1]) * p[:, 1] + float(k[0, 2]) * z  # [N] px x z
    v = float(k[1, 1]) * p[:, 1] + float(k[1, 2]) * z
    keep = (z > 0.5 * SETTINGS.near) & (u + reach >= 0) & (u - reach <= width * z) & (v + reach >= 0) \
        & (v - reach <= height * z)
    return torch.nonzero(keep).flatten()


class GoalLocalizer:
    """Localizes goal cameras in one scene's map and scores candidate instances there."""

    def __init__(self, params: LocalizeParams, tensors: MapTensors, members: dict[int, np.ndarray],
                 render_depth: np.ndarray, render_c2w: np.ndarray, render_intrinsics: np.ndarray, seed: int):
        """``members``: instance id -> its Gaussians' indices; ``render_depth`` float [R, H, W],
        ``render_c2w`` [R, 4, 4] (habitat), ``render_intrinsics`` [3, 3]: the stored renders'."""
        self.params = params
        self.tensors = tensors
        self.members = members
        self.depth = render_depth
        self.c2w = render_c2w
        self.intrinsics = render_intrinsics
        self.seed = seed
        self.weights = centre_weights(params.resolution, params.centre_sigma).astype(np.float64)  # [S, S]

    def lift(self, render: int, points: np.ndarray, feature_size: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
        return lift_render_points(points, feature_size, self.depth[render], self.intrinsics, self.c2w[render])

    @torch.no_grad()
    def view(self, w2c: np.ndarray, goal_intrinsics: np.ndarray, goal_width: int,
             candidates: list[int]) -> tuple[np.ndarray, np.ndarray]:
        """The map from ``w2c`` at ``resolution`` px square: (float32 [S, S, 3] colour in [0, 1],
        float32 [S, S, C] each candidate's composited member weight)."""
        s = self.params.resolution
        k = np.asarray(goal_intrinsics, np.float64) * (s / goal_width)
        k[2, 2] = 1.0
        n = len(self.tensors)
        device = self.tensors.means.device
        # only the Gaussians that can reach the view: the rasterizer culls the others itself, and
        # the subset keeps their order, so the render is the same (the map is a whole house; the
        # view sees a part, and the C + 1 member channels are made for that part only)
        index = reaching_view(self.tensors, w2c, k, s, s)  # [M] ascending
        position = torch.full((n,), -1, dtype=torch.int64, device=device)  # Gaussian -> its row in the subset
        position[index] = torch.arange(len(index), device=device)
        logits = torch.full((len(index), len(candidates) + 1), -MEMBER_LOGIT, dtype=torch.float32, device=device)  # [M, C + 1]
        logits[:, -1] = MEMBER_LOGIT  # the last channel: every Gaussian that is no candidate's
        for channel, instance in enumerate(candidates):
            rows = position[torch.as_tensor(np.asarray(self.members[instance], np.int64), device=device)]
            rows = rows[rows >= 0]
            logits[rows, -1] = -MEMBER_LOGIT
            logits[rows, channel] = MEMBER_LOGIT
        cam = Camera(torch.as_tensor(k, dtype=torch.float32, device=device),
                     torch.as_tensor(w2c, dtype=torch.float32, device=device), s, s)
        t = self.tensors.subset(index)
        out = rasterize(t.means, t.log_radii, t.logit_opacities, t.colours, cam, logits, settings=SETTINGS)
        return out.colour.clamp(0.0, 1.0).cpu().numpy(), out.semantics[..., :-1].cpu().numpy()

    def render(self, w2c: np.ndarray, goal_intrinsics: np.ndarray, goal_width: int,
               candidates: list[int]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(float32 [S, S, 3] colour of :meth:`view`, float64 [C] each candidate's centre-weighted
        member weight: its visibility, in weighted pixels, float64 [C] its unweighted member weight:
        the pixels it covers)."""
        colour, weight = self.view(w2c, goal_intrinsics, goal_width, candidates)
        weight = weight.astype(np.float64)  # [S, S, C]
        visible = (weight * self.weights[..., None]).sum(axis=(0, 1))  # [C]
        return colour, visible, weight.sum(axis=(0, 1))

    @torch.no_grad()
    def coverage(self, w2c: np.ndarray, goal_intrinsics: np.ndarray, goal_width: int, instance: int,
                 pixels: float) -> float:
        """Estimated object coverage of ``instance`` in the view from ``w2c``: ``pixels`` (its
        member weight in that view at ``resolution``, occlusion included) over the member weight of
        its Gaussians rendered alone on an image plane three times as wide (the same focal length,
        at half the resolution; in pixels of the view). As the episode generator measures it
        (steps.world.episodes.coverage). 0 when its members project nowhere."""
        s = self.params.resolution
        wide = (3 * s) // 2  # [wide, wide] pixels: 3 x the view's side at half its resolution
        k = np.asarray(goal_intrinsics, np.float64) * (s / goal_width) * 0.5
        k[0, 2] = k[1, 2] = wide / 2.0
        k[2, 2] = 1.0
        device = self.tensors.means.device
        alone = self.tensors.subset(torch.as_tensor(np.asarray(self.members[instance], np.int64), device=device))
        logits = torch.full((len(alone), 1), MEMBER_LOGIT, dtype=torch.float32, device=device)  # [M, 1]
        cam = Camera(torch.as_tensor(k, dtype=torch.float32, device=device),
                     torch.as_tensor(w2c, dtype=torch.float32, device=device), wide, wide)
        out = rasterize(alone.means, alone.log_radii, alone.logit_opacities, alone.colours, cam, logits,
                        settings=SETTINGS)
        total = float(out.semantics[..., 0].sum()) * 4.0  # half resolution: one pixel there is four here
        return pixels / total if total > 0 else 0.0

    def fitting(self, w2c: np.ndarray, goal_intrinsics: np.ndarray, goal_width: int, candidates: list[int],
                pixels: np.ndarray) -> tuple[dict[int, float], tuple[int, ...]]:
        """(estimated coverage of each candidate filling ``min_frame_coverage`` of the view, the
        candidates that also reach ``min_object_coverage``); ``pixels`` [C] their member weight."""
        p = self.params
        frame = float(p.resolution * p.resolution)
        coverage = {instance: self.coverage(w2c, goal_intrinsics, goal_width, instance, float(v))
                    for instance, v in zip(candidates, pixels.tolist())
                    if v > 0 and v / frame >= p.min_frame_coverage}
        return coverage, tuple(i for i, c in coverage.items() if c >= p.min_object_coverage)

    def localize(self, goal_small: np.ndarray, goal_intrinsics: np.ndarray, goal_width: int,
                 correspondences: list[tuple[int, np.ndarray, np.ndarray]], candidates: list[int]) -> Localization | None:
        """``goal_small`` float32 [S, S, 3] in [0, 1] (the goal image at ``resolution``);
        ``goal_intrinsics`` [3, 3] of the goal feature image of width ``goal_width``;
        ``correspondences``: (render row, world points [M, 3], goal pixels [M, 2]) per re-scored pair.
        None when no hypothesis reaches ``min_inliers``."""
        if not correspondences or not candidates:
            return None
        sets = [(-1, np.concatenate([c[1] for c in correspondences]), np.concatenate([c[2] for c in correspondences]))]
        if len(correspondences) > 1:
            sets += correspondences
        hypotheses = [h for source, world, pixels in sets
                      if (h := solve_goal_pose(world, pixels, goal_intrinsics, self.params, self.seed, source)) is not None]
        best: Localization | None = None  # by agreement alone
        best_fitting: Localization | None = None  # by agreement among those with a fitting candidate
        for h in hypotheses:
            colour, visible, pixels = self.render(h.w2c, goal_intrinsics, goal_width, candidates)
            agreement = colour_agreement(colour, goal_small, self.params.agreement_blocks)
            coverage, fitting = self.fitting(h.w2c, goal_intrinsics, goal_width, candidates, pixels) \
                if self.params.checks_fit else ({}, ())
            found = Localization(h, agreement, len(hypotheses), dict(zip(candidates, visible.tolist())), coverage,
                                 fitting)
            if best is None or agreement > best.agreement:
                best = found
            if fitting and (best_fitting is None or agreement > best_fitting.agreement):
                best_fitting = found
        return best_fitting or best
