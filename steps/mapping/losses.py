"""Losses of Semantic Gaussian updating and the image metrics of the quality table.

    L = w_c [a L1(I^, I) + (1 - a)(1 - SSIM(I^, I))] + w_d L1(D^, D) + w_s CE(C^, C)

colour terms average over ``colour_mask`` pixels, depth over valid depth pixels, the cross-entropy
over valid depth pixels where the rendered silhouette is at least 0.5 (class probabilities there are
the composited softmax scores divided by their sum).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import Tensor

SSIM_WINDOW = 11
SSIM_SIGMA = 1.5
SSIM_C1 = 0.01**2
SSIM_C2 = 0.03**2


def _gaussian_window(size: int, sigma: float, device, dtype) -> Tensor:
    x = torch.arange(size, device=device, dtype=dtype) - (size - 1) / 2
    g = torch.exp(-(x**2) / (2 * sigma**2))
    return g / g.sum()


def ssim_map(a: Tensor, b: Tensor) -> Tensor:
    """Per-pixel SSIM [H, W] (mean over channels) of images [H, W, 3]; 11x11 Gaussian window, sigma 1.5,
    zero padding (as 3DGS / SplaTAM). The five blurred moments go through one separable grouped conv."""
    x = a.permute(2, 0, 1)
    y = b.permute(2, 0, 1)
    c = x.shape[0]
    stack = torch.cat([x, y, x * x, y * y, x * y], dim=0)[None]  # [1, 5C, H, W]
    g = _gaussian_window(SSIM_WINDOW, SSIM_SIGMA, a.device, a.dtype)
    pad = SSIM_WINDOW // 2
    stack = F.conv2d(stack, g.view(1, 1, 1, -1).expand(5 * c, 1, 1, -1), padding=(0, pad), groups=5 * c)
    stack = F.conv2d(stack, g.view(1, 1, -1, 1).expand(5 * c, 1, -1, 1), padding=(pad, 0), groups=5 * c)
    mu_x, mu_y, exx, eyy, exy = stack[0].split(c)
    sxx = exx - mu_x**2
    syy = eyy - mu_y**2
    sxy = exy - mu_x * mu_y
    num = (2 * mu_x * mu_y + SSIM_C1) * (2 * sxy + SSIM_C2)
    den = (mu_x**2 + mu_y**2 + SSIM_C1) * (sxx + syy + SSIM_C2)
    return (num / den).mean(dim=0)


def masked_mean(values: Tensor, mask: Tensor | None) -> Tensor:
    if mask is None:
        return values.mean()
    m = mask.to(values.dtype)
    while m.dim() < values.dim():
        m = m[..., None]
    m = m.expand_as(values)
    return (values * m).sum() / m.sum().clamp_min(1.0)


def semantic_cross_entropy(semantics: Tensor, labels: Tensor, mask: Tensor, eps: float = 1e-6) -> Tensor:
    """Mean -log p(label) over ``mask`` pixels; p = composited class scores normalised by their sum.

    semantics [H, W, C], labels [H, W] int64, mask [H, W] bool."""
    total = semantics.sum(dim=-1, keepdim=True).clamp_min(eps)
    p = semantics / total
    picked = p.gather(-1, labels[..., None])[..., 0]
    return masked_mean(-torch.log(picked.clamp_min(eps)), mask)


@dataclass
class LossTerms:
    total: Tensor
    colour_l1: Tensor
    ssim: Tensor
    depth_l1: Tensor
    semantic: Tensor

    def as_floats(self) -> dict[str, float]:
        return {k: float(getattr(self, k).detach()) for k in ("total", "colour_l1", "ssim", "depth_l1", "semantic")}


def mapping_loss(colour: Tensor, depth: Tensor, silhouette: Tensor, semantics: Tensor | None,
                 gt_rgb: Tensor, gt_depth: Tensor, valid: Tensor, labels: Tensor,
                 w_colour: float, l1_share: float, w_depth: float, w_semantic: float,
                 colour_mask_valid_only: bool) -> LossTerms:
    """The update loss of one rendered view (shapes: images [H, W, 3], maps [H, W])."""
    cmask = valid if colour_mask_valid_only else None
    l1 = masked_mean((colour - gt_rgb).abs(), cmask)
    ssim = masked_mean(ssim_map(colour, gt_rgb), cmask)
    d1 = masked_mean((depth - gt_depth).abs(), valid)
    total = w_colour * (l1_share * l1 + (1 - l1_share) * (1 - ssim)) + w_depth * d1
    if semantics is not None and w_semantic > 0:
        ce = semantic_cross_entropy(semantics, labels, valid & (silhouette.detach() >= 0.5))
        total = total + w_semantic * ce
    else:
        ce = torch.zeros((), dtype=total.dtype, device=total.device)
    return LossTerms(total, l1, ssim, d1, ce)


def psnr(a: Tensor, b: Tensor, mask: Tensor | None = None) -> float:
    """PSNR in dB of images in [0, 1] (``a`` is clamped to [0, 1]) over ``mask`` pixels (all if None)."""
    mse = float(masked_mean((a.clamp(0, 1) - b) ** 2, mask))
    return float("inf") if mse == 0 else -10.0 * math.log10(mse)
