"""The mapping stage as a function: observations HDF5 -> checkpoint, PLY, quality table and figure.

It reads the observation store only: frames, poses, intrinsics and the semantic sensor's id ->
category table (for the ``gt`` and ``noisy`` segmentation sources)."""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from ..atomic import write_json
from ..explore.store import ObservationReader
from .checkpoint import save_checkpoint
from .construct import View, construct
from .frames import load_frames, scaled_intrinsics, split_frames
from .gaussians import COLOURS, LOG_RADII, LOGIT_OPACITIES, MEANS
from .params import MappingParams, params_dict
from .ply import write_ply
from .quality import evaluate, figure, write_table
from .segmentation import CLASSES, NUM_CLASSES, GTSegmenter, make_segmenter

log = logging.getLogger("steps.mapping")


@dataclass
class Outputs:
    checkpoint: Path
    ply: Path | None = None
    quality_csv: Path | None = None
    quality_png: Path | None = None
    stats_json: Path | None = None


def resolve_device(name: str) -> torch.device:
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if name == "cuda" and not torch.cuda.is_available():
        raise ValueError("mapping.device is cuda but CUDA is not available")
    return torch.device(name)


def _evenly(items: list, n: int) -> list:
    if n <= 0 or not items:
        return []
    if len(items) <= n:
        return list(items)
    return [items[int(i)] for i in np.linspace(0, len(items) - 1, n).round().astype(int)]


def build_map(observations: Path, params: MappingParams, outputs: Outputs,
              stage_config: dict | None = None, master_seed: int = 0, progress: bool = True,
              maskrcnn_model=None) -> dict:
    """Run the stage; returns the stats dict (also written to ``outputs.stats_json``)."""
    t_start = time.perf_counter()
    device = resolve_device(params.device)
    seed = master_seed + params.seed
    with ObservationReader(observations) as reader:
        categories = reader.semantic_categories()
        gt = GTSegmenter(categories)
        segment = gt if params.segmentation.source == "gt" else make_segmenter(
            params.segmentation, categories, master_seed, maskrcnn_model=maskrcnn_model)
        n = len(reader) if params.max_frames <= 0 else min(len(reader), params.max_frames)
        if n == 0:
            raise ValueError(f"{observations}: no frames")
        s = params.downsample
        width, height = reader.width // s, reader.height // s
        view = View(torch.from_numpy(scaled_intrinsics(reader.intrinsics, s)).float().to(device), width, height)
        frames = load_frames(reader, list(range(n)), s, segment, gt, device)
        scene = str(reader.attribute("scene")) if "scene" in reader.file.attrs else ""
        split = str(reader.attribute("split")) if "split" in reader.file.attrs else ""
        depth_max = float(reader.attribute("depth_max")) if "depth_max" in reader.file.attrs else 5.0
    keyframes, heldout, coverage = split_frames(frames, params.holdout_every, params.keyframe_every,
                                                params.holdout_min_coverage, view.intrinsics,
                                                params.min_valid_fraction, params.holdout_min_valid)
    if not keyframes:
        raise ValueError(f"{observations}: no frame has enough valid depth to fit (mapping.min_valid_fraction)")
    train_eval = _evenly([i for i in sorted(frames) if i not in set(heldout)], params.eval_train_frames)
    t_loaded = time.perf_counter()
    log.info("%s: %d frames loaded at %dx%d (%d keyframes, %d held out) in %.1f s on %s",
             observations, len(frames), width, height, len(keyframes), len(heldout), t_loaded - t_start, device)

    mapper = construct(frames, keyframes, view, params, NUM_CLASSES, seed, device, progress=progress)
    gmap = mapper.gmap
    t_built = time.perf_counter()

    held_rows, held_summary = evaluate(gmap.data, [frames[i] for i in heldout], view, mapper.settings,
                                       NUM_CLASSES, "heldout")
    train_rows, train_summary = evaluate(gmap.data, [frames[i] for i in train_eval], view, mapper.settings,
                                         NUM_CLASSES, "train")
    t_eval = time.perf_counter()
    stats = {
        "scene": scene,
        "split": split,
        "device": str(device),
        "resolution": [width, height],
        "frames": len(frames),
        "keyframes": len(keyframes),
        "heldout_frames": len(heldout),
        **mapper.stats.summary(),
        "seconds_load": round(t_loaded - t_start, 2),
        "seconds_evaluate": round(t_eval - t_built, 2),
        "heldout": {k: v for k, v in held_summary.items() if k not in ("set", "frame", "step")},
        "train": {k: v for k, v in train_summary.items() if k not in ("set", "frame", "step")},
        "class_counts": {c: int(n) for c, n in zip(CLASSES, torch.bincount(gmap.labels().cpu(), minlength=NUM_CLASSES).tolist())},
    }
    meta = {
        "camera": {"intrinsics": view.intrinsics.cpu().tolist(), "width": width, "height": height, "downsample": s},
        "frames": {"keyframes": keyframes, "heldout": heldout,
                   "holdout_candidates": {str(k): v for k, v in coverage.items()}},
        "scene": scene,
        "split": split,
        "observations": str(observations),
        "config": stage_config or {},
        "params": params_dict(params),
        "stats": stats,
    }
    save_checkpoint(outputs.checkpoint, gmap, list(CLASSES), meta)
    if outputs.ply is not None:
        d = gmap.data.detach().cpu().numpy()
        write_ply(outputs.ply, d[:, MEANS], d[:, LOG_RADII], d[:, LOGIT_OPACITIES], d[:, COLOURS])
    if outputs.quality_csv is not None:
        write_table(outputs.quality_csv, held_rows + [held_summary] + train_rows + [train_summary])
    if outputs.quality_png is not None:
        shown = _evenly(heldout, params.figure_frames)
        figure(outputs.quality_png, gmap.data, [frames[i] for i in shown], view, mapper.settings,
               f"{scene} held-out", depth_max=depth_max)
    stats["seconds_wall"] = round(time.perf_counter() - t_start, 2)
    if outputs.stats_json is not None:
        write_json(outputs.stats_json, stats)
    log.info("held-out: PSNR %.2f dB (full image %.2f), SSIM %.3f, depth L1 %.4f m, semantic accuracy %.3f; "
             "%d Gaussians; %.2f s per keyframe; %.2f min in all",
             held_summary["psnr"], held_summary["psnr_full"], held_summary["ssim"], held_summary["depth_l1"],
             held_summary["semantic_accuracy"], len(gmap), stats["seconds_per_keyframe_mean"],
             stats["seconds_wall"] / 60)
    return stats
