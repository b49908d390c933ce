"""The Semantic Gaussian checkpoint: one ``.pt`` file per scene (docs/mapping.md, "Checkpoint").

A ``torch.save`` of a plain dict (tensors, lists, numbers, strings only, so
``torch.load(path, weights_only=True)`` reads it without this package):

    format            "gaussnav-semantic-gaussians"
    format_version    1
    means             float32 [N, 3]   world frame (habitat: +y up), metres
    log_radii         float32 [N]      radius (isotropic std dev) = exp(log_radii), metres
    logit_opacities   float32 [N]      opacity = sigmoid(logit_opacities)
    colours           float32 [N, 3]   RGB, used as given by the rasterizer (~[0, 1])
    semantic_logits   float32 [N, C]   class scores (C = 7)
    class_scores      float32 [N, C]   softmax(semantic_logits)
    labels            int64   [N]      argmax class: 0 background, 1..6 = classes[1:]
    frame_index       int64   [N]      observation-store frame each Gaussian was initialised from
    classes           list[str]        ["background", "chair", "sofa", "plant", "bed", "toilet", "tv_monitor"]
    coordinate_frame  str              description of the world frame
    camera            dict             intrinsics [3][3] (mapping resolution), width, height, downsample
    frames            dict             keyframes: [int], heldout: [int] (store indices)
    scene, split      str
    observations      str              path of the observation store it was built from
    config            dict             the stage config (every section the stage read)
    params            dict             the effective MappingParams
    stats             dict             construction statistics (timings, counts, last loss)

Written to a temporary file and renamed into place (``steps.atomic``).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import torch
from torch import Tensor

from ..atomic import atomic_path
from .gaussians import COLOURS, LOG_RADII, LOGIT_OPACITIES, MEANS, SEMANTIC_LOGITS, GaussianMap

FORMAT = "gaussnav-semantic-gaussians"
FORMAT_VERSION = 1
COORDINATE_FRAME = "habitat world: metres, +y up; rasterize with steps.geometry.c2w_habitat_to_w2c_opencv poses"
TENSOR_KEYS = ("means", "log_radii", "logit_opacities", "colours", "semantic_logits", "class_scores",
               "labels", "frame_index")


class CheckpointError(ValueError):
    """A checkpoint that is missing, of another format or inconsistent; names the file."""


@dataclass
class SemanticGaussians:
    """A loaded checkpoint (no construction state needed)."""

    means: Tensor  # [N, 3]
    log_radii: Tensor  # [N]
    logit_opacities: Tensor  # [N]
    colours: Tensor  # [N, 3]
    semantic_logits: Tensor  # [N, C]
    class_scores: Tensor  # [N, C]
    labels: Tensor  # [N] int64
    frame_index: Tensor  # [N] int64
    classes: list[str]
    meta: dict  # every non-tensor key of the file

    def __len__(self) -> int:
        return int(self.means.shape[0])

    def to_map(self) -> GaussianMap:
        data = torch.cat([self.means, self.colours, self.log_radii[:, None], self.logit_opacities[:, None],
                          self.semantic_logits], dim=1)
        return GaussianMap(data, self.frame_index.clone(), len(self.classes))


def checkpoint_dict(gmap: GaussianMap, classes: list[str], meta: dict) -> dict:
    d = gmap.data.detach().float().cpu()
    out = {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "means": d[:, MEANS].contiguous(),
        "colours": d[:, COLOURS].contiguous(),
        "log_radii": d[:, LOG_RADII].contiguous(),
        "logit_opacities": d[:, LOGIT_OPACITIES].contiguous(),
        "semantic_logits": d[:, SEMANTIC_LOGITS].contiguous(),
        "class_scores": torch.softmax(d[:, SEMANTIC_LOGITS], dim=1).contiguous(),
        "labels": d[:, SEMANTIC_LOGITS].argmax(dim=1).long(),
        "frame_index": gmap.frame_index.detach().long().cpu(),
        "classes": list(classes),
        "coordinate_frame": COORDINATE_FRAME,
    }
    for key, value in meta.items():
        if key in out:
            raise ValueError(f"checkpoint meta key {key!r} clashes with a reserved key")
        out[key] = value
    return out


def save_checkpoint(path: Path, gmap: GaussianMap, classes: list[str], meta: dict) -> None:
    with atomic_path(path) as tmp:
        torch.save(checkpoint_dict(gmap, classes, meta), tmp)


def load_checkpoint(path: Path, device: torch.device | str = "cpu") -> SemanticGaussians:
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"{path}: checkpoint does not exist")
    try:
        d = torch.load(path, map_location=device, weights_only=True)
    except Exception as error:  # noqa: BLE001 - torch raises several kinds for corrupt files
        raise CheckpointError(f"{path}: not a readable checkpoint: {error}") from error
    if not isinstance(d, dict) or d.get("format") != FORMAT:
        raise CheckpointError(f"{path}: not a {FORMAT} file")
    if d.get("format_version") != FORMAT_VERSION:
        raise CheckpointError(f"{path}: format_version {d.get('format_version')} (this code reads {FORMAT_VERSION})")
    missing = [k for k in TENSOR_KEYS if k not in d]
    if missing:
        raise CheckpointError(f"{path}: keys {missing} are missing")
    n = d["means"].shape[0]
    if any(d[k].shape[0] != n for k in TENSOR_KEYS):
        raise CheckpointError(f"{path}: tensors disagree on the number of Gaussians")
    meta = {k: v for k, v in d.items() if k not in TENSOR_KEYS}
    return SemanticGaussians(*(d[k] for k in ("means", "log_radii", "logit_opacities", "colours",
                                              "semantic_logits", "class_scores", "labels", "frame_index")),
                             classes=list(d["classes"]), meta=meta)
