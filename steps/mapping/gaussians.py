"""The Semantic Gaussian parameter container and new Gaussians from pixels.

All per-Gaussian parameters live in one packed tensor ``data`` [N, 8 + C] so that an optimisation
step can gather the rows one view sees, differentiate them (as one small leaf per parameter,
:class:`RowLeaves`) and scatter the Adam update back (:mod:`steps.mapping.optim`). Columns:

    0:3  means            world frame (habitat: +y up), metres
    3:6  colours          RGB, used as given by the rasterizer (no activation), ~[0, 1]
    6    log_radii        radius = exp(log_radii), metres (isotropic standard deviation)
    7    logit_opacities  opacity = sigmoid(logit)
    8:   semantic_logits  [C] class scores; softmax gives class probabilities, argmax the label
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
from torch import Tensor

from ..raster import Camera, RasterSettings, RenderOutput, rasterize

MEANS = slice(0, 3)
COLOURS = slice(3, 6)
LOG_RADII = 6
LOGIT_OPACITIES = 7
BASE_COLUMNS = 8  # columns before the semantic logits
SEMANTIC_LOGITS = slice(BASE_COLUMNS, None)


@dataclass
class GaussianMap:
    data: Tensor  # [N, 8 + C] packed parameters (see the module docstring)
    frame_index: Tensor  # [N] int64, the observation-store frame each Gaussian was initialised from
    num_classes: int

    @staticmethod
    def empty(num_classes: int, device: torch.device | str = "cpu") -> "GaussianMap":
        return GaussianMap(torch.zeros((0, BASE_COLUMNS + num_classes), device=device),
                           torch.zeros(0, dtype=torch.long, device=device), num_classes)

    def __len__(self) -> int:
        return int(self.data.shape[0])

    @property
    def means(self) -> Tensor:  # [N, 3]
        return self.data[:, MEANS]

    @property
    def colours(self) -> Tensor:  # [N, 3]
        return self.data[:, COLOURS]

    @property
    def log_radii(self) -> Tensor:  # [N]
        return self.data[:, LOG_RADII]

    @property
    def logit_opacities(self) -> Tensor:  # [N]
        return self.data[:, LOGIT_OPACITIES]

    @property
    def semantic_logits(self) -> Tensor:  # [N, C]
        return self.data[:, SEMANTIC_LOGITS]

    def labels(self) -> Tensor:  # [N] int64 in 0..C-1
        return self.semantic_logits.argmax(dim=1)

    def class_scores(self) -> Tensor:  # [N, C] softmax probabilities
        return torch.softmax(self.semantic_logits, dim=1)

    def append(self, rows: Tensor, frame_index: int) -> None:
        self.data = torch.cat([self.data, rows.to(self.data)], dim=0)
        self.frame_index = torch.cat([self.frame_index, torch.full((rows.shape[0],), frame_index,
                                                                   dtype=torch.long, device=self.data.device)])


def render_rows(rows: Tensor, camera: Camera, settings: RasterSettings, semantics: bool = True,
                backend: str = "auto") -> RenderOutput:
    """Render packed parameter rows [M, 8 + C] (differentiably when ``rows`` requires grad)."""
    return rasterize(rows[:, MEANS], rows[:, LOG_RADII], rows[:, LOGIT_OPACITIES], rows[:, COLOURS],
                     camera, rows[:, SEMANTIC_LOGITS] if semantics else None, settings, backend)


@dataclass
class RowLeaves:
    """Packed parameter rows [M, 8 + C] as one contiguous leaf tensor per parameter, each
    requiring grad, for an optimisation step: :meth:`render` draws them and :meth:`packed_grad`
    gives the gradient of the packed rows after ``backward()``.

    Rendering slices of one packed leaf instead costs autograd a zero-filled [M, 8 + C] tensor
    and an addition per slice in the backward (five of them), and the rasterizer a copy of each
    strided slice: about 10 ms per step at 300k rows and 160x120 on the 2-core machine
    (49 against 60 ms per forward+backward); the gradients are bitwise the same."""

    means: Tensor  # [M, 3]
    colours: Tensor  # [M, 3]
    log_radii: Tensor  # [M]
    logit_opacities: Tensor  # [M]
    semantic_logits: Tensor  # [M, C]

    @staticmethod
    def of(rows: Tensor) -> "RowLeaves":
        rows = rows.detach()
        parts = (rows[:, MEANS], rows[:, COLOURS], rows[:, LOG_RADII], rows[:, LOGIT_OPACITIES],
                 rows[:, SEMANTIC_LOGITS])
        return RowLeaves(*(p.clone(memory_format=torch.contiguous_format).requires_grad_(True)
                           for p in parts))

    def render(self, camera: Camera, settings: RasterSettings, semantics: bool = True,
               backend: str = "auto") -> RenderOutput:
        return rasterize(self.means, self.log_radii, self.logit_opacities, self.colours, camera,
                         self.semantic_logits if semantics else None, settings, backend)

    def packed_grad(self) -> Tensor:
        """[M, 8 + C] gradient in the packed column order (0 for parameters without one)."""
        def grad(t: Tensor) -> Tensor:
            g = t.grad if t.grad is not None else torch.zeros_like(t)
            return g.reshape(t.shape[0], -1)
        return torch.cat([grad(self.means), grad(self.colours), grad(self.log_radii),
                          grad(self.logit_opacities), grad(self.semantic_logits)], dim=1)


def pixels_to_gaussians(
    rgb: Tensor,  # [H, W, 3] in [0, 1]
    depth: Tensor,  # [H, W] metres
    labels: Tensor,  # [H, W] int64 class ids
    mask: Tensor,  # [H, W] bool, pixels that get a Gaussian
    intrinsics: Tensor,  # [3, 3], pixels of this resolution
    w2c: Tensor,  # [4, 4] OpenCV world-to-camera
    num_classes: int,
    init_opacity: float = 0.5,
    init_label_logit: float = 3.0,
    radius_scale: float = 1.0,
) -> Tensor:
    """New packed rows [M, 8 + C], one per mask pixel: the pixel centre back-projected to its depth,
    the pixel's colour, radius = radius_scale * depth / f (f = mean focal length), the given
    opacity and semantic logits ``init_label_logit`` on the pixel's class, 0 elsewhere."""
    v, u = torch.nonzero(mask, as_tuple=True)
    z = depth[v, u]
    k = intrinsics.to(depth)
    x = (u.to(depth) + 0.5 - k[0, 2]) / k[0, 0] * z
    y = (v.to(depth) + 0.5 - k[1, 2]) / k[1, 1] * z
    cam = torch.stack([x, y, z], dim=1)  # [M, 3]
    c2w = torch.linalg.inv(w2c.to(torch.float64)).to(depth)
    world = cam @ c2w[:3, :3].T + c2w[:3, 3]
    focal = 0.5 * (k[0, 0] + k[1, 1])
    rows = torch.zeros((z.shape[0], BASE_COLUMNS + num_classes), dtype=depth.dtype, device=depth.device)
    rows[:, MEANS] = world
    rows[:, COLOURS] = rgb[v, u]
    rows[:, LOG_RADII] = torch.log(radius_scale * z / focal)
    rows[:, LOGIT_OPACITIES] = math.log(init_opacity / (1.0 - init_opacity))
    rows[torch.arange(z.shape[0], device=depth.device), BASE_COLUMNS + labels[v, u]] = init_label_logit
    return rows
