"""The cheap first pass: mutual nearest neighbours + ratio test on cached descriptors.

One matrix product per image pair (cosine similarities of L2-normalised descriptors); the
distance of two unit vectors is ``sqrt(2 - 2 cos)``. A keypoint of image 0 matches its nearest
neighbour in image 1 when the nearest distance is below ``ratio`` times the second nearest
(``ratio >= 1`` turns the test off; an image 1 with one keypoint passes it) and, with ``mutual``,
when it is also the nearest neighbour of that keypoint in image 0. Ties go to the lower index.

:func:`first_pass_many` is the fast kernel, for one image 0 against many images 1 (a
:class:`DescriptorBank`, e.g. every render of a scene; :func:`first_pass_matches` is one pair of
it). The products are taken by torch, laid out image 1 x image 0, in bfloat16 (one call per block
of images), whose error on unit vectors is below ``BF16_ERROR`` (inputs 2 x 2^-9, output 2^-9,
float32 accumulation: 0.0059; measured at most 0.0034 on DISK descriptors). One numba pass over
their rows keeps each image-0 keypoint's two best and its nearest (element-wise across image 0's
keypoints, so it vectorises; torch's column-wise top-2 and full column arg max cost more than
the product itself). Every decision the error could turn is settled by exact (float64) dot
products: a ratio test within the bound of either outcome, a nearest neighbour within twice the
bound of the second, the rivals of a mutual check, which reads the rows of only the nearest
neighbours that pass the ratio test. The rest is decided on the approximation, where the bound
proves the outcome. On a CPU without native bfloat16 (``BF16_PRODUCTS`` false) the same kernel
takes float32 products with their own, far smaller bound. :func:`first_pass_matches_reference`
is the slow twin (a Python loop over keypoints, float64), held against it by the tests.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np
import torch
from torch import Tensor


def normalized(descriptors: np.ndarray | Tensor) -> Tensor:
    """float32 [N, D] rows scaled to unit length (zero rows stay zero)."""
    d = torch.as_tensor(np.asarray(descriptors, np.float32)) if isinstance(descriptors, np.ndarray) \
        else descriptors.float()
    return torch.nn.functional.normalize(d, dim=1)


def first_pass_matches(desc0: Tensor, desc1: Tensor, ratio: float, mutual: bool) -> np.ndarray:
    """int64 [M, 2] index pairs (row of ``desc0``, row of ``desc1``) of the first-pass matches.

    ``desc0`` [N0, D], ``desc1`` [N1, D]: unit-length float32 rows (:func:`normalized`). One pair
    of :func:`first_pass_many`."""
    return first_pass_many(desc0, DescriptorBank.of([desc1]), [0], ratio, mutual)[0]


BF16_ERROR = 2.0 ** -7  # bound used on |bfloat16 product - exact| of unit vectors (0.0059 in theory)
F32_ERROR = 2.0 ** -13  # the same for float32 products (D x 2^-24 = 7.6e-6 for D = 128)
BLOCK_ROWS = 16384  # image-1 keypoints per product


def _bfloat16_is_fast() -> bool:
    """Whether the CPU multiplies bfloat16 natively (AVX512-BF16 or AMX); elsewhere torch
    emulates it, slower than float32, and the first pass takes float32 products."""
    checks = ("_is_avx512_bf16_supported", "_is_amx_tile_supported")
    return any(bool(getattr(torch.cpu, name, lambda: False)()) for name in checks)


BF16_PRODUCTS = _bfloat16_is_fast()


@dataclass(frozen=True)
class DescriptorBank:
    """Unit descriptors of many images, concatenated: float32 for exact products, bfloat16 for the
    approximate pass."""

    unit: Tensor  # float32 [K, D], rows of image r at offsets[r]:offsets[r + 1]
    unit_bf16: Tensor  # bfloat16 [K, D]
    offsets: np.ndarray  # int64 [R + 1]

    @classmethod
    def of(cls, descriptors: list[np.ndarray | Tensor]) -> DescriptorBank:
        units = [normalized(d) for d in descriptors]  # float32 [N_r, D]
        dim = units[0].shape[1] if units else 0
        unit = torch.cat(units) if units else torch.zeros((0, dim))
        offsets = np.concatenate([[0], np.cumsum([len(u) for u in units])]).astype(np.int64)
        return cls(unit.contiguous(), unit.bfloat16().contiguous(), offsets)


@torch.inference_mode()
def first_pass_many(desc0: Tensor, bank: DescriptorBank, images: list[int], ratio: float,
                    mutual: bool) -> list[np.ndarray]:
    """:func:`first_pass_matches` of ``desc0`` [N0, D] (unit rows) against each of ``images``
    (indices into ``bank``): int64 [M, 2] pairs per image, in the order of ``images``."""
    n0 = desc0.shape[0]
    out: list[np.ndarray] = [np.zeros((0, 2), np.int64)] * len(images)
    if n0 == 0 or not images:
        return out
    goal = desc0.float().contiguous()
    goal_np = goal.numpy()
    goal_bf16 = goal.bfloat16()
    start = 0
    while start < len(images):  # blocks of about BLOCK_ROWS image-1 keypoints
        stop, rows = start, 0
        while stop < len(images) and (stop == start or rows < BLOCK_ROWS):
            rows += int(bank.offsets[images[stop] + 1] - bank.offsets[images[stop]])
            stop += 1
        block = images[start:stop]
        spans = [(int(bank.offsets[r]), int(bank.offsets[r + 1])) for r in block]
        offsets = np.concatenate([[0], np.cumsum([b - a for a, b in spans])]).astype(np.int64)
        consecutive = all(spans[k][1] == spans[k + 1][0] for k in range(len(spans) - 1))  # then no copy
        exact = bank.unit[spans[0][0]:spans[-1][1]] if consecutive else torch.cat([bank.unit[a:b] for a, b in spans])
        if BF16_PRODUCTS:
            rows_bf16 = bank.unit_bf16[spans[0][0]:spans[-1][1]] if consecutive \
                else torch.cat([bank.unit_bf16[a:b] for a, b in spans])
            approx = (rows_bf16 @ goal_bf16.T).view(torch.int16).numpy().view(np.uint16)  # bfloat16 bits [K_b, N0]
            shift, error = 16, BF16_ERROR
        else:
            approx = (exact @ goal.T).numpy().view(np.uint32)  # float32 bits [K_b, N0]
            shift, error = 0, F32_ERROR
        keep, nearest = _first_pass_block(approx, shift, offsets, goal_np, exact.numpy(), float(ratio), bool(mutual),
                                          error)
        for k in range(len(block)):
            rows_kept = np.flatnonzero(keep[k])
            out[start + k] = np.stack([rows_kept, nearest[k, rows_kept]], axis=1).astype(np.int64)
        start = stop
    return out


@numba.njit(cache=True, fastmath=True)
def _dot(a: np.ndarray, b: np.ndarray) -> float:
    """float64 dot product of two float32 rows (its rounding is far below float32's)."""
    acc = 0.0
    for d in range(a.shape[0]):
        acc += np.float64(a[d]) * np.float64(b[d])
    return acc


@numba.njit(cache=True)
def _distance(cos: float) -> float:
    return np.sqrt(max(0.0, 2.0 - 2.0 * cos))


@numba.njit(cache=True, parallel=True)
def _first_pass_block(approx: np.ndarray, shift: int, offsets: np.ndarray, goal: np.ndarray, exact: np.ndarray,
                      ratio: float, mutual: bool, eps: float) -> tuple[np.ndarray, np.ndarray]:
    """(keep bool [B, N0], nearest int64 [B, N0]) of the B images of one block: ``approx`` [K_b, N0]
    the products (image-1 keypoint x goal keypoint) as bits, uint16 bfloat16 (``shift`` 16) or
    uint32 float32 (``shift`` 0), ``offsets`` [B + 1]
    the images' rows in it and in ``exact`` float32 [K_b, D] (their unit descriptors); ``goal``
    float32 [N0, D]; ``eps`` bounds |approx - exact product|."""
    n_images = offsets.shape[0] - 1
    n0 = approx.shape[1]
    keep = np.zeros((n_images, n0), np.bool_)
    nearest = np.zeros((n_images, n0), np.int64)
    for r in numba.prange(n_images):
        base = offsets[r]
        n1 = offsets[r + 1] - base
        if n1 == 0:
            continue
        bits = np.empty(n0, np.uint32)
        values = bits.view(np.float32)  # the row in float32: its bits << shift
        one = np.empty(1, np.uint32)
        one_value = one.view(np.float32)
        best = np.full(n0, -np.inf, np.float32)
        second = np.full(n0, -np.inf, np.float32)
        near = np.zeros(n0, np.int64)
        for j in range(n1):
            row = approx[base + j]
            for i in range(n0):
                bits[i] = np.uint32(row[i]) << np.uint32(shift)
            for i in range(n0):
                v = values[i]
                b = best[i]
                above = v > b
                s = second[i]
                second[i] = b if above else (v if v > s else s)
                near[i] = j if above else near[i]
                best[i] = v if above else b
        ratio_test = n1 >= 2 and ratio < 1.0
        for i in range(n0):
            b = np.float64(best[i])
            s = np.float64(second[i])
            kept = True
            refine = False
            if ratio_test:
                if _distance(b - eps) < ratio * _distance(s + eps):
                    kept = True  # kept whatever the error: and the nearest is the exact one
                elif _distance(b + eps) >= ratio * _distance(s - eps):
                    kept = False
                else:
                    refine = True
            else:
                refine = n1 >= 2 and b - s <= 2.0 * eps  # the nearest is in doubt
            if refine:
                # exact top two among the keypoints that can reach the exact second (approx >= s - 2 eps)
                threshold = s - 2.0 * eps
                e_best = -np.inf
                e_second = -np.inf
                e_near = 0
                for j in range(n1):
                    one[0] = np.uint32(approx[base + j, i]) << np.uint32(shift)
                    if one_value[0] >= threshold:
                        x = _dot(goal[i], exact[base + j])
                        if x > e_best:
                            e_second = e_best
                            e_best = x
                            e_near = j
                        elif x > e_second:
                            e_second = x
                near[i] = e_near
                if ratio_test:
                    kept = _distance(e_best) < ratio * _distance(e_second)
            keep[r, i] = kept
        if mutual:
            for i in range(n0):
                if not keep[r, i]:
                    continue
                j = near[i]
                row = approx[base + j]
                for k in range(n0):
                    bits[k] = np.uint32(row[k]) << np.uint32(shift)
                x_i = _dot(goal[i], exact[base + j])
                threshold = np.float64(values[i]) - 2.0 * eps  # every rival with exact >= x_i is above
                for k in range(n0):
                    if k != i and values[k] >= threshold:
                        x_k = _dot(goal[k], exact[base + j])
                        if x_k > x_i or (k < i and x_k == x_i):
                            keep[r, i] = False
                            break
        for i in range(n0):
            nearest[r, i] = near[i]
    return keep, nearest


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
