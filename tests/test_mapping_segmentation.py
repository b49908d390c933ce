"""Segmentation sources of the mapping stage: gt, the seeded noise model, Mask R-CNN plumbing."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch

from steps import config as cfg
from steps.mapping.params import mapping_params
from steps.mapping.segmentation import (CLASSES, COCO_TO_GOAL, MaskRCNNSegmenter, NoisySegmenter, build_maskrcnn,
                                        coco_categories, coco_class_map, degrade, detections_to_labels,
                                        gt_labels, instance_class_table, make_segmenter)
from steps.datasets.iin import GOAL_CATEGORIES

SEGMENTATION = mapping_params(cfg.validate({})).segmentation  # the schema's defaults
CATEGORIES = {1: "floor", 2: "wall", 5: "chair", 6: "sofa", 9: "tv_monitor", 11: "chair"}  # the semantic sensor's id -> category table


def _instances(h=60, w=80) -> np.ndarray:
    ids = np.full((h, w), 2, np.int32)  # wall
    ids[40:] = 1  # floor
    ids[10:30, 10:30] = 5  # a chair
    ids[15:45, 40:70] = 6  # a sofa
    ids[2:8, 60:75] = 9  # a tv
    ids[50:58, 2:12] = 11  # another chair
    return ids


def test_classes_are_background_then_the_goal_categories():
    assert CLASSES == ("background",) + tuple(GOAL_CATEGORIES) == (
        "background", "chair", "sofa", "plant", "bed", "toilet", "tv_monitor")


def test_gt_labels_map_instances_to_goal_classes():
    table = instance_class_table(CATEGORIES)
    labels = gt_labels(_instances(), table)
    assert labels[20, 20] == 1 and labels[30, 50] == 2 and labels[5, 65] == 6 and labels[55, 5] == 1
    assert labels[0, 0] == 0 and labels[59, 30] == 0  # wall, floor -> background
    odd = np.array([[-1, 999]], np.int32)
    assert gt_labels(odd, table).tolist() == [[0, 0]]  # unknown ids -> background


def test_noisy_source_is_seeded_per_frame():
    seg = NoisySegmenter(CATEGORIES, SEGMENTATION.noise, seed=3)
    ids = _instances()
    a, b = seg(None, ids, 4), seg(None, ids, 4)
    assert np.array_equal(a, b)
    assert a.dtype == np.int64 and a.min() >= 0 and a.max() < len(CLASSES)
    outs = [seg(None, ids, i) for i in range(20)]
    assert any(not np.array_equal(outs[0], o) for o in outs[1:])
    assert np.mean([np.mean(o == gt_labels(ids, seg.table)) for o in outs]) > 0.8  # mostly right


def test_noise_model_components():
    ids = _instances()
    table = instance_class_table(CATEGORIES)
    clean = gt_labels(ids, table)
    rng = lambda: np.random.default_rng(0)  # noqa: E731
    quiet = dataclasses.replace(SEGMENTATION.noise, boundary_px=0, miss_rate=0.0, spurious_rate=0.0, confusion_rate=0.0)
    assert np.array_equal(degrade(ids, table, quiet, rng()), clean)
    missed = degrade(ids, table, dataclasses.replace(quiet, miss_rate=1.0), rng())
    assert not missed.any()
    confused = degrade(ids, table, dataclasses.replace(quiet, confusion_rate=1.0), rng())
    objects = clean > 0
    assert (confused[objects] > 0).all() and not (confused[objects] == clean[objects]).any()
    assert not confused[~objects].any()
    grown = [degrade(ids, table, dataclasses.replace(quiet, boundary_px=3), np.random.default_rng(s)) for s in range(8)]
    areas = [int((g > 0).sum()) for g in grown]
    assert min(areas) < int(objects.sum()) < max(areas)  # some instances eroded, some dilated
    spurious = degrade(ids, table, dataclasses.replace(quiet, spurious_rate=5.0), rng())
    assert np.array_equal(spurious[objects], clean[objects])  # blobs only paint background
    assert (spurious[~objects] > 0).any()


def test_coco_names_map_to_our_classes():
    cats = coco_categories()
    assert len(cats) == 91
    mapping = coco_class_map(cats)
    # torchvision's model outputs 91-index COCO category ids (not the contiguous 80-class ids)
    assert {cats[i]: CLASSES[c] for i, c in mapping.items()} == COCO_TO_GOAL
    assert {i: CLASSES[c] for i, c in mapping.items()} == {62: "chair", 63: "sofa", 64: "plant", 65: "bed",
                                                           70: "toilet", 72: "tv_monitor"}
    with pytest.raises(ValueError, match="lack"):
        coco_class_map(["__background__", "chair"])


def test_detections_paint_by_score():
    masks = np.zeros((3, 1, 10, 10), np.float32)
    masks[0, 0, :5] = 0.9  # chair (62), score 0.7
    masks[1, 0, 3:8] = 0.9  # couch (63), score 0.9: wins the overlap
    masks[2, 0, 8:] = 0.9  # toilet (70), score 0.5: below the threshold
    out = detections_to_labels(np.array([62, 63, 70]), np.array([0.7, 0.9, 0.5]), masks, (10, 10),
                               coco_class_map(coco_categories()), 0.6, 0.5)
    assert (out[:3] == 1).all() and (out[3:8] == 2).all() and (out[8:] == 0).all()


def test_maskrcnn_plumbing_with_random_weights(tmp_path):
    params = dataclasses.replace(SEGMENTATION.maskrcnn, weights=str(tmp_path / "missing.pth"), min_size=64, max_size=96, device="cpu")
    with pytest.raises(FileNotFoundError, match="missing.pth.*does not exist"):
        make_segmenter(dataclasses.replace(SEGMENTATION, source="maskrcnn", maskrcnn=params), CATEGORIES, 0)
    torch.manual_seed(0)
    model = build_maskrcnn(params, load_weights=False)  # weights=None, weights_backbone=None: no download
    path = tmp_path / "maskrcnn.pth"
    torch.save(model.state_dict(), path)
    params = dataclasses.replace(params, weights=str(path), score_threshold=0.0)
    seg = make_segmenter(dataclasses.replace(SEGMENTATION, source="maskrcnn", maskrcnn=params), CATEGORIES, 0)
    assert isinstance(seg, MaskRCNNSegmenter)
    rgb = np.random.default_rng(0).integers(0, 256, (64, 48, 3), dtype=np.uint8)
    labels = seg(rgb, np.zeros((64, 48), np.int32), 0)
    assert labels.shape == (64, 48) and labels.dtype == np.int64
    assert labels.min() >= 0 and labels.max() < len(CLASSES)
    torch.save({"not": torch.zeros(1)}, path)
    with pytest.raises(ValueError, match="not a maskrcnn_resnet50_fpn COCO state dict"):
        build_maskrcnn(params)
