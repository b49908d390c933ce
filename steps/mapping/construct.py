"""Semantic Gaussian construction: densification and updating, keyframe after keyframe.

For each keyframe t (recorded poses, no tracking):
1. Densify: render the map at t's pose, add one Gaussian per pixel of the mask M (densify.py).
2. Update: ``iterations`` Adam steps (``first_iterations`` after the first keyframe); each step
   renders one keyframe of t's window (t itself with probability ``current_frame_share``, else one
   of the other window keyframes uniformly) and minimises the colour, depth and semantic losses.
After the last keyframe, ``final_iterations`` steps over uniformly drawn keyframes refine the map.

A step whose loss is non-finite or above ``max_loss``, or whose gradients are non-finite, raises
:class:`MappingDivergedError` (nothing is written by the stage then).
"""

from __future__ import annotations

import logging
import sys
import time
from dataclasses import dataclass, field

import numpy as np
import torch
from torch import Tensor

from ..raster import Camera, RasterSettings
from .densify import densify
from .frames import FrameData
from .gaussians import GaussianMap, LOG_RADII, MEANS, RowLeaves
from .losses import LossTerms, mapping_loss
from .optim import SelectiveAdam, column_learning_rates
from .params import MappingParams

log = logging.getLogger("steps.mapping")


class MappingDivergedError(RuntimeError):
    """The optimisation produced a non-finite or exploding loss; the map is not written."""


@dataclass
class View:
    """A frame's camera at the mapping resolution."""

    intrinsics: Tensor  # [3, 3]
    width: int
    height: int

    def camera(self, frame: FrameData) -> Camera:
        return Camera(self.intrinsics, frame.w2c, self.width, self.height)


@dataclass
class ConstructionStats:
    keyframes: int = 0
    steps: int = 0
    seconds_total: float = 0.0
    seconds_per_keyframe: list[float] = field(default_factory=list)
    gaussians_after_keyframe: list[int] = field(default_factory=list)
    added_per_keyframe: list[int] = field(default_factory=list)
    seconds_final: float = 0.0
    seconds_densify: float = 0.0  # totals over the keyframes
    seconds_window: float = 0.0
    seconds_steps: float = 0.0
    last_loss: dict[str, float] = field(default_factory=dict)

    def summary(self) -> dict:
        spk = self.seconds_per_keyframe
        return {
            "keyframes": self.keyframes,
            "steps": self.steps,
            "gaussians": self.gaussians_after_keyframe[-1] if self.gaussians_after_keyframe else 0,
            "seconds_total": round(self.seconds_total, 2),
            "seconds_per_keyframe_mean": round(float(np.mean(spk)), 3) if spk else 0.0,
            "seconds_final": round(self.seconds_final, 2),
            "seconds_densify": round(self.seconds_densify, 2),
            "seconds_window": round(self.seconds_window, 2),
            "seconds_keyframe_steps": round(self.seconds_steps, 2),
            "last_loss": self.last_loss,
        }


def rows_in_view(data: Tensor, w2c: Tensor, intrinsics: Tensor, width: int, height: int, near: float,
                 cutoff_sigma: float = 3.0, margin_px: float = 2.0) -> Tensor:
    """Indices [M] of the Gaussians whose cutoff disc can touch the image (a superset of the drawn)."""
    with torch.no_grad():
        e = w2c.to(data)
        k = intrinsics.to(data)
        p = data[:, MEANS] @ e[:3, :3].T + e[:3, 3]
        z = p[:, 2]
        ok = z > near
        zs = torch.where(ok, z, torch.ones_like(z))
        u = k[0, 0] * p[:, 0] / zs + k[0, 2]
        v = k[1, 1] * p[:, 1] / zs + k[1, 2]
        reach = cutoff_sigma * 0.5 * (k[0, 0] + k[1, 1]) * torch.exp(data[:, LOG_RADII]) / zs + margin_px
        ok &= (u > -reach) & (u < width + reach) & (v > -reach) & (v < height + reach)
        return torch.nonzero(ok).flatten()


