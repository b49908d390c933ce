"""Differentiable rasterizer of isotropic Gaussians (GaussNav / SplaTAM style).

Conventions:
- Cameras use OpenCV axes: x right, y down, z forward; ``world_to_camera`` maps world points into
  that frame. Habitat cameras look down -z with y up: callers convert with
  ``steps.geometry.HABITAT_TO_OPENCV`` (flip y and z) before rendering.
- Pixel (column i, row j) is sampled at its centre (i + 0.5, j + 0.5); K maps camera points to
  these pixel coordinates.
- Projection (the paper's): mu2d = (K E mu / d)[:2], r2d = f r / d with d = (E mu)_z and
  f = (f_x + f_y) / 2. Colours are view independent and used as given; opacity = sigmoid(logit);
  radius = exp(log radius); the semantic channel composites softmax(semantic logits).
- Compositing (SplaTAM's): front to back by depth, alpha = min(0.99, o exp(-|x - mu2d|^2 / 2 r2d^2)),
  skipped beyond 3 r2d or below 1/255, a pixel stops before T would drop below 1e-4; black
  background; depth = sum T_i a_i z_i, silhouette = sum T_i a_i.

Entry point: :func:`rasterize`. Backends: ``"reference"`` (PyTorch, any device), ``"numba"`` (CPU
kernels), ``"cuda"`` (gsplat or the reference on the GPU); ``"auto"`` picks by device.
Threads: Numba and PyTorch both use OpenMP thread pools that spin while idle and starve each other
on few cores; ``OMP_WAIT_POLICY=PASSIVE`` is set here unless the environment already says otherwise
(it only takes effect if this package is imported before torch and numba start their pools).
"""

import os

os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

from .api import label_image, rasterize, resolve_backend, scalar_label_image  # noqa: E402
from .types import Backend, Camera, GaussianStats, RasterSettings, RenderOutput  # noqa: E402

__all__ = [
    "Backend",
    "Camera",
    "GaussianStats",
    "RasterSettings",
    "RenderOutput",
    "label_image",
    "rasterize",
    "resolve_backend",
    "scalar_label_image",
]
