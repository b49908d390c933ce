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
kernels, :mod:`steps.raster.numba`), ``"cuda"`` (the reference on the GPU; gsplat on request); ``"auto"``
picks by device.

Threads: Numba and PyTorch share one OpenMP runtime whose idle threads spin and starve each other
on few cores. Importing this package changes no environment variable: a program's entry point calls
:func:`configure_threads_env` first, before anything imports torch (the OpenMP runtime reads the
variable once, when torch loads it). Importing this package does not import torch either: the
names below are loaded on first use, so that ``from steps.raster import configure_threads_env``
can come first.
"""

from __future__ import annotations

import importlib
import os
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from .api import label_image, rasterize, resolve_backend, scalar_label_image
    from .types import Backend, Camera, GaussianStats, RasterSettings, RenderOutput

_LAZY = {
    "Backend": ".types",
    "Camera": ".types",
    "GaussianStats": ".types",
    "RasterSettings": ".types",
    "RenderOutput": ".types",
    "label_image": ".api",
    "rasterize": ".api",
    "resolve_backend": ".api",
    "scalar_label_image": ".api",
}

__all__ = [
    "Backend",
    "Camera",
    "GaussianStats",
    "RasterSettings",
    "RenderOutput",
    "configure_threads_env",
    "label_image",
    "rasterize",
    "resolve_backend",
    "scalar_label_image",
]


def configure_threads_env(wait_policy: str = "PASSIVE") -> None:
    """Set ``OMP_WAIT_POLICY`` (default PASSIVE: idle OpenMP threads sleep instead of spinning)
    unless the environment already sets it. Takes effect only if called before torch is imported
    (and before Numba's first parallel kernel), i.e. first thing in a program's entry point."""
    os.environ.setdefault("OMP_WAIT_POLICY", wait_policy)


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        value = getattr(importlib.import_module(_LAZY[name], __name__), name)
        globals()[name] = value  # later look-ups skip this function
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
