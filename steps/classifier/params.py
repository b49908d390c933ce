"""Typed parameters of the classifier's training (the ``classifier`` config section, less ``data``).

No defaults here: defaults and ranges live in the config schema alone
(``config/schemas/config.schema.yaml``). ``classifier.data`` is the world side's (the views
generator, :class:`steps.world.goal_views.GoalViewParams`); the classifier never reads it.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..params import ParamsError, build


@dataclass(frozen=True)
class ModelParams:
    arch: str  # resnet18 | resnet34 | resnet50 (torchvision)
    input_size: int  # px, side of the square network input
    weights: str  # "" = from scratch; else a local torchvision ImageNet state dict for ``arch``


@dataclass(frozen=True)
class TrainParams:
    epochs: int
    images_per_epoch: int  # training images drawn class-balanced per epoch
    batch_size: int
    lr: float  # AdamW, cosine decay to 0 over epochs * steps per epoch
    weight_decay: float
    label_smoothing: float
    holdout_share: float  # share of each category's objects held out (whole objects) for early stopping
    holdout_views_per_object: int  # views of a held-out object that are scored
    patience: int  # epochs without a better held-out balanced accuracy before stopping
    seed: int  # added to the master seed
    device: str  # cpu | cuda | auto


@dataclass(frozen=True)
class AugmentParams:
    crop_scale: tuple[float, float]  # area share of the random resized crop
    crop_ratio: tuple[float, float]  # aspect ratio (width / height) range, log-uniform
    flip: bool  # horizontal flip with probability 0.5
    brightness: float  # factor from [1 - b, 1 + b]
    contrast: float
    saturation: float
    hue: float  # shift from [-h, h] turns
    grayscale_probability: float
    blur_probability: float
    blur_sigma: tuple[float, float]  # px at the network input


@dataclass(frozen=True)
class ClassifierParams:
    model: ModelParams
    train: TrainParams
    augment: AugmentParams


def classifier_params(config: dict) -> ClassifierParams:
    """``ClassifierParams`` from a validated config's ``classifier`` section (``data``, the views'
    keys, and ``predict``, the prediction step's, left out)."""
    if "classifier" not in config:
        raise ParamsError("config has no 'classifier' section (validate the config first: the schema fills it)")
    section = {k: v for k, v in config["classifier"].items() if k not in ("data", "predict")}
    return build(ClassifierParams, section, "classifier")
