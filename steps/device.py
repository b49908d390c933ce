"""The torch device of a stage from its config key (``auto`` | ``cpu`` | ``cuda``).

``auto`` is CUDA when torch sees a CUDA device and the CPU otherwise, so the default keeps a CPU
machine's results unchanged; ``cuda`` without a CUDA device is an error naming the key.
"""

from __future__ import annotations

DEVICES = ("auto", "cpu", "cuda")


def resolve_device(name: str, key: str):
    """``torch.device`` for the config value ``name`` of config key ``key`` (named in errors)."""
    import torch

    if name not in DEVICES:
        raise ValueError(f"config key '{key}' must be one of {DEVICES}, got {name!r}")
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if name == "cuda" and not torch.cuda.is_available():
        raise ValueError(f"config key '{key}' is 'cuda' but torch sees no CUDA device (use 'auto' or 'cpu')")
    return torch.device(name)
