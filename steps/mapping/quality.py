"""Rendering quality of a map on frames: a per-frame table (CSV) and a figure of renders (PNG).

Per frame, at the mapping resolution:
- ``psnr``: dB over pixels with valid sensor depth (the pixels a map of a depth sensor with a
  5 m range can represent); ``psnr_full``: dB over the whole image; renders are clamped to [0, 1].
- ``ssim``: mean SSIM map over valid-depth pixels; ``ssim_full``: over the whole image.
- ``depth_l1``: mean |D^ - D| in metres over valid-depth pixels (D^ the rendered depth).
- ``semantic_accuracy``: fraction of valid-depth pixels whose rendered label (argmax of the
  composited class scores where the silhouette is >= 0.5, else background) equals the semantic
  sensor's class (ground truth, whatever the segmentation source); ``label_agreement``: the same
  against the labels of the configured segmentation source; ``goal_iou``: mean IoU over the goal
  classes present in the ground truth or the render of that frame (NaN if none).
- ``coverage``: fraction of valid-depth pixels with rendered silhouette >= 0.5.
Rows: one per frame with ``set`` = heldout or train, then ``heldout_mean`` and ``train_mean`` (the
means of the columns; ``goal_iou`` there is the IoU of the pooled confusion matrix).
"""

from __future__ import annotations

import csv
import math
import os
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import torch
from torch import Tensor

from ..raster import RasterSettings, label_image
from .construct import View, rows_in_view
from .frames import FrameData
from .gaussians import render_rows
from .losses import masked_mean, psnr, ssim_map
from .segmentation import label_colours

COLUMNS = ("set", "frame", "step", "psnr", "psnr_full", "ssim", "ssim_full", "depth_l1",
           "semantic_accuracy", "label_agreement", "goal_iou", "coverage")


@dataclass
class Render:
    colour: Tensor  # [H, W, 3]
    depth: Tensor  # [H, W]
    silhouette: Tensor  # [H, W]
    labels: Tensor  # [H, W] int64


def render_frame(data: Tensor, frame: FrameData, view: View, settings: RasterSettings) -> Render:
    """Render packed rows [N, 8 + C] at ``frame``'s pose (culled to the view first)."""
    with torch.no_grad():
        rows = rows_in_view(data, frame.w2c, view.intrinsics, view.width, view.height, settings.near,
                            settings.cutoff_sigma)
        out = render_rows(data[rows], view.camera(frame), settings, semantics=True)
        labels = label_image(out.semantics, out.silhouette, 0.5, background=0)
    return Render(out.colour, out.depth, out.silhouette, labels)


def frame_metrics(render: Render, frame: FrameData, num_classes: int) -> tuple[dict, np.ndarray]:
    """The table's metrics of one frame and its confusion matrix [C, C] (rows: truth) on valid pixels."""
    valid = frame.valid
    n_valid = int(valid.sum())
    row = {
        "psnr": psnr(render.colour, frame.rgb, valid) if n_valid else float("nan"),
        "psnr_full": psnr(render.colour, frame.rgb),
        "ssim": float(masked_mean(ssim_map(render.colour.clamp(0, 1), frame.rgb), valid)) if n_valid else float("nan"),
        "ssim_full": float(ssim_map(render.colour.clamp(0, 1), frame.rgb).mean()),
        "depth_l1": float(masked_mean((render.depth - frame.depth).abs(), valid)) if n_valid else float("nan"),
    }
    truth = frame.gt_labels[valid].cpu().numpy()
    pred = render.labels[valid].cpu().numpy()
    source = frame.labels[valid].cpu().numpy()
    confusion = np.bincount(truth * num_classes + pred, minlength=num_classes**2).reshape(num_classes, num_classes)
    row["semantic_accuracy"] = float((truth == pred).mean()) if n_valid else float("nan")
    row["label_agreement"] = float((source == pred).mean()) if n_valid else float("nan")
    row["goal_iou"] = goal_iou(confusion)
    row["coverage"] = float((render.silhouette[valid] >= 0.5).float().mean()) if n_valid else float("nan")
    return row, confusion


