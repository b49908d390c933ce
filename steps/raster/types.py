"""Typed inputs and outputs of the isotropic Gaussian rasterizer."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from torch import Tensor

Backend = Literal["auto", "reference", "numba", "cuda"]
CudaImpl = Literal["auto", "gsplat", "reference"]


@dataclass(frozen=True)
class Camera:
    """A pinhole camera in the OpenCV convention (x right, y down, z forward).

    ``intrinsics`` may be [3, 3] or a batch [B, 3, 3]; ``world_to_camera`` likewise [4, 4] or
    [B, 4, 4] (a batch of either broadcasts against the other). Pixel centres sit at half-integers:
    pixel (column i, row j) covers [i, i + 1) x [j, j + 1) and is sampled at (i + 0.5, j + 0.5).
    """

    intrinsics: Tensor  # [3, 3] or [B, 3, 3], pixels
    world_to_camera: Tensor  # [4, 4] or [B, 4, 4], metres; OpenCV camera axes
    width: int  # pixels
    height: int  # pixels

    @property
    def batched(self) -> bool:
        return self.intrinsics.dim() == 3 or self.world_to_camera.dim() == 3

    @property
    def batch_size(self) -> int:
        if self.intrinsics.dim() == 3:
            return self.intrinsics.shape[0]
        if self.world_to_camera.dim() == 3:
            return self.world_to_camera.shape[0]
        return 1

    def view(self, b: int) -> "Camera":
        """The b-th camera of a batch (or this camera itself when unbatched)."""
        k = self.intrinsics[b] if self.intrinsics.dim() == 3 else self.intrinsics
        e = self.world_to_camera[b] if self.world_to_camera.dim() == 3 else self.world_to_camera
        return Camera(k, e, self.width, self.height)


@dataclass(frozen=True)
class RasterSettings:
    """Hyper-parameters of splatting; the defaults are SplaTAM's (and 3DGS's) conventions."""

    near: float = 0.01  # metres; Gaussians with camera depth z <= near are dropped
    cutoff_sigma: float = 3.0  # a Gaussian is evaluated only where |x - mu2d| <= cutoff_sigma * r2d
    alpha_max: float = 0.99  # alpha is clamped to this value (keeps T > 0 and the backward exact)
    alpha_min: float = 1.0 / 255.0  # a splat with alpha below this is skipped at that pixel
    transmittance_min: float = 1e-4  # a pixel stops when T * (1 - alpha) would fall below this
    min_radius2d: float = 1e-6  # pixels; smaller projected radii (and non-finite ones) are dropped
    with_stats: bool = True  # fill RenderOutput.stats (free on the CPU; an extra pass with gsplat)
    cuda_impl: CudaImpl = "auto"  # CUDA backend: auto = reference on the GPU (the CPU backends' model);
    # "gsplat" only on request (alpha clamp 0.999, no 3-sigma cut-off: a different model, cuda.py)


@dataclass(frozen=True)
class GaussianStats:
    """Per-Gaussian, non-differentiable by-products of one render (for densification, pruning)."""

    radii2d: Tensor  # [N] or [B, N], pixels; 0 where the Gaussian was culled
    n_pixels: Tensor  # [N] or [B, N], int32; pixels where its weight T * alpha was > 0
    weight_sum: Tensor  # [N] or [B, N]; sum over pixels of its weight T * alpha (its share of
    # the silhouette image; 0 if it was not drawn)


@dataclass(frozen=True)
class RenderOutput:
    """Rendered images; the leading [B] appears only for a batched camera.

    ``semantics`` holds, per class c, sum_i T_i a_i softmax(logits_i)[c]: the alpha-composited
    class probabilities (sum over classes = silhouette). Cross-entropy can use
    ``semantics / silhouette.clamp_min(eps)`` and :func:`steps.raster.label_image` gives argmax labels.
    """

    colour: Tensor  # [H, W, 3]
    depth: Tensor  # [H, W], metres; sum_i T_i a_i z_i (camera z, not ray length)
    silhouette: Tensor  # [H, W]; sum_i T_i a_i = 1 - final transmittance
    semantics: Tensor  # [H, W, C]; C = 0 when no semantic logits were given
    stats: GaussianStats | None  # None when RasterSettings.with_stats is False
    backend: str  # which backend rendered it ("reference", "numba", "cuda-gsplat", "cuda-reference")
