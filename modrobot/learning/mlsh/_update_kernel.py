"""Compiled kernels of the updates: the passes over a minibatch's rows between its
matrix products, fused.

Every update's hidden layers take :func:`tanh32_`, ``tanh`` in place over a float32
array (a rational function, one pass, vectorized), and the Gaussian sub-policies'
(:func:`~modrobot.learning.mlsh.gradients.subpolicy_grads`) take their log-probabilities,
entropy, clipped surrogate and its gradients from :func:`gaussian_surrogate`.
:func:`~modrobot.learning.mlsh.gradients.joint_grads` runs the joint-by-joint
sub-policies' per minibatch, with the products (the layers' and their gradients') left
to torch:

- :func:`masked_mean`: the first layer's context, each sample's mean over its real joint
  slots;
- :func:`joint_head`: from the second layer's activations on, each row's own head
  (its sample's sub-policy), the odd pair of branches, the Gaussian log-probabilities
  and entropy, PPO's clipped surrogate, and the gradient back to the second layer's
  pre-activations and the heads, in one pass over the rows;
- :func:`first_back`: the gradient through the first layer's ``tanh``, with the
  context's share, and the first layer's bias gradient.

As torch operations these are about 30 calls a minibatch, each a pass over arrays of
3,200 x 64 floats (about 800 kB, beyond a core's fastest caches), or over tensors of a
few thousand numbers that cost more in calls than in arithmetic. The per-sample
arithmetic of the surrogate runs in float64 and its results are stored in the inputs'
type; torch's rules are kept where they pick a side (the minimum's and the clamps'
gradients). Sums over rows (the heads' and the bias' gradients) are taken in float64.

This module imports numba; the first training after install compiles it (about 8 s,
2 s without the joint-by-joint kernels) and numba's on-disk cache serves later
processes.
"""

from __future__ import annotations

import math

import numpy as np

from ..._compiled import kernel

LOG_2PI = math.log(2.0 * math.pi)
FASTMATH = {"reassoc", "contract"}
"""The fused passes' float rules: sums may be reordered (the row dot products
vectorize), ``a * b + c`` may be one fused multiply-add; no other liberty (infinities
and NaNs keep their meaning)."""

TANH_CLAMP = np.float32(7.90531110763549805)
""":func:`_tanh32` holds its input to within this: its rational function is 0.99999976
there, within 3e-7 of ``tanh`` beyond it."""


@kernel(nogil=True, error_model="numpy", fastmath=FASTMATH, inline="always")
def _tanh32(x: np.float32) -> np.float32:  # pragma: no cover
    """``tanh`` of a float32 as a 13/6 rational function on ``[-7.905, 7.905]`` (the
    coefficients of Eigen's float32 ``tanh``), within 3e-7 of ``tanh`` everywhere: no
    call, so a loop of them vectorizes (205 k values in about 30-45 µs on one core). The
    rollouts' :func:`~modrobot.learning.mlsh._forward_kernel._tanh32` rounds exactly
    (float64 inside, for their parity with NumPy) and took 281 µs on the same values
    against 43: the update needs no such rounding (its gradients are autograd's to
    float32 rounding, not NumPy's bits)."""
    x = min(max(x, -TANH_CLAMP), TANH_CLAMP)
    x2 = x * x
    p = x2 * np.float32(-2.76076847742355e-16) + np.float32(2.00018790482477e-13)
    p = x2 * p + np.float32(-8.60467152213735e-11)
    p = x2 * p + np.float32(5.12229709037114e-08)
    p = x2 * p + np.float32(1.48572235717979e-05)
    p = x2 * p + np.float32(6.37261928875436e-04)
    p = x2 * p + np.float32(4.89352455891786e-03)
    p = x * p
    q = x2 * np.float32(1.19825839466702e-06) + np.float32(1.18534705686654e-04)
    q = x2 * q + np.float32(2.26843463243900e-03)
    q = x2 * q + np.float32(4.89352518554385e-03)
    return p / q


