"""The Numba projection's activations (steps.raster.numba.math) against float64 NumPy and PyTorch."""

import math

import numpy as np
import pytest
import torch
from numba import njit

from steps.raster.numba.math import (EXP32_MAX, EXP32_MIN, act_exp, log_sigmoid, sigmoid,
                                     softmax_rows)


@njit
def _apply(x):
    """(exp, sigmoid, log sigmoid) of every element, in the dtype of x."""
    e = np.empty_like(x)
    s = np.empty_like(x)
    ls = np.empty_like(x)
    for i in range(x.shape[0]):
        e[i] = act_exp(x[i])
        s[i] = sigmoid(x[i])
        ls[i] = log_sigmoid(x[i])
    return e, s, ls


def _ulps(got: np.ndarray, exact: np.ndarray) -> np.ndarray:
    """|got - exact| in units of float32's spacing at the exact value."""
    return np.abs(got.astype(np.float64) - exact) / np.spacing(exact.astype(np.float32))


def test_float32_exp_is_within_one_ulp():
    x = np.linspace(EXP32_MIN, EXP32_MAX, 1_000_003, dtype=np.float32)
    e, _, _ = _apply(x)
    assert _ulps(e, np.exp(x.astype(np.float64))).max() < 1.0


def test_float32_sigmoid_and_log_sigmoid():
    x = np.concatenate([np.linspace(-40, 40, 400_001, dtype=np.float32),
                        np.float32([-1e-30, 0.0, 1e-30])])
    _, s, ls = _apply(x)
    xd = x.astype(np.float64)
    exact_s = 1.0 / (1.0 + np.exp(-xd))
    assert np.max(np.abs(s - exact_s) / exact_s) < 3e-7
    exact_ls = np.minimum(xd, 0.0) - np.log1p(np.exp(-np.abs(xd)))
    assert np.max(np.abs(ls - exact_ls)) < 1e-6  # the faint-splat boxes add a 1e-5 margin
    assert ls[-2] == pytest.approx(-math.log(2.0), abs=1e-7)


def test_float32_ends_of_the_range():
    x = np.float32([np.nan, np.inf, -np.inf, EXP32_MIN - 1, EXP32_MAX + 1, 0.0, -100.0, 100.0])
    e, s, ls = _apply(x)
    assert np.isnan(e[0]) and np.isnan(s[0]) and np.isnan(ls[0])
    np.testing.assert_array_equal(e[1:6], [np.inf, 0.0, 0.0, np.inf, 1.0])
    np.testing.assert_array_equal(s[[1, 2, 4, 5, 6, 7]], [1.0, 0.0, 1.0, 0.5, 0.0, 1.0])
    assert s[3] == pytest.approx(math.exp(EXP32_MIN - 1), rel=1e-6)  # 1 / (1 + e^88)
    assert ls[1] == 0.0 and ls[2] == -np.inf and ls[6] == pytest.approx(-100.0)
    assert ls[7] == 0.0


def test_float64_uses_the_exact_functions():
    x = np.linspace(-30, 30, 10_001)
    e, s, ls = _apply(x)
    np.testing.assert_array_equal(e, [math.exp(v) for v in x])
    np.testing.assert_array_equal(s, [1.0 / (1.0 + math.exp(-v)) for v in x])
    np.testing.assert_allclose(ls, np.minimum(x, 0) - np.log1p(np.exp(-np.abs(x))), rtol=1e-15,
                               atol=1e-15)


@pytest.mark.parametrize("n_classes", [1, 2, 7, 16])
def test_softmax_rows_against_float64(n_classes):
    rng = np.random.default_rng(n_classes)
    logits = (rng.standard_normal((5000, n_classes)) * 6.0).astype(np.float32)
    logits[7] = 100.0  # exp(100) overflows float32: only exp(l - max) keeps the row finite
    logits[8, 0] = -90.0  # an exponential below exp32's range
    exact = np.exp(logits.astype(np.float64) - logits.max(1, keepdims=True))
    exact /= exact.sum(1, keepdims=True)
    probs = np.full_like(logits, -1.0)
    softmax_rows(logits, 3, 4003, probs)  # a row range, as one projection chunk
    assert np.all(probs[:3] == -1.0) and np.all(probs[4003:] == -1.0)
    got = probs[3:4003].astype(np.float64)
    assert np.abs(got - exact[3:4003]).max() < 4e-7
    np.testing.assert_allclose(got.sum(1), 1.0, atol=1e-6)
    probs64 = np.empty(logits.shape)
    softmax_rows(logits.astype(np.float64), 0, 5000, probs64)
    expected = torch.softmax(torch.from_numpy(logits.astype(np.float64)), 1).numpy()
    np.testing.assert_allclose(probs64, expected, rtol=1e-14, atol=1e-300)


def test_softmax_rows_nan():
    logits = np.float32([[0.0, np.nan, 1.0], [1.0, 2.0, 3.0], [np.nan, 0.0, 0.0]])
    probs = np.empty_like(logits)
    softmax_rows(logits, 0, 3, probs)
    assert np.all(np.isnan(probs[0])) and np.all(np.isnan(probs[2]))
    assert np.all(np.isfinite(probs[1]))
