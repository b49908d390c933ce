"""Projection, culling and the per-splat table (the operations and their order are those of
:mod:`steps.raster.projection`), and the projection's chain rule for the backward.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from .binning import _count_chunk
from .common import (_OPTS_IEEE, N_TAB, PROJECT_CHUNK, T_CUT2, T_F0, T_O, T_R, T_S, T_U, T_V,
                     T_Y0, T_Y1)
from .math import act_exp, log_sigmoid, sigmoid, softmax_rows


_LOG_MARGIN = 1e-5  # added to 2 log(o / alpha_min): more than twice log_sigmoid's float32 error


@njit(inline="always", **_OPTS_IEEE)
def _box(u, v, r, o, log_o, z, width, height, near, cutoff, alpha_min, log_amin, o_faint,
         min_radius):  # pragma: no cover - compiled
    """(visible, x0, x1, y0, y1) of one splat: its pixel box [x0, x1] x [y0, y1] where it can
    reach alpha >= alpha_min inside the cutoff; (0, -1, 0, -1) for splats culled before the box
    (behind the near plane, too small or faint, non-finite). Branch-free, so that LLVM
    vectorises the loop around it: its inputs are replaced by 0 where they are culled (nothing
    non-finite reaches the conversions to integers), and the faint case is a select."""
    ok = (z > near) & (r >= min_radius) & (o >= alpha_min)
    ok = ok & (abs(u) < np.inf) & (abs(v) < np.inf) & (abs(r) < np.inf)
    uf = np.float64(u) if ok else 0.0
    vf = np.float64(v) if ok else 0.0
    rf = np.float64(r) if ok else 0.0
    # alpha >= alpha_min needs |d|^2 <= 2 r^2 log(o / alpha_min): a tighter box for faint
    # splats (o_faint = alpha_min exp(cutoff^2 / 2)); the per-pixel tests stay the exact
    # criterion, the box only has to contain them.
    k2_faint = 2.0 * ((np.float64(log_o) if ok else log_amin) - log_amin) + _LOG_MARGIN
    k2 = max(k2_faint if o < o_faint else np.float64(cutoff * cutoff), 0.0)
    reach = rf * math.sqrt(k2) * (1.0 + 1e-5) + 1e-5
    x0 = max(math.ceil(min(max(uf - reach - 0.5, -1.0), width + 1.0)), 0)
    x1 = min(math.floor(min(max(uf + reach - 0.5, -1.0), width + 1.0)), width - 1)
    y0 = max(math.ceil(min(max(vf - reach - 0.5, -1.0), height + 1.0)), 0)
    y1 = min(math.floor(min(max(vf + reach - 0.5, -1.0), height + 1.0)), height - 1)
    visible = ok & (x0 <= x1) & (y0 <= y1)
    return (visible, x0 if ok else 0, x1 if ok else -1, y0 if ok else 0,
            y1 if ok else -1)


@njit(inline="always", **_OPTS_IEEE)
def _table_row(i, u, v, r, o, f0, f1, f2, f3, visible, y0, y1, cutoff,
               tab):  # pragma: no cover - compiled
    """Splat i's table row (see T_*)."""
    cr = cutoff * r
    one = tab.dtype.type(1.0)
    tab[i, T_U] = u
    tab[i, T_V] = v
    tab[i, T_S] = one / (r * r + r * r) if visible else 0.0
    tab[i, T_CUT2] = cr * cr
    tab[i, T_O] = o
    tab[i, T_R] = r
    tab[i, T_F0] = f0
    tab[i, T_F0 + 1] = f1
    tab[i, T_F0 + 2] = f2
    tab[i, T_F0 + 3] = f3
    tab[i, T_Y0] = y0
    tab[i, T_Y1] = y1
    for c in range(T_Y1 + 1, N_TAB):
        tab[i, c] = 0.0


N_CAM = 17  # camera vector: K00, K01, K02, K11, K12, then the top 3 rows of world_to_camera


