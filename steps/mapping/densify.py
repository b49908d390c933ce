"""Gaussian densification: add Gaussians where the current map does not explain a new frame.

The paper's mask (after SplaTAM), over pixels with valid sensor depth D:

    M = (S^ < silhouette_threshold) OR ((D < D^) AND |D - D^| > depth_error_factor * MDE)

with S^, D^ the silhouette and depth rendered from the map before this frame, and MDE the median of
|D - D^| over the valid pixels (SplaTAM takes the median over all pixels, invalid ones counted as 0;
we leave them out). Deviation: the threshold of the second term is min(factor * MDE,
``depth_error_cap``). SplaTAM's frames are 1/30 s apart; exploration frames are kept only after
0.4 m or 50 degrees of motion, and a frame that sees mostly new surfaces in front of old ones (a
new room through a doorway, the other side of a wall) has a median error so large that
50 x MDE exceeds every error, so nothing would be added and the update would drag distant
Gaussians over the new surfaces. ``depth_error_cap = inf`` gives the paper's mask.

With ``pixel_stride`` s > 1 only mask pixels on the grid (s i + s // 2, s j + s // 2) spawn a Gaussian, with s times the radius.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import Tensor

from ..raster import Camera, RasterSettings
from .frames import FrameData
from .gaussians import GaussianMap, pixels_to_gaussians, render_rows
from .params import DensifyParams


def densify_mask(
    silhouette: Tensor,  # [H, W] rendered S^
    rendered_depth: Tensor,  # [H, W] rendered D^, metres
    depth: Tensor,  # [H, W] sensor D, metres
    valid: Tensor,  # [H, W] bool, trustworthy sensor depth
    silhouette_threshold: float = 0.5,
    depth_error_factor: float = 50.0,
    depth_error_cap: float = float("inf"),
) -> Tensor:  # [H, W] bool
    error = (depth - rendered_depth).abs()
    if bool(valid.any()):
        mde = error[valid].median()
    else:
        mde = torch.zeros((), dtype=error.dtype, device=error.device)
    sparse = silhouette < silhouette_threshold
    threshold = torch.clamp(depth_error_factor * mde, max=depth_error_cap)
    behind = (depth < rendered_depth) & (error > threshold)
    return valid & (sparse | behind)


def stride_mask(mask: Tensor, stride: int) -> Tensor:
    """``mask`` restricted to the pixel grid (stride i + stride // 2, stride j + stride // 2)."""
    if stride == 1:
        return mask
    grid = torch.zeros_like(mask)
    o = stride // 2
    grid[o::stride, o::stride] = True
    return mask & grid


@dataclass
class DensifyResult:
    mask: Tensor  # [H, W] bool, the paper's M
    added: int  # Gaussians appended


def densify(gmap: GaussianMap, frame: FrameData, intrinsics: Tensor, width: int, height: int,
            params: DensifyParams, settings: RasterSettings) -> DensifyResult:
    """Render ``gmap`` at ``frame``'s pose, compute M and append one Gaussian per (strided) M pixel."""
    if len(gmap) > 0:
        with torch.no_grad():
            out = render_rows(gmap.data, Camera(intrinsics, frame.w2c, width, height), settings,
                              semantics=False)
        silhouette, rendered_depth = out.silhouette, out.depth
    else:
        silhouette = torch.zeros_like(frame.depth)
        rendered_depth = torch.zeros_like(frame.depth)
    mask = densify_mask(silhouette, rendered_depth, frame.depth, frame.valid,
                        params.silhouette_threshold, params.depth_error_factor, params.depth_error_cap)
    spawn = stride_mask(mask, params.pixel_stride)
    rows = pixels_to_gaussians(frame.rgb, frame.depth, frame.labels, spawn, intrinsics, frame.w2c,
                               gmap.num_classes, params.init_opacity, params.init_label_logit,
                               radius_scale=float(params.pixel_stride))
    gmap.append(rows, frame.index)
    return DensifyResult(mask, int(rows.shape[0]))
