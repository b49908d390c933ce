"""The cheap first pass: mutual nearest neighbours + ratio test on cached descriptors.

One matrix product per image pair (cosine similarities of L2-normalised descriptors); the
distance of two unit vectors is ``sqrt(2 - 2 cos)``. A keypoint of image 0 matches its nearest
neighbour in image 1 when the nearest distance is below ``ratio`` times the second nearest
(``ratio >= 1`` turns the test off; an image 1 with one keypoint passes it) and, with ``mutual``,
when it is also the nearest neighbour of that keypoint in image 0. Ties go to the lower index.

:func:`first_pass_matches` is the fast kernel: torch's matrix product, laid out image 1 x image 0,
then one numba pass over its rows that keeps each image-0 keypoint's two best similarities and the
nearest (element-wise across image 0's keypoints, so it vectorises), and the mutual check on the
rows of only the nearest neighbours that pass the ratio test. A column-wise top-2 and a full
column arg max in torch cost more than the product itself. :func:`first_pass_matches_reference`
is its slow twin (a Python loop over keypoints, float64), held against it by the tests.
"""

from __future__ import annotations

import numba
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
    sim_t = (desc1 @ desc0.T).numpy()  # float32 [N1, N0]
    return _first_pass_kernel(sim_t, float(ratio), bool(mutual))


@numba.njit(cache=True)
def _first_pass_kernel(sim_t: np.ndarray, ratio: float, mutual: bool) -> np.ndarray:
    """The first-pass pairs from ``sim_t`` float32 [N1, N0] (similarity of image-1 keypoint j and
    image-0 keypoint i at [j, i]); N0, N1 >= 1."""
    n1, n0 = sim_t.shape
    best = sim_t[0].copy()  # [N0] best similarity of each image-0 keypoint so far
    nearest = np.zeros(n0, np.int64)  # [N0] its row (the first of equal maxima: strictly greater replaces)
    second = np.full(n0, -np.inf, np.float32)  # [N0] the second best (equal to best after a tie)
    for j in range(1, n1):
        row = sim_t[j]
        for i in range(n0):
            v = row[i]
            b = best[i]
            above = v > b
            s = second[i]
            second[i] = b if above else (v if v > s else s)
            nearest[i] = j if above else nearest[i]
            best[i] = v if above else b
    keep = np.ones(n0, np.bool_)
    if n1 >= 2 and ratio < 1.0:
        for i in range(n0):
            d0 = np.sqrt(max(0.0, 2.0 - 2.0 * np.float64(best[i])))
            d1 = np.sqrt(max(0.0, 2.0 - 2.0 * np.float64(second[i])))
            keep[i] = d0 < ratio * d1  # a tie (d0 == d1) fails
    if mutual:
        # i is the nearest of its nearest j in image 0 when no k < i reaches and no k > i beats
        # sim_t[j, i] in row j (the first of equal maxima, as an arg max)
        for i in range(n0):
            if keep[i]:
                row = sim_t[nearest[i]]
                v = row[i]
                for k in range(n0):
                    if row[k] > v or (k < i and row[k] == v):
                        keep[i] = False
                        break
    count = 0
    for i in range(n0):
        count += keep[i]
    pairs = np.empty((count, 2), np.int64)
    count = 0
    for i in range(n0):
        if keep[i]:
            pairs[count, 0] = i
            pairs[count, 1] = nearest[i]
            count += 1
    return pairs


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
