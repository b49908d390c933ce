"""Local features of one image behind one interface: DISK (kornia, official weights) or OpenCV SIFT.

``extractor = make_extractor("disk", params)``; ``features = extractor(rgb)`` takes an RGB uint8
image ``[H, W, 3]`` and returns :class:`Features`: keypoints as ``(x, y)`` pixels of the image the
extractor saw (after :func:`resize_to_max_side`), scores, descriptors and that image's size.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
import torch

from .params import DiskParams, FeatureParams, SiftParams
from .weights import load_disk


@dataclass
class Features:
    keypoints: np.ndarray  # float32 [N, 2], (x, y) pixels of the feature image (origin top-left)
    scores: np.ndarray  # float32 [N], detector score (DISK heatmap value, SIFT response)
    descriptors: np.ndarray  # float32 [N, D] (DISK: L2-normalised, D = 128; SIFT: OpenCV's, D = 128)
    image_size: tuple[int, int]  # (width, height) of the feature image, pixels

    def __len__(self) -> int:
        return int(self.keypoints.shape[0])

    @staticmethod
    def empty(descriptor_dim: int, image_size: tuple[int, int]) -> Features:
        return Features(np.zeros((0, 2), np.float32), np.zeros(0, np.float32),
                        np.zeros((0, descriptor_dim), np.float32), image_size)


def resize_to_max_side(rgb: np.ndarray, max_side: int) -> np.ndarray:
    """``rgb`` [H, W, 3] shrunk (area averaging) so that its longer side is ``max_side``; as is when
    ``max_side`` is 0 or the image is already small enough. Aspect ratio kept, sides rounded."""
    h, w = rgb.shape[:2]
    if max_side <= 0 or max(h, w) <= max_side:
        return rgb
    scale = max_side / max(h, w)
    size = (max(1, round(w * scale)), max(1, round(h * scale)))
    return cv2.resize(rgb, size, interpolation=cv2.INTER_AREA)


class DiskExtractor:
    """kornia's DISK with the "depth" weights; up to ``max_keypoints`` strongest heatmap maxima."""

    name = "disk"
    descriptor_dim = 128

    def __init__(self, params: DiskParams, device: str | torch.device = "cpu"):
        self.params = params
        self.device = torch.device(device)
        self.model = load_disk().to(self.device)

    @torch.inference_mode()
    def __call__(self, rgb: np.ndarray) -> Features:
        h, w = rgb.shape[:2]
        image = torch.from_numpy(np.ascontiguousarray(rgb)).permute(2, 0, 1)[None].float() / 255.0  # [1, 3, H, W]
        out = self.model(image.to(self.device), n=self.params.max_keypoints, window_size=self.params.window_size,
                         score_threshold=self.params.score_threshold, pad_if_not_divisible=True)[0]
        return Features(out.keypoints.cpu().numpy().astype(np.float32),
                        out.detection_scores.cpu().numpy().astype(np.float32),
                        out.descriptors.cpu().numpy().astype(np.float32), (w, h))


class SiftExtractor:
    """OpenCV SIFT on the grey image."""

    name = "sift"
    descriptor_dim = 128

    def __init__(self, params: SiftParams):
        self.params = params
        self.sift = cv2.SIFT_create(nfeatures=params.max_keypoints, contrastThreshold=params.contrast_threshold,
                                    edgeThreshold=params.edge_threshold, sigma=params.sigma)

    def __call__(self, rgb: np.ndarray) -> Features:
        h, w = rgb.shape[:2]
        grey = cv2.cvtColor(np.ascontiguousarray(rgb), cv2.COLOR_RGB2GRAY)
        keypoints, descriptors = self.sift.detectAndCompute(grey, None)
        if descriptors is None or not keypoints:
            return Features.empty(self.descriptor_dim, (w, h))
        xy = np.array([k.pt for k in keypoints], np.float32).reshape(-1, 2)
        scores = np.array([k.response for k in keypoints], np.float32)
        return Features(xy, scores, descriptors.astype(np.float32), (w, h))


def make_extractor(name: str, params: FeatureParams, device: str | torch.device = "cpu") -> DiskExtractor | SiftExtractor:
    """The extractor ``name``; DISK runs on ``device`` (SIFT is OpenCV's, on the CPU)."""
    if name == "disk":
        return DiskExtractor(params.disk, device)
    if name == "sift":
        return SiftExtractor(params.sift)
    raise ValueError(f"unknown feature extractor {name!r} (disk or sift)")


def extractor_params(name: str, params: FeatureParams) -> DiskParams | SiftParams:
    return params.disk if name == "disk" else params.sift
