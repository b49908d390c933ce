"""Frames of the observation store at the mapping resolution, with labels and OpenCV poses.

Downsampling by an integer factor s (``mapping.downsample``): mapping pixel (i, j) covers sensor
pixels [s i, s i + s) x [s j, s j + s); its colour is the block mean, its depth and labels are the
sensor values at the block's centre pixel (s i + s // 2, s j + s // 2) (no mixing across depth
edges). Intrinsics scale exactly: K_map = diag(1/s, 1/s, 1) K. Depth at the clip bounds is invalid:
valid = depth_min + 1e-3 < D < depth_max - 1e-3; invalid pixels hold depth 0.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np
import torch
from torch import Tensor

from ..explore.store import ObservationReader
from ..geometry import c2w_habitat_to_w2c_opencv

DEPTH_BOUND_EPS = 1e-3  # metres; depth this close to the sensor's clip bounds is not trusted


@dataclass
class FrameData:
    index: int  # frame index in the observation store
    step: int  # exploration step it was taken at
    rgb: Tensor  # [H, W, 3] float32 in [0, 1]
    depth: Tensor  # [H, W] float32 metres, 0 where invalid
    valid: Tensor  # [H, W] bool, trustworthy depth
    labels: Tensor  # [H, W] int64 in 0..6 from the configured segmentation source
    gt_labels: Tensor  # [H, W] int64 in 0..6 from the semantic sensor (evaluation only)
    w2c: Tensor  # [4, 4] float32 world-to-camera, OpenCV axes
    c2w: np.ndarray  # [4, 4] float64 camera-to-world, habitat camera (as stored)


def block_mean(image: np.ndarray, s: int) -> np.ndarray:
    """[H, W, ...] -> [H // s, W // s, ...] means of s x s blocks (the remainder is cropped)."""
    if s == 1:
        return image.astype(np.float32)
    h, w = image.shape[0] // s, image.shape[1] // s
    crop = image[: h * s, : w * s].astype(np.float32)
    return crop.reshape(h, s, w, s, *image.shape[2:]).mean(axis=(1, 3))


def block_centre(image: np.ndarray, s: int) -> np.ndarray:
    """[H, W, ...] -> [H // s, W // s, ...] sample at each block's centre pixel."""
    if s == 1:
        return image
    h, w = image.shape[0] // s, image.shape[1] // s
    return image[s // 2: h * s: s, s // 2: w * s: s]


def scaled_intrinsics(k: np.ndarray, s: int) -> np.ndarray:
    out = np.asarray(k, np.float64).copy()
    out[:2] /= s
    return out


def valid_depth(depth: np.ndarray, depth_min: float, depth_max: float) -> np.ndarray:
    return np.isfinite(depth) & (depth > depth_min + DEPTH_BOUND_EPS) & (depth < depth_max - DEPTH_BOUND_EPS)


def prepare_frame(index: int, step: int, rgb: np.ndarray, depth: np.ndarray, labels: np.ndarray,
                  gt_labels: np.ndarray, c2w: np.ndarray, s: int, depth_min: float, depth_max: float,
                  device: torch.device) -> FrameData:
    """One sensor frame (full resolution) -> FrameData at 1/s resolution."""
    d = block_centre(np.asarray(depth, np.float32), s)
    ok = valid_depth(d, depth_min, depth_max)
    return FrameData(
        index=index,
        step=step,
        rgb=torch.from_numpy(block_mean(rgb, s) / 255.0).float().to(device),
        depth=torch.from_numpy(np.where(ok, d, 0.0).astype(np.float32)).to(device),
        valid=torch.from_numpy(ok).to(device),
        labels=torch.from_numpy(np.ascontiguousarray(block_centre(labels, s)).astype(np.int64)).to(device),
        gt_labels=torch.from_numpy(np.ascontiguousarray(block_centre(gt_labels, s)).astype(np.int64)).to(device),
        w2c=torch.from_numpy(c2w_habitat_to_w2c_opencv(c2w)).float().to(device),
        c2w=np.asarray(c2w, np.float64),
    )


def load_frames(reader: ObservationReader, indices: list[int], s: int,
                segment: Callable[[np.ndarray, np.ndarray, int], np.ndarray],
                gt_segment: Callable[[np.ndarray, np.ndarray, int], np.ndarray],
                device: torch.device, progress: Callable | None = None) -> dict[int, FrameData]:
    """Read, segment (at full resolution) and downsample the frames ``indices``."""
    depth_min = float(reader.attribute("depth_min")) if "depth_min" in reader.file.attrs else 0.0
    depth_max = float(reader.attribute("depth_max")) if "depth_max" in reader.file.attrs else float("inf")
    out: dict[int, FrameData] = {}
    iterator = progress(indices) if progress is not None else indices
    for i in iterator:
        f = reader[i]
        gt = gt_segment(f.rgb, f.semantic, i)
        labels = gt if segment is gt_segment else segment(f.rgb, f.semantic, i)
        out[i] = prepare_frame(i, f.step, f.rgb, f.depth, labels, gt, f.c2w, s, depth_min, depth_max, device)
    return out


def holdout_candidates(n: int, holdout_every: int) -> list[int]:
    """Frames i < n with ``i % holdout_every == holdout_every // 2`` (none if holdout_every is 0)."""
    if holdout_every <= 0:
        return []
    return [i for i in range(n) if i % holdout_every == holdout_every // 2]


def view_coverage(frame: FrameData, others: list[FrameData], intrinsics: Tensor, n_pixels: int = 1000,
                  rel_tol: float = 0.05, seed: int = 0) -> float:
    """Fraction of ``frame``'s valid-depth pixels that some frame of ``others`` sees: the point
    projects inside it onto a valid depth within ``rel_tol`` (relative) of the point's depth there.
    ``n_pixels`` random pixels (seeded) are tested."""
    v, u = torch.nonzero(frame.valid, as_tuple=True)
    if v.numel() == 0 or not others:
        return 0.0
    g = torch.Generator().manual_seed(seed)
    pick = torch.randperm(v.numel(), generator=g)[:n_pixels].to(v.device)
    v, u = v[pick], u[pick]
    k = intrinsics.to(frame.depth)
    z = frame.depth[v, u]
    cam = torch.stack([(u + 0.5 - k[0, 2]) / k[0, 0] * z, (v + 0.5 - k[1, 2]) / k[1, 1] * z, z], dim=1)
    c2w = torch.linalg.inv(frame.w2c.double()).to(z)
    world = cam @ c2w[:3, :3].T + c2w[:3, 3]
    seen = torch.zeros(z.shape[0], dtype=torch.bool, device=z.device)
    h, w = frame.depth.shape
    for other in others:
        p = world @ other.w2c[:3, :3].T + other.w2c[:3, 3]
        zz = p[:, 2]
        front = zz > 1e-3
        zs = torch.where(front, zz, torch.ones_like(zz))
        uu = torch.floor(k[0, 0] * p[:, 0] / zs + k[0, 2]).long()
        vv = torch.floor(k[1, 1] * p[:, 1] / zs + k[1, 2]).long()
        inside = front & (uu >= 0) & (uu < w) & (vv >= 0) & (vv < h)
        uc, vc = uu.clamp(0, w - 1), vv.clamp(0, h - 1)
        d = other.depth[vc, uc]
        ok = inside & other.valid[vc, uc] & ((d - zz).abs() <= rel_tol * zz)
        seen |= ok
    return float(seen.float().mean())


def split_frames(frames: dict[int, FrameData], holdout_every: int, keyframe_every: int,
                 min_coverage: float, intrinsics: Tensor, min_valid_fraction: float = 0.0,
                 holdout_min_valid: float = 0.0) -> tuple[list[int], list[int], dict[int, dict]]:
    """(keyframes, held-out frames, {candidate: {"valid": share, "coverage": share}}).

    Candidates are :func:`holdout_candidates`. One is held out only if at least
    ``holdout_min_valid`` of its pixels have valid depth (frames facing a wall nearer than the
    sensor's minimum range show Gaussians as blobs wider than the image) and the other (training)
    frames see at least ``min_coverage`` of those pixels (:func:`view_coverage`; a view of a region
    no training frame saw measures exploration, not rendering); otherwise it trains. Every
    ``keyframe_every``-th training frame (the first included) with at least ``min_valid_fraction``
    valid depth pixels is a keyframe (a frame with no valid depth has nothing to fit).
    """
    order = sorted(frames)
    candidates = {order[i] for i in holdout_candidates(len(order), holdout_every)}
    training = [frames[i] for i in order if i not in candidates]
    info: dict[int, dict] = {}
    held = []
    for i in sorted(candidates):
        valid = float(frames[i].valid.float().mean())
        coverage = view_coverage(frames[i], training, intrinsics, seed=i) if valid >= holdout_min_valid else float("nan")
        info[i] = {"valid": round(valid, 4), "coverage": round(coverage, 4)}
        if valid >= holdout_min_valid and coverage >= min_coverage:
            held.append(i)
    held_set = set(held)
    train = [i for i in order if i not in held_set]
    keyframes = [i for i in train[::keyframe_every] if float(frames[i].valid.float().mean()) >= min_valid_fraction]
    return keyframes, held, info