@njit(inline="always", **_OPTS_IEEE)
def _project_one(means, i, cam, near):  # pragma: no cover - compiled
    """Camera point (p0, p1, z), safe depth z_safe and normalised coordinates of Gaussian i."""
    x = means[i, 0]
    y = means[i, 1]
    zw = means[i, 2]
    p0 = cam[5] * x + cam[6] * y + cam[7] * zw + cam[8]
    p1 = cam[9] * x + cam[10] * y + cam[11] * zw + cam[12]
    z = cam[13] * x + cam[14] * y + cam[15] * zw + cam[16]
    zs = z if z > near else means.dtype.type(1.0)
    return p0, p1, z, zs, p0 / zs, p1 / zs


@njit(**_OPTS_IEEE)
def _project_chunk(i0, i1, means, log_radii, logits, colours, sem_logits, cam, width, height,
                   near, cutoff, alpha_min, min_radius, tab, boxes, visible, depths, radii2d,
                   opacities, probs, n_tiles_x, n_tiles_y, cells,
                   counts):  # pragma: no cover - compiled
    """:func:`project_and_cull` for splats i0 .. i1 - 1, in four loops: the activations (and
    the class softmax, :func:`steps.raster.numba.math.softmax_rows`), the
    projection and the boxes branch-free and vectorised by LLVM (the exponentials, divisions,
    roundings and square roots), then the table rows (scalar stores); then the chunk's entries
    are counted per tile into ``counts`` [T] (:func:`_count_chunk`, with the scratch grid
    ``cells``) while its boxes are in cache. Returns the chunk's number of entries. A function
    of its own, called per chunk from the parallel loop, with unsigned indices: written as
    prange loops, or with signed indices (wrap-around selects), the box loop is not vectorised
    and costs twice as much. The activations have a loop of their own: inside the projection
    loop they made the chunk 2-3x slower."""
    focal = means.dtype.type(0.5) * (cam[0] + cam[3])
    log_amin = math.log(alpha_min)
    o_faint = alpha_min * math.exp(0.5 * cutoff * cutoff)
    a = np.uint64(i0)
    b = np.uint64(i1)
    us = np.empty(i1 - i0, means.dtype)  # by position in the chunk
    vs = np.empty(i1 - i0, means.dtype)
    log_os = np.empty(i1 - i0, means.dtype)
    flat_boxes = boxes.reshape(-1)
    for i in range(a, b):
        radii2d[i] = act_exp(log_radii[i])  # the radius, until the next loop divides it by z
        opacities[i] = sigmoid(logits[i])
        log_os[i - a] = log_sigmoid(logits[i])
    if sem_logits.shape[1] > 0:  # a guard in the callee made its loops 15% slower
        softmax_rows(sem_logits, i0, i1, probs)
    for i in range(a, b):
        p0, p1, z, zs, xn, yn = _project_one(means, i, cam, near)
        us[i - a] = cam[0] * xn + cam[1] * yn + cam[2]
        vs[i - a] = cam[3] * yn + cam[4]
        radii2d[i] = focal * radii2d[i] / zs
        depths[i] = z
    for i in range(a, b):
        vis, x0, x1, y0, y1 = _box(us[i - a], vs[i - a], radii2d[i], opacities[i],
                                   log_os[i - a], depths[i], width, height, near, cutoff,
                                   alpha_min, log_amin, o_faint, min_radius)
        visible[i] = vis
        q = np.uint64(4) * i
        flat_boxes[q] = x0
        flat_boxes[q + np.uint64(1)] = x1
        flat_boxes[q + np.uint64(2)] = y0
        flat_boxes[q + np.uint64(3)] = y1
    for i in range(a, b):
        _table_row(i, us[i - a], vs[i - a], radii2d[i], opacities[i], colours[i, 0],
                   colours[i, 1], colours[i, 2], depths[i], visible[i], boxes[i, 2], boxes[i, 3],
                   cutoff, tab)
    return _count_chunk(boxes, visible, i0, i1, n_tiles_x, n_tiles_y, cells, counts)


