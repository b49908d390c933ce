"""Synthetic Gaussian scenes for tests and benchmarks (not used by the pipeline)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
from torch import Tensor

from .types import Camera


@dataclass(frozen=True)
class GaussianScene:
    """Raw optimiser parameters of a set of isotropic Gaussians."""

    means: Tensor  # [N, 3], metres
    log_radii: Tensor  # [N]
    logit_opacities: Tensor  # [N]
    colours: Tensor  # [N, 3]
    semantic_logits: Tensor  # [N, C]

    def parameters(self, requires_grad: bool = True) -> "GaussianScene":
        """A copy whose tensors are fresh leaves (optionally requiring gradients)."""
        return GaussianScene(*(t.detach().clone().requires_grad_(requires_grad) for t in
                               (self.means, self.log_radii, self.logit_opacities, self.colours,
                                self.semantic_logits)))


def pinhole_camera(width: int, height: int, hfov_deg: float = 90.0,
                   world_to_camera: Tensor | None = None, dtype=torch.float32) -> Camera:
    """Camera with square pixels, principal point at the image centre, looking down +z."""
    f = 0.5 * width / math.tan(math.radians(hfov_deg) / 2.0)
    k = torch.tensor([[f, 0.0, width / 2.0], [0.0, f, height / 2.0], [0.0, 0.0, 1.0]], dtype=dtype)
    e = torch.eye(4, dtype=dtype) if world_to_camera is None else world_to_camera.to(dtype)
    return Camera(k, e, width, height)


def room_scene(n: int, n_classes: int = 0, seed: int = 0, ref_width: int = 320,
               hfov_deg: float = 90.0, dtype=torch.float32) -> GaussianScene:
    """A mapped room as a camera at the origin (looking down +z, OpenCV axes) sees it.

    90% of the Gaussians lie on the visible surfaces of a 6 m x 3 m x 7 m box room with three
    spheres in it (found by casting rays through random pixels), 10% float in free space. Radii are
    0.5 to 2 pixels at ``ref_width`` (SplaTAM seeds a Gaussian per pixel with a one-pixel radius),
    opacities 0.3 to 1, colours smooth over the surfaces, one random class per sphere / wall.
    """
    g = torch.Generator().manual_seed(seed)
    n_surf = int(round(0.9 * n))
    tan_half = math.tan(math.radians(hfov_deg) / 2.0)
    aspect = 0.75
    # Ray directions through uniformly random image points.
    px = (torch.rand(n_surf, generator=g, dtype=torch.float64) * 2 - 1) * tan_half
    py = (torch.rand(n_surf, generator=g, dtype=torch.float64) * 2 - 1) * tan_half * aspect
    d = torch.stack([px, py, torch.ones_like(px)], 1)
    lo = torch.tensor([-3.0, -1.2, -1.0], dtype=torch.float64)
    hi = torch.tensor([3.0, 1.8, 6.0], dtype=torch.float64)
    with torch.no_grad():
        t_hi = torch.where(d > 0, (hi - 0) / d, torch.where(d < 0, (lo - 0) / d, torch.inf))
        t_wall, wall_axis = t_hi.min(dim=1)  # exit distance through the room box
        t_best = t_wall.clone()
        label = wall_axis * 2 + (d.gather(1, wall_axis[:, None])[:, 0] > 0).long()
        spheres = torch.tensor([[-1.0, 0.8, 3.0, 0.9], [1.2, 1.0, 2.2, 0.7], [0.2, -0.2, 4.5, 1.0]],
                               dtype=torch.float64)
        for j, (cx, cy, cz, rad) in enumerate(spheres.tolist()):
            c = torch.tensor([cx, cy, cz], dtype=torch.float64)
            b = (d * c).sum(1)
            dd = (d * d).sum(1)
            disc = b * b - dd * ((c * c).sum() - rad * rad)
            t = (b - disc.clamp_min(0).sqrt()) / dd
            hit = (disc > 0) & (t > 0) & (t < t_best)
            t_best = torch.where(hit, t, t_best)
            label = torch.where(hit, torch.full_like(label, 6 + j), label)
        pts = d * t_best[:, None]
        pts += 0.01 * torch.randn(pts.shape, generator=g, dtype=torch.float64)
    n_free = n - n_surf
    free = torch.stack([
        (torch.rand(n_free, generator=g, dtype=torch.float64) * 2 - 1) * 2.5,
        (torch.rand(n_free, generator=g, dtype=torch.float64) * 2 - 1) * 1.2,
        torch.rand(n_free, generator=g, dtype=torch.float64) * 5.0 + 0.5], 1)
    free[:, :2] *= free[:, 2:3] / 3.0  # keep most floaters inside the view frustum
    means = torch.cat([pts, free], 0)
    labels = torch.cat([label, torch.randint(0, 9, (n_free,), generator=g)], 0)
    f_ref = 0.5 * ref_width / tan_half
    r2d = 0.5 + 1.5 * torch.rand(n, generator=g, dtype=torch.float64)
    radii = means[:, 2].clamp_min(0.1) * r2d / f_ref
    opac = 0.3 + 0.7 * torch.rand(n, generator=g, dtype=torch.float64)
    colours = 0.5 + 0.4 * torch.sin(torch.stack([means[:, 0] * 2.0, means[:, 1] * 3.0 + 1.0,
                                                 means[:, 2] * 1.5 + 2.0], 1))
    colours += 0.05 * torch.randn(colours.shape, generator=g, dtype=torch.float64)
    sem = torch.randn(n, n_classes, generator=g, dtype=torch.float64)
    if n_classes > 0:
        sem[torch.arange(n), labels % n_classes] += 4.0
    return GaussianScene(means.to(dtype), torch.log(radii).to(dtype),
                         torch.logit(opac).to(dtype), colours.to(dtype), sem.to(dtype))


def random_scene(n: int, n_classes: int = 3, seed: int = 0, depth_range=(0.5, 5.0),
                 radius_px_range=(0.3, 4.0), width: int = 40, hfov_deg: float = 90.0,
                 dtype=torch.float32) -> GaussianScene:
    """Gaussians scattered uniformly in the view frustum of :func:`pinhole_camera` (and a little
    outside it), with projected radii drawn from ``radius_px_range`` at image width ``width``."""
    g = torch.Generator().manual_seed(seed)
    tan_half = math.tan(math.radians(hfov_deg) / 2.0)
    z = depth_range[0] + (depth_range[1] - depth_range[0]) * torch.rand(n, generator=g,
                                                                          dtype=torch.float64)
    x = (torch.rand(n, generator=g, dtype=torch.float64) * 2.4 - 1.2) * tan_half * z
    y = (torch.rand(n, generator=g, dtype=torch.float64) * 2.4 - 1.2) * tan_half * 0.75 * z
    f = 0.5 * width / tan_half
    lo, hi = radius_px_range
    r2d = lo * (hi / lo) ** torch.rand(n, generator=g, dtype=torch.float64)
    means = torch.stack([x, y, z], 1)
    radii = r2d * z / f
    opac = 0.05 + 0.9 * torch.rand(n, generator=g, dtype=torch.float64)
    colours = torch.rand(n, 3, generator=g, dtype=torch.float64)
    sem = 2.0 * torch.randn(n, n_classes, generator=g, dtype=torch.float64)
    return GaussianScene(means.to(dtype), torch.log(radii).to(dtype), torch.logit(opac).to(dtype),
                         colours.to(dtype), sem.to(dtype))