@kernel(nogil=True, error_model="numpy", fastmath=FASTMATH)
def tanh32_(v: np.ndarray) -> None:  # pragma: no cover
    """``v = tanh(v)`` in place, ``v`` a 1-d float32 array (:func:`_tanh32`)."""
    for i in range(v.shape[0]):
        v[i] = _tanh32(v[i])


@kernel(nogil=True, error_model="numpy", fastmath=FASTMATH)
def masked_mean(
    h: np.ndarray, mask: np.ndarray, inv_count: np.ndarray, out: np.ndarray
) -> None:  # pragma: no cover
    """``out[b, s] = sum of h[b, s, a] over the slots a with mask[s, a] != 0, times
    inv_count[s]``: ``h`` (2, n, a, hid), ``mask`` (n, a), ``out`` (2, n, hid)."""
    n, a_dim, hid = h.shape[1], h.shape[2], h.shape[3]
    for b in range(2):
        for s in range(n):
            o = out[b, s]
            for j in range(hid):
                o[j] = 0.0
            for a in range(a_dim):
                if mask[s, a] != 0:
                    r = h[b, s, a]
                    for j in range(hid):
                        o[j] += r[j]
            ic = inv_count[s]
            for j in range(hid):
                o[j] *= ic


@kernel(nogil=True, error_model="numpy", inline="always")
def _clipped(
    logp: float, old_logp: float, adv: float, clip: float, max_log_ratio: float, n: int
) -> tuple[float, int, float]:  # pragma: no cover
    """One sample's term of PPO's clipped surrogate (``min(r A, clip(r) A)``, the log
    ratio bounded by ``max_log_ratio`` first), whether its ratio was clipped, and d
    (the minibatch's loss, ``-mean`` of the terms over ``n``) / d ``logp``. torch's
    rules where they pick a side: the minimum's gradient goes to its smaller side (on a
    tie, the whole: the clamp passes its half too); the clamps pass it within their
    bounds."""
    log_ratio = logp - old_logp
    bounded = min(max(log_ratio, -max_log_ratio), max_log_ratio)
    ratio = math.exp(bounded)
    ratio_clipped = min(max(ratio, 1.0 - clip), 1.0 + clip)
    unclipped, kept = ratio * adv, ratio_clipped * adv
    live = unclipped <= kept and bounded == log_ratio
    return min(unclipped, kept), 1 if ratio_clipped != ratio else 0, -unclipped / n if live else 0.0


