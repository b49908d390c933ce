"""The model file (``goal_classifier.pt``) and prediction: class probabilities of images."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch
from torch import nn

from ..atomic import atomic_path
from ..datasets.iin import GOAL_CATEGORIES
from .augment import network_inputs
from .model import ARCHS

FORMAT = "gaussnav-goal-classifier"
FORMAT_VERSION = 1


class ModelFileError(ValueError):
    """A model file that is missing or not a goal classifier; names the file."""


@dataclass
class TrainedClassifier:
    model: nn.Module  # in eval mode, on the CPU
    arch: str
    input_size: int  # px
    categories: tuple[str, ...]
    info: dict = field(default_factory=dict)  # params, history, objects, sources (plain JSON values)


def save_model(path: Path | str, classifier: TrainedClassifier) -> None:
    state = {k: v.detach().cpu() for k, v in classifier.model.state_dict().items()}
    payload = {"format": FORMAT, "format_version": FORMAT_VERSION, "arch": classifier.arch,
               "input_size": int(classifier.input_size), "categories": list(classifier.categories),
               "state_dict": state, "info": classifier.info}
    with atomic_path(path) as tmp:
        torch.save(payload, tmp)


def load_model(path: Path | str) -> TrainedClassifier:
    path = Path(path)
    if not path.is_file():
        raise ModelFileError(f"{path}: classifier model file does not exist")
    try:
        payload = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as error:  # noqa: BLE001 - any unreadable file is the same user error
        raise ModelFileError(f"{path}: not a readable torch file: {error}") from error
    if not isinstance(payload, dict) or payload.get("format") != FORMAT:
        raise ModelFileError(f"{path}: not a goal classifier file (format {FORMAT!r})")
    if payload.get("format_version") != FORMAT_VERSION:
        raise ModelFileError(f"{path}: format_version {payload.get('format_version')} (this code reads {FORMAT_VERSION})")
    if tuple(payload["categories"]) != GOAL_CATEGORIES:
        raise ModelFileError(f"{path}: categories {payload['categories']} are not {list(GOAL_CATEGORIES)}")
    if payload["arch"] not in ARCHS:
        raise ModelFileError(f"{path}: unknown architecture {payload['arch']!r}")
    model = ARCHS[payload["arch"]](weights=None)
    model.fc = nn.Linear(model.fc.in_features, len(GOAL_CATEGORIES))
    model.load_state_dict(payload["state_dict"])
    model.eval()
    return TrainedClassifier(model, payload["arch"], int(payload["input_size"]), tuple(payload["categories"]),
                             payload.get("info", {}))


def class_prior(classifier: TrainedClassifier, kind: str, path: Path | str = "") -> np.ndarray:
    """float64 [C]: the prior over ``GOAL_CATEGORIES`` that predictions are weighted by.

    ``uniform``: none (the network's class-balanced output as it is). ``objects``: the share of each
    category among the objects the model was trained on (the train split's goal-category objects;
    episodes draw goals per instance, so this is the goal prior). Training draws classes evenly, so
    the network's output is proportional to the likelihood of the image per class, and multiplying
    it by the prior gives the posterior on the train split's goal distribution (Bayes' rule)."""
    if kind == "uniform":
        return np.full(len(GOAL_CATEGORIES), 1.0 / len(GOAL_CATEGORIES))
    if kind != "objects":
        raise ValueError(f"classifier.predict.prior must be objects or uniform, got {kind!r}")
    counts = classifier.info.get("objects_per_category")
    if not isinstance(counts, dict):
        raise ModelFileError(f"{path}: the model file has no objects_per_category (trained before the prior existed): "
                             "retrain it, or set classifier.predict.prior: uniform")
    prior = np.array([float(counts.get(c, 0)) + 1.0 for c in GOAL_CATEGORIES])  # +1: no category ruled out
    return prior / prior.sum()


def apply_prior(probabilities: np.ndarray, prior: np.ndarray) -> np.ndarray:
    """float64 [N, C] posteriors: ``probabilities`` [N, C] times ``prior`` [C], each row renormalised."""
    weighted = np.asarray(probabilities, np.float64) * np.asarray(prior, np.float64)[None, :]
    return weighted / np.maximum(weighted.sum(axis=1, keepdims=True), 1e-300)


@torch.no_grad()
def probabilities(model: nn.Module, images: np.ndarray, input_size: int, device: torch.device | str = "cpu",
                  batch_size: int = 64) -> np.ndarray:
    """uint8 [N, H, W, 3] -> float64 [N, C] softmax probabilities (``model`` is put in eval mode)."""
    model.eval()
    out = []
    for start in range(0, len(images), batch_size):
        x = network_inputs(images[start : start + batch_size], input_size)  # [B, 3, s, s]
        x = x.to(device, memory_format=torch.channels_last)
        out.append(torch.softmax(model(x).double(), dim=1).cpu().numpy())
    return np.concatenate(out) if out else np.zeros((0, len(GOAL_CATEGORIES)))