@njit(parallel=True, **_OPTS_IEEE)
def project_and_cull(means, log_radii, logits, colours, sem_logits, cam, width, height, near,
                     cutoff, alpha_min, min_radius, tab, boxes, visible, depths, radii2d,
                     opacities, probs, n_tiles_x, n_tiles_y, counts,
                     chunk_entries):  # pragma: no cover - compiled
    """Project Gaussians (r = exp(log r), o = sigmoid(logit), mu2d = K E mu / z, r2d = f r / z,
    class probabilities softmax(semantic logits) [N, C], C >= 0) and fill the table, boxes,
    visibility, depths, radii2d, opacities and probs; count each chunk's
    (tile, splat) entries for :func:`bin_tiles`: counts [n_project_chunks(N), T] per chunk and
    tile, chunk_entries [n_project_chunks(N) + 1] the chunk totals from index 1 on. The
    activations are :mod:`steps.raster.numba.math`'s vectorisable ones (in float32 within 2 ulp
    of PyTorch's; the faint-splat boxes take log(o) from the logit directly)."""
    n = means.shape[0]
    for c in prange((n + PROJECT_CHUNK - 1) // PROJECT_CHUNK):
        cells = np.empty((n_tiles_y + 1) * (n_tiles_x + 1), np.int64)
        chunk_entries[c + 1] = _project_chunk(
            c * PROJECT_CHUNK, min(n, (c + 1) * PROJECT_CHUNK), means, log_radii, logits,
            colours, sem_logits, cam, width, height, near, cutoff, alpha_min, min_radius, tab,
            boxes, visible, depths, radii2d, opacities, probs, n_tiles_x, n_tiles_y, cells,
            counts[c])


@njit(**_OPTS_IEEE)
def _project_backward_chunk(i0, i1, means, radii2d, opacities, probs, cam, near, grads, g_means,
                            g_log_radii, g_logits, g_colours,
                            g_sem):  # pragma: no cover - compiled
    """The projection's chain rule for splats i0 .. i1 - 1, whose splat gradients are the rows
    of ``grads`` [i1 - i0, 4 + F] (by position in the chunk): one branch-free loop with
    unsigned indices (0.86-0.91 of the time of the prange loop over splats it replaced; LLVM
    vectorises it only with flat output arrays, which gained nothing more: the loop is bound by
    memory, not arithmetic), then the softmax backward of the class probabilities."""
    one = means.dtype.type(1.0)
    zero = means.dtype.type(0.0)
    a = np.uint64(i0)
    b = np.uint64(i1)
    for i in range(a, b):
        gu = grads[i - a, 0]
        gv = grads[i - a, 1]
        gr = grads[i - a, 2]
        go = grads[i - a, 3]
        p0, p1, z, zs, xn, yn = _project_one(means, i, cam, near)
        r2d = radii2d[i]
        g_xn = gu * cam[0]
        g_yn = gu * cam[1] + gv * cam[3]
        g_zs = -(g_xn * xn + g_yn * yn + gr * r2d) / zs  # xn = p0 / zs, yn, r2d = f r / zs
        g_p0 = g_xn / zs
        g_p1 = g_yn / zs
        g_z = grads[i - a, 4 + 3] + (g_zs if z > near else zero)  # the depth feature, and zs
        for c in range(3):  # p = E[:3, :3] mu + t
            g_means[i, c] = cam[5 + c] * g_p0 + cam[9 + c] * g_p1 + cam[13 + c] * g_z
        g_log_radii[i] = gr * r2d
        o = opacities[i]
        g_logits[i] = go * o * (one - o)
        for c in range(3):
            g_colours[i, c] = grads[i - a, 4 + c]
    n_c = probs.shape[1]
    if n_c > 0:
        for i in range(a, b):  # softmax backward: p (g - p . g)
            dot = zero
            for c in range(n_c):
                dot += probs[i, c] * grads[i - a, 8 + c]
            for c in range(n_c):
                g_sem[i, c] = probs[i, c] * (grads[i - a, 8 + c] - dot)
