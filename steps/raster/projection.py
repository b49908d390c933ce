"""Projection of isotropic 3D Gaussians to 2D splats (PyTorch, differentiable, any device).

Every backend shares this step, so the backends differ only in how they composite splats:

    p = E mu (world to OpenCV camera),  z = p_z,
    mu2d = (K p / z)[:2],   r2d = f r / z   with f = (f_x + f_y) / 2,
    opacity = sigmoid(logit),   features = [colour (3), z (1), softmax(semantic logits) (C)].

The depth is carried as a feature so that the depth image is sum_i T_i a_i z_i; colours are used
as given (no activation), as in SplaTAM.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import Tensor

from .types import Camera, RasterSettings

COLOUR_SLICE = slice(0, 3)
DEPTH_CHANNEL = 3
SEMANTIC_START = 4


@dataclass(frozen=True)
class Splats:
    """Projected Gaussians of one camera; rows are the input Gaussians, culled ones included."""

    means2d: Tensor  # [N, 2], pixels
    radii2d: Tensor  # [N], pixels
    opacities: Tensor  # [N], in (0, 1)
    depths: Tensor  # [N], metres (camera z); z <= near marks a culled Gaussian
    features: Tensor  # [N, 4 + C]: colour, depth, class probabilities


def project(
    means: Tensor,  # [N, 3], world, metres
    log_radii: Tensor,  # [N] or [N, 1], log metres
    logit_opacities: Tensor,  # [N] or [N, 1]
    colours: Tensor,  # [N, 3]
    semantic_logits: Tensor | None,  # [N, C] or None
    camera: Camera,  # unbatched
    settings: RasterSettings,
) -> Splats:
    """Project Gaussians into one camera (see the module docstring for the formulas)."""
    n = means.shape[0]
    k = camera.intrinsics.to(means)
    e = camera.world_to_camera.to(means)
    # Written out per component, in the operation order of the Numba kernel, so that both round
    # identically (a matmul would not): the backends then see bitwise equal centres and depths
    # (radii and opacities may differ in the last bit: the Numba path has its own float32 exp).
    x, y, z_w = means[:, 0], means[:, 1], means[:, 2]
    p0 = e[0, 0] * x + e[0, 1] * y + e[0, 2] * z_w + e[0, 3]
    p1 = e[1, 0] * x + e[1, 1] * y + e[1, 2] * z_w + e[1, 3]
    z = e[2, 0] * x + e[2, 1] * y + e[2, 2] * z_w + e[2, 3]
    in_front = z > settings.near
    z_safe = torch.where(in_front, z, torch.ones_like(z))  # keeps gradients finite for culled ones
    xn = p0 / z_safe
    yn = p1 / z_safe
    u = k[0, 0] * xn + k[0, 1] * yn + k[0, 2]
    v = k[1, 1] * yn + k[1, 2]
    focal = 0.5 * (k[0, 0] + k[1, 1])
    radii2d = focal * torch.exp(log_radii.reshape(n)) / z_safe
    opacities = torch.sigmoid(logit_opacities.reshape(n))
    parts = [colours, z[:, None]]
    if semantic_logits is not None and semantic_logits.shape[-1] > 0:
        parts.append(torch.softmax(semantic_logits, dim=-1))
    features = torch.cat(parts, dim=1)
    return Splats(torch.stack([u, v], dim=1), radii2d, opacities, z, features)
