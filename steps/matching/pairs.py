"""Full matchers of one image pair (the re-scoring pass) and the geometric check of their matches.

- :class:`LightGlueScorer`: kornia's LightGlue with the official DISK weights, adaptive depth
  (early stopping) and width (point pruning) as configured. On the CPU, kornia runs pruned pairs
  one at a time even in a batch, so pairs are not batched: :meth:`LightGlueScorer.many` runs one
  goal image's pairs side by side instead, on one intra-op thread each.
- :class:`SiftScorer`: OpenCV brute-force L2, two nearest neighbours, Lowe's ratio test.
- :func:`fundamental_inliers`: RANSAC fundamental-matrix inliers (OpenCV), seeded, 0 below 8 matches.

Every scorer takes two :class:`~steps.matching.features.Features` and returns int64 [M, 2] index
pairs (keypoint of image 0, keypoint of image 1).
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import cv2
import numpy as np
import torch

from .features import Features
from .params import GeometryParams, LightGlueParams
from .weights import load_lightglue

MIN_FUNDAMENTAL_MATCHES = 8  # the 8-point algorithm's minimum


def _lightglue_input(features: Features, device: torch.device) -> dict:
    w, h = features.image_size
    return {"keypoints": torch.from_numpy(np.ascontiguousarray(features.keypoints, np.float32))[None].to(device),  # [1, N, 2]
            "descriptors": torch.from_numpy(np.ascontiguousarray(features.descriptors, np.float32))[None].to(device),  # [1, N, D]
            "image_size": torch.tensor([[w, h]], dtype=torch.float32, device=device)}  # [1, 2], (W, H)


class LightGlueScorer:
    name = "disk_lightglue"

    def __init__(self, params: LightGlueParams, device: str | torch.device = "cpu"):
        self.params = params
        self.device = torch.device(device)
        self.model = load_lightglue(params.depth_confidence, params.width_confidence, params.filter_threshold).to(self.device)

    @torch.inference_mode()
    def __call__(self, features0: Features, features1: Features) -> np.ndarray:
        if len(features0) == 0 or len(features1) == 0:
            return np.zeros((0, 2), np.int64)
        out = self.model({"image0": _lightglue_input(features0, self.device),
                          "image1": _lightglue_input(features1, self.device)})
        return out["matches"][0].cpu().numpy().astype(np.int64).reshape(-1, 2)

    def many(self, features0: Features, others: list[Features]) -> list[np.ndarray]:
        """The pairs of ``features0`` with each of ``others``, in that order. On the CPU with
        several threads, pairs run side by side on one intra-op thread each (LightGlue's small
        products scale poorly across threads: x0.86 the time of one pair after the other on 2
        cores, the same matches); elsewhere one after the other."""
        threads = torch.get_num_threads()
        workers = min(threads, len(others))
        if self.device.type != "cpu" or workers < 2:
            return [self(features0, f) for f in others]

        def one_thread(features1: Features) -> np.ndarray:
            torch.set_num_threads(1)
            return self(features0, features1)

        torch.set_num_threads(1)
        try:
            with ThreadPoolExecutor(workers) as pool:
                return list(pool.map(one_thread, others))
        finally:
            torch.set_num_threads(threads)


class SiftScorer:
    name = "sift"

    def __init__(self, ratio: float):
        self.ratio = ratio
        self.matcher = cv2.BFMatcher(cv2.NORM_L2, crossCheck=False)

    def __call__(self, features0: Features, features1: Features) -> np.ndarray:
        if len(features0) == 0 or len(features1) == 0:
            return np.zeros((0, 2), np.int64)
        knn = self.matcher.knnMatch(np.ascontiguousarray(features0.descriptors, np.float32),
                                    np.ascontiguousarray(features1.descriptors, np.float32), k=2)
        pairs = [(m[0].queryIdx, m[0].trainIdx) for m in knn
                 if len(m) == 1 or (len(m) == 2 and m[0].distance < self.ratio * m[1].distance)]
        return np.array(pairs, np.int64).reshape(-1, 2)

    def many(self, features0: Features, others: list[Features]) -> list[np.ndarray]:
        """The pairs of ``features0`` with each of ``others``, in that order."""
        return [self(features0, f) for f in others]


def _fundamental_mask(points0: np.ndarray, points1: np.ndarray, method: int, threshold: float, confidence: float,
                      iters: int, seed: int) -> np.ndarray:
    """bool [M]: OpenCV ``findFundamentalMat`` inliers (``method``: FM_RANSAC, USAC_MAGSAC, ...) among
    matched points (float [M, 2] pixels each); none with fewer than 8 matches or without a model. Seeded."""
    m = points0.shape[0]
    if m < MIN_FUNDAMENTAL_MATCHES:
        return np.zeros(m, bool)
    cv2.setRNGSeed(seed)
    _, mask = cv2.findFundamentalMat(np.ascontiguousarray(points0, np.float64), np.ascontiguousarray(points1, np.float64),
                                     method, threshold, confidence, iters)
    return np.zeros(m, bool) if mask is None else mask.reshape(-1).astype(bool)


def fundamental_inlier_mask(points0: np.ndarray, points1: np.ndarray, params: GeometryParams, seed: int = 0) -> np.ndarray:
    """bool [M]: the RANSAC fundamental-matrix inliers among matched points ``points0`` / ``points1``
    (float [M, 2], pixels); none with fewer than 8 matches or when RANSAC finds no model. Seeded."""
    return _fundamental_mask(points0, points1, cv2.FM_RANSAC, params.threshold, params.confidence, params.max_iters, seed)


def first_pass_inliers(points0: np.ndarray, points1: np.ndarray, threshold: float, iters: int, seed: int = 0) -> int:
    """RANSAC fundamental-matrix inliers among first-pass matches (float [M, 2] pixels each), by
    OpenCV's MAGSAC (about 1 ms per pair, 20-40x faster than FM_RANSAC on matches that are mostly
    outliers: cheap enough for dozens of renders per episode); 0 with fewer than 8 matches. Seeded."""
    try:
        return int(_fundamental_mask(points0, points1, cv2.USAC_MAGSAC, threshold, 0.999, iters, seed).sum())
    except cv2.error:
        # OpenCV's USAC asserts on some degenerate samples (an empty model after its final
        # refit); no model means no consistent set
        return 0


def fundamental_inliers(points0: np.ndarray, points1: np.ndarray, params: GeometryParams, seed: int = 0) -> int:
    """The number of :func:`fundamental_inlier_mask` inliers; 0 with fewer than 8 matches."""
    return int(fundamental_inlier_mask(points0, points1, params, seed).sum())


def pixel_indices(points: np.ndarray, scale: tuple[float, float], shape: tuple[int, ...]) -> tuple[np.ndarray, np.ndarray]:
    """(rows, cols) int64 [M]: the stored image's pixel (of ``shape`` [H, W, ...]) under each keypoint
    (float [M, 2], (x, y) pixels of the feature image; ``scale`` = stored / feature size), clipped to it."""
    cols = np.clip(np.floor(np.asarray(points[:, 0], np.float64) * scale[0]).astype(np.int64), 0, shape[1] - 1)
    rows = np.clip(np.floor(np.asarray(points[:, 1], np.float64) * scale[1]).astype(np.int64), 0, shape[0] - 1)
    return rows, cols


def points_on_mask(points: np.ndarray, mask: np.ndarray, scale: tuple[float, float] = (1.0, 1.0)) -> np.ndarray:
    """bool [M]: whether each keypoint (float [M, 2], (x, y) pixels of the feature image) falls on a
    set pixel of ``mask`` (bool [H, W], the stored image's pixels; ``scale`` = stored / feature size)."""
    return mask[pixel_indices(points, scale, mask.shape)]
