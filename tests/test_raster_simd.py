"""The explicit-vector layer (steps.raster.numba.simd) against NumPy, and the rasterizer's
one-row-per-vector path (machines without AVX-512) against the reference."""

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numba
import numpy as np
import pytest

from steps.raster.numba import common
from steps.raster.numba.simd import (vcount, vfill, vfold, vget, vload, vload16, vmin, vselect,
                                     vset, vstore, vstore16, vsum, vsum8)

REPO = Path(__file__).resolve().parents[1]


@numba.njit
def _ops8(a, b, out):
    x = vload(a, 0)
    y = vload(b, 3)  # an unaligned start
    z = x * y + 2.0 - x / y
    m = (x < y) & ~(z > 3.0) | (x >= 1.5) ^ (y <= -1.0)
    vstore(out, 0, vselect(m, z, -x))
    vstore(out, 8, vmin(x, y))
    vstore(out, 16, 1.0 - x)
    vstore(out, 24, vfill(x, 7))
    vstore(out, 32, vsum8(x, y, z, -x, x * x, y - 1, z + z, x - y))
    vstore(out, 40, vset(x, 5, 42.0))
    return vsum(x), vcount(m), vget(y, 3)


@numba.njit
def _ops16(a, out):
    x = vload16(a, 0)
    m = x > 0
    vstore16(out, 0, vselect(m, x * 2.0, vfill(x, -1.0)))
    vstore(out, 16, vfold(x))
    return vsum(x), vcount(m)


def _pairwise_sum(x):
    """The order vsum promises: halves added until one lane is left."""
    x = x.copy()
    while x.shape[0] > 1:
        half = x.shape[0] // 2
        x = x[:half] + x[half:]
    return x[0]


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_vector_ops_match_numpy(dtype):
    rng = np.random.default_rng(0)
    a = rng.standard_normal(8).astype(dtype)
    b = rng.standard_normal(16).astype(dtype)
    out = np.zeros(48, dtype)
    total, count, lane = _ops8(a, b, out)
    x, y = a, b[3:11]
    z = x * y + dtype(2.0) - x / y
    m = (x < y) & ~(z > 3.0) | (x >= 1.5) ^ (y <= -1.0)
    tol = dict(rtol=1e-6 if dtype == np.float32 else 1e-14, atol=0)
    np.testing.assert_allclose(out[:8], np.where(m, z, -x), **tol)  # FMA may round once less
    np.testing.assert_array_equal(out[8:16], np.minimum(x, y))
    np.testing.assert_array_equal(out[16:24], dtype(1.0) - x)
    np.testing.assert_array_equal(out[24:32], np.full(8, 7, dtype))
    sums = [v.sum(dtype=np.float64) for v in (x, y, z, -x, x * x, y - 1, z + z, x - y)]
    np.testing.assert_allclose(out[32:40], sums, rtol=1e-5 if dtype == np.float32 else 1e-13,
                               atol=1e-6)
    np.testing.assert_array_equal(out[40:48], np.where(np.arange(8) == 5, dtype(42.0), x))
    assert total == _pairwise_sum(x)  # bitwise: a fixed order
    assert count == m.sum()
    assert lane == y[3]

    a16 = rng.standard_normal(16).astype(dtype)
    out16 = np.zeros(24, dtype)
    total16, count16 = _ops16(a16, out16)
    np.testing.assert_array_equal(out16[:16], np.where(a16 > 0, 2 * a16, -1))
    np.testing.assert_array_equal(out16[16:], a16[:8] + a16[8:])
    assert total16 == _pairwise_sum(a16)
    assert count16 == (a16 > 0).sum()


@numba.njit
def _vector_falloff(dx2, dy2, s, out):
    """The splat loops' falloff on vectors, from the per-column and per-row parts they use."""
    for j in range(0, dx2.shape[0], 8):
        c = vload(dx2, j)
        r = vload(dy2, j)
        tc = c * (s * -0.125) + common._EXP_SHIFT
        g = common.falloff(r * (s * -0.125) + tc, c, r, s)
        vstore(out, j, g * common.falloff_scale(s))


def test_vector_falloff_matches_exp():
    """The kernels' falloff on vectors: fexp's accuracy in float32 (the same polynomial, its
    argument split into column and row parts), math.exp lane by lane in float64."""
    rng = np.random.default_rng(0)
    n = 8 * 20000
    s = 0.37
    d2 = np.linspace(0.0, 5.5 / s, n)  # falloff arguments -s d2 in [-5.5, 0]
    split = rng.uniform(0.0, 1.0, n)
    dx2 = (d2 * split).astype(np.float32)
    dy2 = (d2 * (1.0 - split)).astype(np.float32)
    out = np.empty_like(dx2)
    _vector_falloff(dx2, dy2, np.float32(s), out)
    x = -np.float64(np.float32(s)) * (dx2.astype(np.float64) + dy2.astype(np.float64))
    rel = out.astype(np.float64) / np.exp(x) - 1.0
    inner = x >= -4.5
    assert np.abs(rel[inner]).max() < 1.1e-6
    assert np.abs(rel).max() < 5e-6
    dx64, dy64 = dx2.astype(np.float64), dy2.astype(np.float64)
    out64 = np.empty_like(dx64)
    _vector_falloff(dx64, dy64, s, out64)
    np.testing.assert_array_equal(out64, [math.exp(-s * (a + b)) for a, b in zip(dx64, dy64)])


_ONE_ROW_CHECK = """
import json, sys, torch
sys.path.insert(0, {repo!r})
from steps.raster.numba import common
from steps.raster.scenes import pinhole_camera, random_scene
from tests.test_raster_numba import render_with_grads
out = {{"rows": common.ROWS_PER_VECTOR, "errors": {{}}}}
cam = pinhole_camera(37, 29)
scene = random_scene(400, n_classes=3, seed=4, width=37)
ref_img, ref_grads, _ = render_with_grads(scene, cam, "reference")
img, grads, _ = render_with_grads(scene, cam, "numba")
for name, ref, got in [*((k, ref_img[k], img[k]) for k in ref_img),
                       *(("grad " + k, ref_grads[k], grads[k]) for k in ref_grads)]:
    out["errors"][name] = float((got - ref).norm() / ref.norm().clamp_min(1e-30))
print(json.dumps(out))
"""


def test_one_row_per_vector_path_matches_the_reference(tmp_path):
    """Where Numba compiles without AVX-512 the splat loops take one tile row per vector. This
    machine has AVX-512, so that path runs in a subprocess compiled for Haswell (AVX2), with a
    cache of its own; it must agree with the reference as the default path does."""
    env = dict(os.environ, NUMBA_CPU_NAME="haswell", NUMBA_CACHE_DIR=str(tmp_path / "cache"))
    env.pop("NUMBA_CPU_FEATURES", None)
    proc = subprocess.run([sys.executable, "-c", _ONE_ROW_CHECK.format(repo=str(REPO))],
                          capture_output=True, text=True, env=env, cwd=REPO, timeout=900)
    assert proc.returncode == 0, proc.stderr[-3000:]
    result = json.loads(proc.stdout.strip().splitlines()[-1])
    assert result["rows"] == 1
    bad = {k: v for k, v in result["errors"].items() if not v <= 1e-5}
    assert not bad, bad