@kernel(nogil=True, error_model="numpy", fastmath=FASTMATH)
def joint_head(
    g: np.ndarray,
    heads_w: np.ndarray,
    heads_b: np.ndarray,
    which: np.ndarray,
    action: np.ndarray,
    mask: np.ndarray,
    old_logp: np.ndarray,
    advantages: np.ndarray,
    log_std: np.ndarray,
    clip: float,
    ent_coef: float,
    max_log_ratio: float,
    dz2: np.ndarray,
    dz2_ctx: np.ndarray,
) -> tuple[float, float, np.ndarray, np.ndarray, np.ndarray]:  # pragma: no cover
    """The loss of a minibatch from its second layer's activations, and the loss'
    gradients back to that layer's pre-activations and to the heads.

    Args:
        g: The second layer's activations, (2, n, a, hid): branch, sample, slot.
        heads_w, heads_b: The heads (each sub-policy's output layer plus the base),
            (k, hid) and (k,).
        which: The sub-policy of each sample, (n,); ``action``, ``mask`` (n, a).
        old_logp, advantages: (n,) (the advantages normalized).
        log_std: The sub-policies' log standard deviations, (k, 1).
        dz2, dz2_ctx: Written: d loss / d the pre-activations (2, n, a, hid), and their
            sums over each sample's slots (2, n, hid) (the context's share).

    Returns:
        ``(loss, fraction, dlog_std, dheads_w, dheads_b)``: the clipped surrogate minus
        ``ent_coef`` times the mean entropy, the clipped fraction, d loss / d log_std
        (k, 1), d loss / d the heads (k, hid) and (k,).
    """
    n, a_dim, hid = g.shape[1], g.shape[2], g.shape[3]
    k = heads_w.shape[0]
    dtype = g.dtype
    dlog_std = np.zeros((k, 1), dtype=dtype)
    dhw = np.zeros((k, hid))
    dhb = np.zeros(k)
    z = np.empty(a_dim)
    mu2 = np.empty((2, a_dim), dtype=dtype)
    surrogate = 0.0
    entropy = 0.0
    clipped = 0
    for s in range(n):
        w = which[s]
        hw = heads_w[w]
        for b in range(2):
            for a in range(a_dim):
                row = g[b, s, a]
                t = heads_b[w]
                for j in range(hid):
                    t += row[j] * hw[j]
                mu2[b, a] = t
        ls = np.float64(log_std[w, 0])
        inv = math.exp(-ls)
        logp = 0.0
        real = 0.0
        for a in range(a_dim):
            m = np.float64(mask[s, a])
            # the branches' difference in the inputs' type, as the networks compute it
            # (halving it is exact in either type)
            mu = 0.5 * np.float64(mu2[0, a] - mu2[1, a])
            z[a] = (np.float64(action[s, a]) - mu) * inv
            logp -= (ls + 0.5 * LOG_2PI + 0.5 * z[a] * z[a]) * m
            real += m
        entropy += (ls + 0.5 * (1.0 + LOG_2PI)) * real
        term, was_clipped, dlogp = _clipped(
            logp, np.float64(old_logp[s]), np.float64(advantages[s]), clip, max_log_ratio, n
        )
        surrogate += term
        clipped += was_clipped
        dls = 0.0
        for b in range(2):
            c = dz2_ctx[b, s]
            for j in range(hid):
                c[j] = 0.0
        dw = dhw[w]
        for a in range(a_dim):
            m = np.float64(mask[s, a])
            dl = dlogp * m
            dmu = dl * z[a] * inv
            dls += (z[a] * z[a] - 1.0) * dl - ent_coef / n * m
            for b in range(2):
                # d loss / d this row's head output: half of d mu, of either sign
                do = dtype.type(0.5 * dmu) if b == 0 else dtype.type(-0.5 * dmu)
                row = g[b, s, a]
                out = dz2[b, s, a]
                c = dz2_ctx[b, s]
                for j in range(hid):
                    gj = row[j]
                    v = do * hw[j] * (1 - gj * gj)
                    out[j] = v
                    c[j] += v
                    dw[j] += do * gj
                dhb[w] += do
        dlog_std[w, 0] += dls
    loss = -surrogate / n - ent_coef * entropy / n
    return loss, clipped / n, dlog_std, dhw.astype(dtype), dhb.astype(dtype)


@kernel(nogil=True, error_model="numpy", fastmath=FASTMATH)
def first_back(
    dh: np.ndarray,
    h: np.ndarray,
    ctx_back: np.ndarray,
    mask: np.ndarray,
    inv_count: np.ndarray,
) -> np.ndarray:  # pragma: no cover
    """The gradient through the first layer's ``tanh``, in place: ``dh`` (2, n, a, hid),
    d loss / d its activations ``h`` from the second layer's own product, becomes d loss
    / d its pre-activations, with the context's share (``ctx_back`` (2, n, hid) times
    ``inv_count[s]``, on the real slots) added first. Returns d loss / d its bias
    (hid,), summed in float64."""
    n, a_dim, hid = dh.shape[1], dh.shape[2], dh.shape[3]
    db1 = np.zeros(hid)
    for b in range(2):
        for s in range(n):
            cb = ctx_back[b, s]
            ic = inv_count[s]
            for a in range(a_dim):
                d = dh[b, s, a]
                hr = h[b, s, a]
                if mask[s, a] != 0:
                    for j in range(hid):
                        d[j] += cb[j] * ic
                for j in range(hid):
                    hj = hr[j]
                    v = d[j] * (1 - hj * hj)
                    d[j] = v
                    db1[j] += v
    return db1.astype(dh.dtype)


