"""Semantic Gaussian construction (GaussNav stage 2): observations -> isotropic semantic Gaussians.

Modules: params (config dataclasses), frames (store frames at the mapping resolution),
segmentation (gt / noisy / maskrcnn label sources), gaussians (parameter container), densify,
losses, optim (selective Adam), construct (the loop), quality (held-out metrics and figure),
checkpoint (.pt format), ply (3DGS PLY export), run (the stage), __main__ (CLI). See docs/mapping.md.
"""

from .checkpoint import SemanticGaussians, load_checkpoint, save_checkpoint
from .construct import MappingDivergedError, construct
from .params import MappingParams, mapping_params
from .segmentation import CLASSES, NUM_CLASSES

__all__ = ["CLASSES", "NUM_CLASSES", "MappingDivergedError", "MappingParams", "SemanticGaussians",
           "construct", "load_checkpoint", "mapping_params", "save_checkpoint"]