def goal_iou(confusion: np.ndarray) -> float:
    """Mean IoU over goal classes (1..C-1) present in the truth or the prediction; NaN if none."""
    ious = []
    for c in range(1, confusion.shape[0]):
        inter = confusion[c, c]
        union = confusion[c, :].sum() + confusion[:, c].sum() - inter
        if union > 0:
            ious.append(inter / union)
    return float(np.mean(ious)) if ious else float("nan")


def evaluate(data: Tensor, frames: list[FrameData], view: View, settings: RasterSettings,
             num_classes: int, set_name: str) -> tuple[list[dict], dict]:
    """Rows of the table for ``frames`` and their summary row."""
    rows = []
    pooled = np.zeros((num_classes, num_classes), np.int64)
    for frame in frames:
        render = render_frame(data, frame, view, settings)
        metrics, confusion = frame_metrics(render, frame, num_classes)
        pooled += confusion
        rows.append({"set": set_name, "frame": frame.index, "step": frame.step, **metrics})
    summary: dict = {"set": f"{set_name}_mean", "frame": "", "step": ""}
    for key in COLUMNS[3:]:
        values = [r[key] for r in rows if not math.isnan(r[key])]
        summary[key] = float(np.mean(values)) if values else float("nan")
    summary["goal_iou"] = goal_iou(pooled)
    return rows, summary


def write_table(path: Path, rows: list[dict]) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=COLUMNS)
        writer.writeheader()
        for row in rows:
            writer.writerow({k: (f"{v:.5f}" if isinstance(v, float) else v) for k, v in row.items()})
    os.replace(tmp, path)


def read_table(path: Path) -> list[dict]:
    with open(path) as f:
        return list(csv.DictReader(f))


def _depth_tile(depth: np.ndarray, valid: np.ndarray | None, depth_max: float) -> np.ndarray:
    d = np.clip(depth / depth_max, 0, 1)
    tile = cv2.applyColorMap((255 * (1 - d)).astype(np.uint8), cv2.COLORMAP_VIRIDIS)[..., ::-1]
    if valid is not None:
        tile = np.where(valid[..., None], tile, 0)
    return tile


def figure(path: Path, data: Tensor, frames: list[FrameData], view: View, settings: RasterSettings,
           title: str, depth_max: float = 5.0, zoom: int = 2) -> None:
    """PNG: one row per frame: GT colour | render | GT depth | rendered depth | GT labels | rendered labels."""
    palette = label_colours()
    rows = []
    for frame in frames:
        r = render_frame(data, frame, view, settings)
        valid = frame.valid.cpu().numpy()
        tiles = [
            (frame.rgb.cpu().numpy() * 255).astype(np.uint8),
            (r.colour.clamp(0, 1).cpu().numpy() * 255).astype(np.uint8),
            _depth_tile(frame.depth.cpu().numpy(), valid, depth_max),
            _depth_tile(r.depth.cpu().numpy(), (r.silhouette >= 0.5).cpu().numpy(), depth_max),
            palette[frame.gt_labels.cpu().numpy()],
            palette[r.labels.cpu().numpy()],
        ]
        tiles = [cv2.resize(np.ascontiguousarray(t), None, fx=zoom, fy=zoom, interpolation=cv2.INTER_NEAREST)
                 for t in tiles]
        row = np.concatenate(tiles, axis=1)
        p = psnr(r.colour, frame.rgb, frame.valid)
        cv2.putText(row, f"frame {frame.index}  PSNR {p:.1f} dB", (4, 14), cv2.FONT_HERSHEY_SIMPLEX, 0.4,
                    (255, 255, 255), 1, cv2.LINE_AA)
        rows.append(row)
    if not rows:
        rows = [np.zeros((view.height * zoom, 6 * view.width * zoom, 3), np.uint8)]
    grid = np.concatenate(rows, axis=0)
    header = np.zeros((22, grid.shape[1], 3), np.uint8)
    labels = "GT colour | render | GT depth | render depth | GT labels | render labels"
    cv2.putText(header, f"{title}   {labels}", (4, 15), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (255, 255, 255), 1,
                cv2.LINE_AA)
    image = np.concatenate([header, grid], axis=0)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.stem + ".tmp.png")
    cv2.imwrite(str(tmp), image[..., ::-1])
    os.replace(tmp, path)
