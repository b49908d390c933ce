"""The cheap first pass: mutual nearest neighbours + ratio test on cached descriptors.

One matrix product per image pair (cosine similarities of L2-normalised descriptors); the
distance of two unit vectors is ``sqrt(2 - 2 cos)``. A keypoint of image 0 matches its nearest
neighbour in image 1 when the nearest distance is below ``ratio`` times the second nearest
(``ratio >= 1`` turns the test off; an image 1 with one keypoint passes it) and, with ``mutual``,
when it is also the nearest neighbour of that keypoint in image 0. Ties go to the lower index.

:func:`first_pass_matches` is the fast kernel (torch); :func:`first_pass_matches_reference` is its
slow twin (a Python loop over keypoints, float64), held against it by the tests.
"""

from __future__ import annotations

import numpy as np
import torch
from torch import Tensor


def normalized(descriptors: np.ndarray | Tensor) -> Tensor:
    """float32 [N, D] rows scaled to unit length (zero rows stay zero)."""
    d = torch.as_tensor(np.asarray(descriptors, np.float32)) if isinstance(descriptors, np.ndarray) \
        else descriptors.float()
    return torch.nn.functional.normalize(d, dim=1)


@torch.inference_mode()
def first_pass_matches(desc0: Tensor, desc1: Tensor, ratio: float, mutual: bool) -> np.ndarray:
    """int64 [M, 2] index pairs (row of ``desc0``, row of ``desc1``) of the first-pass matches.

    ``desc0`` [N0, D], ``desc1`` [N1, D]: unit-length float32 rows (:func:`normalized`)."""
    n0, n1 = desc0.shape[0], desc1.shape[0]
    if n0 == 0 or n1 == 0:
        return np.zeros((0, 2), np.int64)
    sim = desc0 @ desc1.T  # [N0, N1]
    if n1 >= 2 and ratio < 1.0:
        top, nearest = sim.topk(2, dim=1)  # [N0, 2]
        dist = (2.0 - 2.0 * top).clamp_min(0.0).sqrt()  # [N0, 2]
        keep = dist[:, 0] < ratio * dist[:, 1]  # [N0]
        # topk's order among exact ties is unspecified, but a row whose two nearest are tied fails
        # the ratio test (ratio < 1), so the order never reaches the output
        nearest = nearest[:, 0]
    else:
        nearest = sim.argmax(dim=1)  # [N0]
        keep = torch.ones(n0, dtype=torch.bool)
    if mutual:
        # [N1], nearest of each image-1 keypoint in image 0 (the first of equal maxima, as argmax;
        # max's column reduction runs about 3x faster than argmax's on the CPU)
        back = sim.max(dim=0).indices
        keep &= back[nearest] == torch.arange(n0)
    rows = torch.nonzero(keep).flatten()
    return torch.stack([rows, nearest[rows]], dim=1).numpy().astype(np.int64)


def first_pass_matches_reference(desc0: np.ndarray, desc1: np.ndarray, ratio: float, mutual: bool) -> np.ndarray:
    """The slow twin of :func:`first_pass_matches`: explicit distances, one keypoint at a time."""
    d0 = np.asarray(desc0, np.float64)
    d1 = np.asarray(desc1, np.float64)
    d0 = d0 / np.maximum(np.linalg.norm(d0, axis=1, keepdims=True), 1e-12)
    d1 = d1 / np.maximum(np.linalg.norm(d1, axis=1, keepdims=True), 1e-12)
    pairs = []
    for i in range(d0.shape[0]):
        dist = [float(np.sqrt(max(0.0, np.sum((d0[i] - d1[j]) ** 2)))) for j in range(d1.shape[0])]
        if not dist:
            break
        order = sorted(range(len(dist)), key=lambda j: (dist[j], j))
        j = order[0]
        if len(order) >= 2 and ratio < 1.0 and not dist[j] < ratio * dist[order[1]]:
            continue
        if mutual:
            back = [float(np.sqrt(max(0.0, np.sum((d0[k] - d1[j]) ** 2)))) for k in range(d0.shape[0])]
            if min(range(len(back)), key=lambda k: (back[k], k)) != i:
                continue
        pairs.append((i, j))
    return np.array(pairs, np.int64).reshape(-1, 2)
