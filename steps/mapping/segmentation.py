"""Segmentation sources: a frame -> a label image int64 [H, W] in 0..6.

Class 0 is background; classes 1..6 are :data:`steps.datasets.iin.GOAL_CATEGORIES` in order
(chair, sofa, plant, bed, toilet, tv_monitor). Sources (``mapping.segmentation.source``):

- ``gt``: the simulator's semantic sensor (instance ids) mapped through the sensor's id ->
  category table, which the observation store keeps (``/semantic_objects``).
- ``noisy``: the gt labels degraded by a seeded noise model (:func:`degrade`), per goal instance:
  missed (-> background) with ``miss_rate``; otherwise relabelled to another goal class with
  ``confusion_rate``; its mask eroded or dilated by a uniform integer in
  [-boundary_px, boundary_px]; then Poisson(``spurious_rate``) spurious elliptic blobs of random goal
  classes painted over background. The generator is seeded by (seed, frame index), so a frame's
  noise does not depend on which other frames are segmented.
- ``maskrcnn``: torchvision's Mask R-CNN (ResNet-50 FPN) with COCO weights read from a local file.
  COCO classes map by name: chair -> chair, couch -> sofa, potted plant -> plant, bed -> bed,
  toilet -> toilet, tv -> tv_monitor. (The public GaussNav code names them by contiguous COCO ids
  56, 57, 58, 59, 61, 62; torchvision's model outputs the 91-entry COCO category ids 62, 63, 64,
  65, 70, 72 for the same classes, so we map by the names in the weights' meta categories.)
  Detections with score > ``score_threshold`` paint their mask (> ``mask_threshold``), the
  highest-scoring detection last (on top).
"""

from __future__ import annotations

from pathlib import Path
from typing import Protocol

import cv2
import numpy as np

from ..datasets.iin import GOAL_CATEGORIES
from .params import MaskRCNNParams, NoiseParams, SegmentationParams

CLASSES: tuple[str, ...] = ("background",) + tuple(GOAL_CATEGORIES)  # index = class id
NUM_CLASSES = len(CLASSES)

# COCO class names (torchvision's weights meta "categories") -> our goal categories.
COCO_TO_GOAL: dict[str, str] = {
    "chair": "chair",
    "couch": "sofa",
    "potted plant": "plant",
    "bed": "bed",
    "toilet": "toilet",
    "tv": "tv_monitor",
}


class Segmenter(Protocol):
    def __call__(self, rgb: np.ndarray, semantic: np.ndarray, index: int) -> np.ndarray:
        """Label image int64 [H, W] in 0..6 of one frame (rgb uint8 [H, W, 3], instance ids int32 [H, W])."""
        ...


def instance_class_table(categories: dict[int, str]) -> np.ndarray:
    """Look-up table int64 [max_id + 1]: instance id -> class id (0 for non-goal categories), from
    the semantic sensor's id -> category table."""
    max_id = max([int(i) for i in categories] + [0])
    table = np.zeros(max_id + 1, np.int64)
    for object_id, category in categories.items():
        if category in GOAL_CATEGORIES:
            table[int(object_id)] = CLASSES.index(category)
    return table


def gt_labels(semantic: np.ndarray, table: np.ndarray) -> np.ndarray:
    """Class ids int64 [H, W] of instance ids (ids outside the table are background)."""
    ids = np.asarray(semantic, np.int64)
    inside = (ids >= 0) & (ids < table.shape[0])
    return np.where(inside, table[np.clip(ids, 0, table.shape[0] - 1)], 0)


class GTSegmenter:
    def __init__(self, categories: dict[int, str]):
        self.table = instance_class_table(categories)

    def __call__(self, rgb: np.ndarray, semantic: np.ndarray, index: int) -> np.ndarray:
        return gt_labels(semantic, self.table)


def _disk(radius: int) -> np.ndarray:
    return cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * radius + 1, 2 * radius + 1))


def degrade(semantic: np.ndarray, table: np.ndarray, noise: NoiseParams, rng: np.random.Generator
            ) -> np.ndarray:
    """The noise model of the ``noisy`` source (module docstring) on one frame's instance ids."""
    ids = np.asarray(semantic, np.int64)
    clean = gt_labels(ids, table)
    h, w = ids.shape
    out = np.zeros((h, w), np.int64)
    goal_ids = [int(i) for i in np.unique(ids[clean > 0])]
    for inst in goal_ids:
        cls = int(table[inst])
        missed = rng.random() < noise.miss_rate
        confused = rng.random() < noise.confusion_rate
        if confused:
            others = [c for c in range(1, NUM_CLASSES) if c != cls]
            cls = int(others[rng.integers(len(others))])
        k = int(rng.integers(-noise.boundary_px, noise.boundary_px + 1)) if noise.boundary_px > 0 else 0
        if missed:
            continue
        mask = (ids == inst).astype(np.uint8)
        if k > 0:
            mask = cv2.dilate(mask, _disk(k))
        elif k < 0:
            mask = cv2.erode(mask, _disk(-k))
        out[mask > 0] = cls
    for _ in range(int(rng.poisson(noise.spurious_rate)) if noise.spurious_rate > 0 else 0):
        cx, cy = rng.uniform(0, w), rng.uniform(0, h)
        side = min(h, w)
        a, b = (rng.uniform(*noise.spurious_size) * side for _ in range(2))
        angle = rng.uniform(0, 180)
        cls = int(rng.integers(1, NUM_CLASSES))
        blob = np.zeros((h, w), np.uint8)
        cv2.ellipse(blob, (int(cx), int(cy)), (max(1, int(a)), max(1, int(b))), angle, 0, 360, 1, -1)
        out[(blob > 0) & (out == 0)] = cls
    return out


