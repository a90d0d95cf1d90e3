"""A compiled kernel of :meth:`~modrobot.learning.mlsh.flat.FlatParams.clip_and_step`:
the gradient-norm clipping and the Adam step of every owner in one pass over its flat
parameters.

As torch operations the step is about 10 calls over vectors of some 10,000 numbers,
which cost more in calls than in arithmetic (about 40 µs a step alone, 110 in a busy
update, against 7 here). The step is Adam's (:meth:`~modrobot.learning.mlsh.adam.Adam.
step`'s formulas) in the parameters' type; the gradient's norm is summed in float64.

This module imports numba; numba's on-disk cache serves it after the first training.
"""

from __future__ import annotations

import math

import numpy as np

from ..._compiled import kernel


@kernel(nogil=True, error_model="numpy", fastmath={"reassoc", "contract"})
def clip_and_adam(
    flat: np.ndarray,
    exp_avg: np.ndarray,
    exp_avg_sq: np.ndarray,
    grad: np.ndarray,
    max_norm: float,
    lr: float,
    beta1: float,
    beta2: float,
    eps: float,
    bias1: np.ndarray,
    bias2_sqrt: np.ndarray,
) -> None:  # pragma: no cover
    """Each row (owner) of ``grad`` (owners, size) scaled to norm ``max_norm`` at most
    (as ``clip_grad_norm_``: by ``max_norm / (norm + 1e-6)`` when that is below 1), then
    one Adam step of that row of ``flat`` on its moments ``exp_avg`` and ``exp_avg_sq``
    (updated in place), ``bias1`` and ``bias2_sqrt`` each row's bias corrections
    ``1 - beta1^t`` and ``sqrt(1 - beta2^t)``."""
    rows, size = flat.shape
    for r in range(rows):
        g = grad[r]
        total = 0.0
        for i in range(size):
            gi = np.float64(g[i])
            total += gi * gi
        one = g.dtype.type(1.0)
        scale = g.dtype.type(min(max_norm / (math.sqrt(total) + 1e-6), 1.0))
        step = g.dtype.type(-(lr / bias1[r]))
        inv_bias2 = g.dtype.type(1.0 / bias2_sqrt[r])
        w1, b2, w2 = g.dtype.type(1.0 - beta1), g.dtype.type(beta2), g.dtype.type(1.0 - beta2)
        e = g.dtype.type(eps)
        p, m, v = flat[r], exp_avg[r], exp_avg_sq[r]
        for i in range(size):
            # a NaN norm makes every step NaN, as clip_grad_norm_'s scale does
            gi = g[i] if scale >= one else g[i] * scale
            mi = m[i] + w1 * (gi - m[i])
            vi = v[i] * b2 + w2 * gi * gi
            m[i] = mi
            v[i] = vi
            p[i] += step * mi / (math.sqrt(vi) * inv_bias2 + e)


def warm() -> None:
    """Compile, or load from numba's cache, :func:`clip_and_adam` for float32 and
    float64."""
    for dtype in (np.float32, np.float64):
        a = np.zeros((1, 1), dtype=dtype)
        clip_and_adam(
            a, a.copy(), a.copy(), a.copy(), 1.0, 1e-3, 0.9, 0.999, 1e-8,
            np.ones(1), np.ones(1),
        )  # fmt: skip
