"""Adam on the rows of the packed parameter tensor that a step actually rendered.

Each optimisation step renders one view: the rows it can see are gathered into small leaf tensors
(one per parameter, :class:`steps.mapping.gaussians.RowLeaves`), differentiated, and only the rows
that touched a pixel (``n_pixels > 0``) get an Adam update, with per-row step counts for the bias
correction ("selective" / sparse Adam as in gsplat). Rows out of view keep their moments, so the
cost of a step is proportional to the Gaussians in view, not to the map. Learning rates are per
column (per parameter kind). On the CPU one fused Numba kernel does the update (rows are unique,
so its parallel loop has no races); elsewhere PyTorch ops.
"""

from __future__ import annotations

import math

import numba
import numpy as np
import torch
from torch import Tensor

from .gaussians import BASE_COLUMNS, COLOURS, LOG_RADII, LOGIT_OPACITIES, MEANS, SEMANTIC_LOGITS
from .params import LearningRates


def column_learning_rates(lr: LearningRates, num_classes: int, device=None) -> Tensor:
    """[8 + C] learning rate of each packed column."""
    out = torch.empty(BASE_COLUMNS + num_classes, device=device)
    out[MEANS] = lr.means
    out[COLOURS] = lr.colours
    out[LOG_RADII] = lr.log_radii
    out[LOGIT_OPACITIES] = lr.logit_opacities
    out[SEMANTIC_LOGITS] = lr.semantic_logits
    return out


@numba.njit(parallel=True, cache=True)
def _adam_rows(data, m, v, t, rows, grad, lr, b1, b2, eps):  # pragma: no cover - compiled
    for k in numba.prange(rows.shape[0]):
        r = rows[k]
        tt = t[r] + 1.0
        t[r] = tt
        bc1 = 1.0 - b1**tt
        bc2 = 1.0 - b2**tt
        for j in range(data.shape[1]):
            g = grad[k, j]
            mj = b1 * m[r, j] + (1.0 - b1) * g
            vj = b2 * v[r, j] + (1.0 - b2) * g * g
            m[r, j] = mj
            v[r, j] = vj
            data[r, j] -= lr[j] * (mj / bc1) / (math.sqrt(vj / bc2) + eps)


class SelectiveAdam:
    def __init__(self, lr_columns: Tensor, eps: float = 1e-15, betas: tuple[float, float] = (0.9, 0.999)):
        self.lr = lr_columns  # [D]
        self.eps = eps
        self.b1, self.b2 = betas
        d = lr_columns.shape[0]
        self.m = torch.zeros((0, d), device=lr_columns.device)  # [N, D]
        self.v = torch.zeros((0, d), device=lr_columns.device)  # [N, D]
        self.t = torch.zeros(0, dtype=torch.float32, device=lr_columns.device)  # [N] steps taken

    def resize(self, n: int) -> None:
        """Grow the state to ``n`` rows (new Gaussians start with zero moments)."""
        extra = n - self.m.shape[0]
        if extra > 0:
            d = self.m.shape[1]
            self.m = torch.cat([self.m, self.m.new_zeros((extra, d))])
            self.v = torch.cat([self.v, self.v.new_zeros((extra, d))])
            self.t = torch.cat([self.t, self.t.new_zeros(extra)])

    @torch.no_grad()
    def step(self, data: Tensor, rows: Tensor, grad: Tensor) -> None:
        """Update ``data[rows]`` in place with gradients ``grad`` [len(rows), D]; ``rows`` unique."""
        if rows.numel() == 0:
            return
        if data.device.type == "cpu" and data.dtype == torch.float32 and data.is_contiguous():
            _adam_rows(data.numpy(), self.m.numpy(), self.v.numpy(), self.t.numpy(),
                       rows.numpy().astype(np.int64, copy=False), grad.detach().contiguous().float().numpy(),
                       self.lr.numpy(), self.b1, self.b2, self.eps)
            return
        self.step_torch(data, rows, grad)

    @torch.no_grad()
    def step_torch(self, data: Tensor, rows: Tensor, grad: Tensor) -> None:
        """The same update with PyTorch ops (any device)."""
        m = self.m[rows].mul_(self.b1).add_(grad, alpha=1 - self.b1)
        v = self.v[rows].mul_(self.b2).addcmul_(grad, grad, value=1 - self.b2)
        t = self.t[rows] + 1
        bc1 = (1 - self.b1 ** t)[:, None]
        bc2 = (1 - self.b2 ** t)[:, None]
        update = self.lr * (m / bc1) / ((v / bc2).sqrt() + self.eps)
        data[rows] -= update
        self.m[rows] = m
        self.v[rows] = v
        self.t[rows] = t