class NoisySegmenter:
    def __init__(self, categories: dict[int, str], noise: NoiseParams, seed: int):
        self.table = instance_class_table(categories)
        self.noise = noise
        self.seed = seed

    def __call__(self, rgb: np.ndarray, semantic: np.ndarray, index: int) -> np.ndarray:
        rng = np.random.default_rng([self.seed, index])
        return degrade(semantic, self.table, self.noise, rng)


def coco_class_map(categories: list[str]) -> dict[int, int]:
    """Detector label index -> our class id, by COCO class name (see the module docstring)."""
    out: dict[int, int] = {}
    for index, name in enumerate(categories):
        if name in COCO_TO_GOAL:
            out[index] = CLASSES.index(COCO_TO_GOAL[name])
    missing = set(COCO_TO_GOAL) - {categories[i] for i in out}
    if missing:
        raise ValueError(f"the detector's categories lack {sorted(missing)}")
    return out


def coco_categories() -> list[str]:
    """torchvision's 91-entry COCO category names of its detection weights (no download)."""
    from torchvision.models.detection import MaskRCNN_ResNet50_FPN_Weights

    return list(MaskRCNN_ResNet50_FPN_Weights.COCO_V1.meta["categories"])


def build_maskrcnn(params: MaskRCNNParams, load_weights: bool = True):
    """torchvision Mask R-CNN ResNet-50 FPN for the 91 COCO categories, weights from ``params.weights``.

    ``load_weights=False`` leaves it randomly initialised (tests of the plumbing). Never downloads.
    """
    import torch
    from torchvision.models.detection import maskrcnn_resnet50_fpn

    if load_weights:
        path = Path(params.weights)
        if not path.is_file():
            raise FileNotFoundError(
                f"mapping.segmentation.maskrcnn.weights: weights file '{path}' does not exist. The maskrcnn "
                "source needs torchvision's maskrcnn_resnet50_fpn COCO state dict as a local file "
                "(e.g. maskrcnn_resnet50_fpn_coco-bf2d0c1e.pth from torchvision's model zoo, copied there "
                "by hand); nothing is downloaded.")
    model = maskrcnn_resnet50_fpn(weights=None, weights_backbone=None, num_classes=91,
                                  min_size=params.min_size, max_size=params.max_size)
    if load_weights:
        state = torch.load(Path(params.weights), map_location="cpu", weights_only=True)
        if isinstance(state, dict) and "model" in state and isinstance(state["model"], dict):
            state = state["model"]
        try:
            model.load_state_dict(state, strict=True)
        except RuntimeError as error:
            raise ValueError(f"{params.weights}: not a maskrcnn_resnet50_fpn COCO state dict: {error}") from error
    return model.eval()


class MaskRCNNSegmenter:
    def __init__(self, params: MaskRCNNParams, model=None, categories: list[str] | None = None):
        import torch

        self.params = params
        if params.device == "auto":
            self.device = torch.device("cuda" if torch.cuda.is_available() else "cpu")
        else:
            self.device = torch.device(params.device)
        self.model = (model if model is not None else build_maskrcnn(params)).to(self.device).eval()
        self.class_map = coco_class_map(categories if categories is not None else coco_categories())

    def __call__(self, rgb: np.ndarray, semantic: np.ndarray, index: int) -> np.ndarray:
        import torch

        image = torch.from_numpy(np.ascontiguousarray(rgb)).to(self.device).permute(2, 0, 1).float() / 255.0
        with torch.no_grad():
            det = self.model([image])[0]
        return detections_to_labels(det["labels"].cpu().numpy(), det["scores"].cpu().numpy(),
                                    det["masks"].cpu().numpy(), rgb.shape[:2], self.class_map,
                                    self.params.score_threshold, self.params.mask_threshold)


def detections_to_labels(labels: np.ndarray, scores: np.ndarray, masks: np.ndarray,
                         shape: tuple[int, int], class_map: dict[int, int], score_threshold: float,
                         mask_threshold: float) -> np.ndarray:
    """Label image from detections (labels [K], scores [K], masks [K, 1, H, W] probabilities)."""
    out = np.zeros(shape, np.int64)
    keep = [k for k in np.argsort(scores, kind="stable") if scores[k] > score_threshold
            and int(labels[k]) in class_map]
    for k in keep:  # ascending score: the best detection is painted last
        out[masks[k, 0] > mask_threshold] = class_map[int(labels[k])]
    return out


def make_segmenter(params: SegmentationParams, categories: dict[int, str], master_seed: int,
                   maskrcnn_model=None) -> Segmenter:
    """The configured source; ``categories`` is the semantic sensor's id -> category table."""
    if params.source == "gt":
        return GTSegmenter(categories)
    if params.source == "noisy":
        return NoisySegmenter(categories, params.noise, master_seed + params.seed)
    if params.source == "maskrcnn":
        return MaskRCNNSegmenter(params.maskrcnn, model=maskrcnn_model)
    raise ValueError(f"unknown segmentation source {params.source!r}")


def label_colours() -> np.ndarray:
    """uint8 [7, 3] RGB palette of the classes (background dark grey) for figures."""
    return np.array([[40, 40, 40], [230, 25, 75], [60, 180, 75], [255, 225, 25], [0, 130, 200],
                     [245, 130, 48], [145, 30, 180]], np.uint8)