def overlap_scores(current: FrameData, others: list[FrameData], view: View, n_pixels: int,
                   rng: np.random.Generator) -> np.ndarray:
    """Fraction of ``n_pixels`` random valid-depth pixels of ``current`` that project inside each
    other frame (in front of its camera): SplaTAM's keyframe overlap, occlusion ignored."""
    if not others:
        return np.zeros(0)
    v, u = torch.nonzero(current.valid, as_tuple=True)
    if v.numel() == 0:
        return np.zeros(len(others))
    pick = torch.from_numpy(rng.choice(v.numel(), size=min(n_pixels, v.numel()), replace=False)).to(v.device)
    v, u = v[pick], u[pick]
    k = view.intrinsics.to(current.depth)
    z = current.depth[v, u]
    cam = torch.stack([(u + 0.5 - k[0, 2]) / k[0, 0] * z, (v + 0.5 - k[1, 2]) / k[1, 1] * z, z], dim=1)
    c2w = torch.linalg.inv(current.w2c.double()).to(z)
    world = cam @ c2w[:3, :3].T + c2w[:3, 3]
    scores = []
    for other in others:
        p = world @ other.w2c[:3, :3].T + other.w2c[:3, 3]
        zz = p[:, 2]
        inside = zz > 1e-3
        zs = torch.where(inside, zz, torch.ones_like(zz))
        uu = k[0, 0] * p[:, 0] / zs + k[0, 2]
        vv = k[1, 1] * p[:, 1] / zs + k[1, 2]
        inside &= (uu >= 0) & (uu < view.width) & (vv >= 0) & (vv < view.height)
        scores.append(float(inside.float().mean()))
    return np.array(scores)


def select_window(current: FrameData, previous: list[FrameData], view: View, params: MappingParams,
                  rng: np.random.Generator) -> list[FrameData]:
    """The current keyframe followed by up to ``window_size - 1`` earlier keyframes."""
    extra = params.window_size - 1
    if extra <= 0 or not previous:
        return [current]
    if params.window_selection == "recent":
        return [current] + previous[-extra:][::-1]
    scores = overlap_scores(current, previous, view, params.overlap_pixels, rng)
    order = sorted(range(len(previous)), key=lambda i: (-scores[i], -i))  # best overlap, then newest
    chosen = [previous[i] for i in order[:extra] if scores[i] > 0]
    return [current] + chosen