@kernel(nogil=True, error_model="numpy")
def gaussian_surrogate(
    mu: np.ndarray,
    log_std: np.ndarray,
    which: np.ndarray,
    action: np.ndarray,
    mask: np.ndarray,
    old_logp: np.ndarray,
    advantages: np.ndarray,
    clip: float,
    ent_coef: float,
    max_log_ratio: float,
) -> tuple[float, float, np.ndarray, np.ndarray]:  # pragma: no cover
    """The Gaussian sub-policies' clipped surrogate at their means, and its gradients.

    Args:
        mu: Each sample's mean action, (n, a).
        log_std: The sub-policies' log standard deviations, (k, a), or (k, 1) for one
            across the action's dimensions; ``k == 1``: one policy for every sample.
        which: The sub-policy of each sample, (n,); ``action``, ``mask`` (n, a).
        old_logp, advantages: (n,) (the advantages normalized).

    Returns:
        ``(loss, fraction, dmu, dlog_std)``: the surrogate minus ``ent_coef`` times the
        mean entropy, the clipped fraction, d loss / d ``mu`` (n, a) and d loss / d
        ``log_std``.
    """
    n, a_dim = mu.shape
    k, per = log_std.shape
    dtype = mu.dtype
    dmu = np.empty((n, a_dim), dtype=dtype)
    dls_sum = np.zeros((k, per))
    z = np.empty(a_dim)
    inv = np.empty(a_dim)
    surrogate = 0.0
    entropy = 0.0
    clipped = 0
    for s in range(n):
        w = which[s] if k > 1 else 0
        logp = 0.0
        for a in range(a_dim):
            ls = np.float64(log_std[w, a if per > 1 else 0])
            m = np.float64(mask[s, a])
            inv[a] = math.exp(-ls)
            z[a] = (np.float64(action[s, a]) - np.float64(mu[s, a])) * inv[a]
            logp -= (ls + 0.5 * LOG_2PI + 0.5 * z[a] * z[a]) * m
            entropy += (ls + 0.5 * (1.0 + LOG_2PI)) * m
        term, was_clipped, dlogp = _clipped(
            logp, np.float64(old_logp[s]), np.float64(advantages[s]), clip, max_log_ratio, n
        )
        surrogate += term
        clipped += was_clipped
        for a in range(a_dim):
            m = np.float64(mask[s, a])
            dl = dlogp * m
            dmu[s, a] = dl * z[a] * inv[a]
            dls_sum[w, a if per > 1 else 0] += (z[a] * z[a] - 1.0) * dl - ent_coef / n * m
    loss = -surrogate / n - ent_coef * entropy / n
    return loss, clipped / n, dmu, dls_sum.astype(dtype)


def warm(joint: bool = True) -> None:
    """Compile, or load from numba's cache, :func:`tanh32_` and
    :func:`gaussian_surrogate` (every update's), and with ``joint`` the joint-by-joint
    update's kernels, for float32 and float64."""
    tanh32_(np.zeros(1, dtype=np.float32))
    for dtype in (np.float32, np.float64):
        one = np.zeros((1, 1), dtype=dtype)
        gaussian_surrogate(
            one, one, np.zeros(1, dtype=np.int64), one, np.ones((1, 1), dtype=dtype),
            np.zeros(1, dtype=dtype), np.zeros(1, dtype=dtype), 0.2, 0.0, 20.0,
        )  # fmt: skip
    if not joint:
        return
    for dtype in (np.float32, np.float64):
        h = np.zeros((2, 1, 1, 1), dtype=dtype)
        mask = np.ones((1, 1), dtype=dtype)
        inv = np.ones(1, dtype=dtype)
        masked_mean(h, mask, inv, np.zeros((2, 1, 1), dtype=dtype))
        joint_head(
            h, np.zeros((1, 1), dtype=dtype), np.zeros(1, dtype=dtype),
            np.zeros(1, dtype=np.int64), np.zeros((1, 1), dtype=dtype), mask,
            np.zeros(1, dtype=dtype), np.zeros(1, dtype=dtype),
            np.zeros((1, 1), dtype=dtype), 0.2, 0.0, 20.0,
            np.zeros((2, 1, 1, 1), dtype=dtype), np.zeros((2, 1, 1), dtype=dtype),
        )  # fmt: skip
        first_back(np.zeros((2, 1, 1, 1), dtype=dtype), h, np.zeros((2, 1, 1), dtype=dtype),
                   mask, inv)  # fmt: skip
