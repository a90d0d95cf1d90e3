"""A compiled kernel of the joint-by-joint sub-policies' update: from the heads' outputs
to the gradient of the loss in them, in one call.

:func:`~modrobot.learning.mlsh.gradients.joint_grads` runs it per minibatch: picking each
sample's head, the odd pair of branches, the Gaussian log-probabilities and entropy,
PPO's clipped surrogate and their gradients are a few operations on each of the
minibatch's (sample, joint slot) pairs, which as torch operations on tensors of a few
thousand numbers cost more in calls than in arithmetic (about 150 µs a minibatch against
25 here, the arrays' conversion included). The arithmetic runs in float64 and its
results are stored in the inputs' type; torch's rules are kept where they pick a side
(the minimum's and the clamps' gradients).

This module imports numba; the first training after install compiles it (about 1.3 s)
and numba's on-disk cache serves later processes.
"""

from __future__ import annotations

import math

import numpy as np

from ..._compiled import kernel

LOG_2PI = math.log(2.0 * math.pi)


@kernel(nogil=True, error_model="numpy")
def joint_head(
    out: np.ndarray,
    which: np.ndarray,
    action: np.ndarray,
    mask: np.ndarray,
    old_logp: np.ndarray,
    advantages: np.ndarray,
    log_std: np.ndarray,
    clip: float,
    ent_coef: float,
    max_log_ratio: float,
) -> tuple[float, float, np.ndarray, np.ndarray, np.ndarray]:  # pragma: no cover
    """The loss of a minibatch from its heads' outputs and the loss' gradients.

    Args:
        out: Every head's output at every row, (2, n, a, k): branch, sample, slot, head.
        which: The sub-policy of each sample, (n,); ``action``, ``mask`` (n, a).
        old_logp, advantages: (n,) (the advantages normalized).
        log_std: The sub-policies' log standard deviations, (k, 1).

    Returns:
        ``(loss, fraction, dlog_std, do, dout)``: the clipped surrogate minus
        ``ent_coef`` times the mean entropy, the clipped fraction, d loss / d log_std (k,
        1), d loss / d each row's own head output (2, n, a), and d loss / d ``out``
        (2 n a, k: zero but in each sample's head).
    """
    n, a_dim, k = out.shape[1], out.shape[2], out.shape[3]
    dtype = out.dtype
    dlog_std = np.zeros((k, 1), dtype=dtype)
    do = np.empty((2, n, a_dim), dtype=dtype)
    dout = np.zeros((2 * n * a_dim, k), dtype=dtype)
    z = np.empty(a_dim)
    surrogate = 0.0
    entropy = 0.0
    clipped = 0
    for s in range(n):
        w = which[s]
        ls = np.float64(log_std[w, 0])
        inv = math.exp(-ls)
        logp = 0.0
        real = 0.0
        for a in range(a_dim):
            m = np.float64(mask[s, a])
            # the branches' difference in the inputs' type, as the networks compute it
            # (halving it is exact in either type)
            mu = 0.5 * np.float64(out[0, s, a, w] - out[1, s, a, w])
            z[a] = (np.float64(action[s, a]) - mu) * inv
            logp -= (ls + 0.5 * LOG_2PI + 0.5 * z[a] * z[a]) * m
            real += m
        entropy += (ls + 0.5 * (1.0 + LOG_2PI)) * real
        log_ratio = logp - np.float64(old_logp[s])
        bounded = min(max(log_ratio, -max_log_ratio), max_log_ratio)
        ratio = math.exp(bounded)
        ratio_clipped = min(max(ratio, 1.0 - clip), 1.0 + clip)
        adv = np.float64(advantages[s])
        unclipped, kept = ratio * adv, ratio_clipped * adv
        surrogate += min(unclipped, kept)
        if ratio_clipped != ratio:
            clipped += 1
        # the minimum's gradient goes to its smaller side (on a tie, the whole: the
        # clamp passes its half too); the clamps pass it within their bounds
        live = unclipped <= kept and bounded == log_ratio
        dlogp = -unclipped / n if live else 0.0
        dls = 0.0
        for a in range(a_dim):
            m = np.float64(mask[s, a])
            dl = dlogp * m
            dmu = dl * z[a] * inv
            dls += (z[a] * z[a] - 1.0) * dl - ent_coef / n * m
            do[0, s, a] = 0.5 * dmu
            do[1, s, a] = -0.5 * dmu
            dout[s * a_dim + a, w] = do[0, s, a]
            dout[(n + s) * a_dim + a, w] = do[1, s, a]
        dlog_std[w, 0] += dls
    loss = -surrogate / n - ent_coef * entropy / n
    return loss, clipped / n, dlog_std, do, dout


def warm() -> None:
    """Compile, or load from numba's cache, :func:`joint_head` for float32 and float64."""
    for dtype in (np.float32, np.float64):
        joint_head(
            np.zeros((2, 1, 1, 1), dtype=dtype), np.zeros(1, dtype=np.int64),
            np.zeros((1, 1), dtype=dtype), np.ones((1, 1), dtype=dtype),
            np.zeros(1, dtype=dtype), np.zeros(1, dtype=dtype),
            np.zeros((1, 1), dtype=dtype), 0.2, 0.0, 20.0,
        )  # fmt: skip