class Mapper:
    """The construction state: map, optimiser, camera, parameters, random generators."""

    def __init__(self, view: View, params: MappingParams, num_classes: int, seed: int,
                 device: torch.device):
        self.view = view
        self.params = params
        self.device = device
        self.gmap = GaussianMap.empty(num_classes, device)
        self.opt = SelectiveAdam(column_learning_rates(params.lr, num_classes, device), eps=params.adam_eps)
        self.settings = RasterSettings(near=params.near)
        self.rng = np.random.default_rng(seed)
        torch.manual_seed(seed)
        self.stats = ConstructionStats()

    # -- one optimisation step -------------------------------------------------------------------
    def step(self, frame: FrameData, rows: Tensor, context: str) -> LossTerms:
        p = self.params
        semantic = p.loss.semantic > 0 and self.stats.steps % p.semantic_every == 0
        leaves = RowLeaves.of(self.gmap.data[rows])  # [M, 8 + C] as one leaf per parameter
        out = leaves.render(self.view.camera(frame), self.settings, semantics=semantic)
        terms = mapping_loss(out.colour, out.depth, out.silhouette, out.semantics if semantic else None,
                             frame.rgb, frame.depth, frame.valid, frame.labels,
                             p.loss.colour, p.loss.colour_l1_share, p.loss.depth, p.loss.semantic,
                             p.loss.colour_mask == "valid_depth")
        total = float(terms.total.detach())
        if not np.isfinite(total) or total > p.max_loss:
            raise MappingDivergedError(
                f"mapping diverged at {context}, frame {frame.index}: loss {total:.4g} "
                f"(limit mapping.max_loss = {p.max_loss:g}); terms {terms.as_floats()}. "
                "No checkpoint was written; lower the learning rates (mapping.lr) or check the inputs.")
        terms.total.backward()
        grad = leaves.packed_grad()  # [M, 8 + C]
        if not bool(torch.isfinite(grad).all()):
            raise MappingDivergedError(
                f"mapping diverged at {context}, frame {frame.index}: non-finite gradients "
                f"(loss terms {terms.as_floats()}). No checkpoint was written.")
        drawn = out.stats.n_pixels > 0 if out.stats is not None else torch.ones(rows.shape[0], dtype=torch.bool)
        drawn = drawn.to(rows.device)
        self.opt.step(self.gmap.data, rows[drawn], grad[drawn])
        self.stats.steps += 1
        return terms

    def visible(self, frame: FrameData) -> Tensor:
        return rows_in_view(self.gmap.data, frame.w2c, self.view.intrinsics, self.view.width,
                            self.view.height, self.params.near, self.settings.cutoff_sigma)

    # -- one keyframe ----------------------------------------------------------------------------
    def add_keyframe(self, frame: FrameData, previous: list[FrameData]) -> dict:
        p = self.params
        t0 = time.perf_counter()
        result = densify(self.gmap, frame, self.view.intrinsics, self.view.width, self.view.height,
                         p.densify, self.settings)
        self.opt.resize(len(self.gmap))
        t1 = time.perf_counter()
        window = select_window(frame, previous, self.view, p, self.rng)
        rows = [self.visible(f) for f in window]
        t2 = time.perf_counter()
        n_iter = p.first_iterations if not previous else p.iterations
        terms = None
        for it in range(n_iter):
            if len(window) == 1 or self.rng.random() < p.current_frame_share:
                w = 0
            else:
                w = 1 + int(self.rng.integers(len(window) - 1))
            terms = self.step(window[w], rows[w], f"keyframe {len(previous)} step {it}")
        t3 = time.perf_counter()
        seconds = t3 - t0
        s = self.stats
        s.seconds_densify += t1 - t0
        s.seconds_window += t2 - t1
        s.seconds_steps += t3 - t2
        s.keyframes += 1
        s.seconds_per_keyframe.append(seconds)
        s.gaussians_after_keyframe.append(len(self.gmap))
        s.added_per_keyframe.append(result.added)
        if terms is not None:
            s.last_loss = {k: round(v, 5) for k, v in terms.as_floats().items()}
        return {"added": result.added, "window": [f.index for f in window], "seconds": seconds}

    # -- refinement over all keyframes ----------------------------------------------------------------
    def refine(self, keyframes: list[FrameData], iterations: int) -> None:
        if iterations <= 0 or not keyframes:
            return
        t0 = time.perf_counter()
        rows = [self.visible(f) for f in keyframes]
        terms = None
        for it in range(iterations):
            j = int(self.rng.integers(len(keyframes)))
            terms = self.step(keyframes[j], rows[j], f"final refinement step {it}")
        self.stats.seconds_final = time.perf_counter() - t0
        if terms is not None:
            self.stats.last_loss = {k: round(v, 5) for k, v in terms.as_floats().items()}


def construct(frames: dict[int, FrameData], keyframes: list[int], view: View, params: MappingParams,
              num_classes: int, seed: int, device: torch.device, progress: bool = True) -> Mapper:
    """Run the whole construction over ``keyframes`` (store indices, in order); returns the Mapper."""
    mapper = Mapper(view, params, num_classes, seed, device)
    t0 = time.perf_counter()
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(keyframes), desc="keyframes", unit="kf", file=sys.stderr, mininterval=5.0)
    done: list[FrameData] = []
    for n, index in enumerate(keyframes):
        info = mapper.add_keyframe(frames[index], done)
        done.append(frames[index])
        if bar is not None:
            bar.update(1)
            bar.set_postfix(gaussians=len(mapper.gmap), refresh=False)
        if n % 10 == 0 or n == len(keyframes) - 1:
            log.info("keyframe %d/%d (frame %d): +%d Gaussians -> %d, window %s, %.2f s, loss %s",
                     n + 1, len(keyframes), index, info["added"], len(mapper.gmap), info["window"],
                     info["seconds"], mapper.stats.last_loss)
    if bar is not None:
        bar.close()
    mapper.refine(done, params.final_iterations)
    mapper.stats.seconds_total = time.perf_counter() - t0
    log.info("construction: %s", mapper.stats.summary())
    return mapper
