"""Compiled kernels of the updates: the passes over a minibatch's rows between its
matrix products, fused.

Every update's hidden layers take :func:`tanh32_`, ``tanh`` in place over a float32
array (a rational function, one pass, vectorized), and their back passes
:func:`tanh_back` (with the bias' gradient). The value networks (the critic, the
masters' value heads: :func:`~modrobot.learning.mlsh.gradients.value_grads`) take their
output layer, loss and its gradients from :func:`value_head`, the masters' categorical
heads theirs from :func:`categorical_head`, and the Gaussian sub-policies'
(:func:`~modrobot.learning.mlsh.gradients.subpolicy_grads`) their log-probabilities,
entropy, clipped surrogate and its gradients from :func:`gaussian_surrogate`.
:func:`~modrobot.learning.mlsh.gradients.joint_grads` runs the joint-by-joint
sub-policies' per minibatch on the rows of the real joint slots only, packed
(:func:`pack_epoch`, every minibatch of an epoch in one pass), with the
products (the layers' and their gradients') left to torch:

- :func:`masked_mean`: the first layer's context, each sample's mean over its rows;
- :func:`add_context`: the context's share of the second layer added to each row, and
  ``tanh`` in the same pass;
- :func:`joint_head`: from the second layer's activations on, each row's own head
  (its sample's sub-policy), the odd pair of branches, the Gaussian log-probabilities
  and entropy, PPO's clipped surrogate, and the gradient back to the second layer's
  pre-activations and the heads, in one pass over the rows;
- :func:`first_back`: the gradient through the first layer's ``tanh``, with the
  context's share, and the first layer's bias gradient.

As torch operations these are about 30 calls a minibatch, each a pass over arrays of
2,800 x 64 floats (about 700 kB, beyond a core's fastest caches), or over tensors of a
few thousand numbers that cost more in calls than in arithmetic. The per-sample
arithmetic of the surrogates and the values runs in float64 and its results are stored
in the inputs' type; torch's rules are kept where they pick a side (the minimum's and
the clamps' gradients). Sums over rows (the heads' and the biases' gradients) are taken
in float64.

This module imports numba; the first training after install compiles it (about 10 s,
3 s without the joint-by-joint kernels) and numba's on-disk cache serves later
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


@kernel(nogil=True, error_model="numpy", inline="always")
def _slots(mask: np.ndarray, s: int) -> int:  # pragma: no cover
    """Sample ``s``'s real joint slots (``mask[s]`` not 0): its rows in a packed
    layout."""
    c = 0
    for a in range(mask.shape[1]):
        if mask[s, a] != 0:
            c += 1
    return c


@kernel(nogil=True, error_model="numpy")
def pack_epoch(
    feats: np.ndarray, order: np.ndarray, mask: np.ndarray, size: int, out: np.ndarray
) -> np.ndarray:  # pragma: no cover
    """An epoch's joint features, each minibatch's real slots packed: ``feats`` (2, N, a,
    F), the epoch's sample order (N,), ``mask`` (N, a) in the samples' own order, ``out``
    (2 R, F) for the R real slots of all samples, written. Minibatch ``i`` (samples
    ``order[i size:(i + 1) size]``) gets rows ``offsets[i]:offsets[i + 1]`` (returned,
    int64): its branches one after the other, in each its samples' real slots in order
    (:func:`rows_of`)."""
    n, a_dim = mask.shape
    f = feats.shape[3]
    count = (n + size - 1) // size
    offsets = np.zeros(count + 1, dtype=np.int64)
    r = 0
    for i in range(count):
        lo, hi = i * size, min(n, (i + 1) * size)
        for b in range(2):
            for p in range(lo, hi):
                s = order[p]
                for a in range(a_dim):
                    if mask[s, a] != 0:
                        for j in range(f):
                            out[r, j] = feats[b, s, a, j]
                        r += 1
        offsets[i + 1] = r
    return offsets


@kernel(nogil=True, error_model="numpy", fastmath=FASTMATH)
def masked_mean(
    h: np.ndarray, mask: np.ndarray, out: np.ndarray, inv_count: np.ndarray
) -> None:  # pragma: no cover
    """The first layer's context: ``out[b, s]`` (2, n, hid) the mean of sample ``s``'s
    rows of branch ``b`` in ``h`` (2 R, hid, packed as :func:`pack_epoch`), and
    ``inv_count[s]`` (n,) the inverse of its real slots' count (at least 1), in
    ``h``'s type."""
    n = mask.shape[0]
    hid = h.shape[1]
    half = h.shape[0] // 2
    one = h.dtype.type(1.0)
    r = 0
    for s in range(n):
        c = _slots(mask, s)
        ic = one / h.dtype.type(max(c, 1))
        inv_count[s] = ic
        for b in range(2):
            o = out[b, s]
            for j in range(hid):
                o[j] = 0.0
            for q in range(r, r + c):
                row = h[b * half + q]
                for j in range(hid):
                    o[j] += row[j]
            for j in range(hid):
                o[j] *= ic
        r += c


@kernel(nogil=True, error_model="numpy", fastmath=FASTMATH)
def add_context(
    g: np.ndarray, own: np.ndarray, mask: np.ndarray, tanh: bool
) -> None:  # pragma: no cover
    """The second layer's context share added to each packed row, in place: ``g`` (2 R,
    hid) += ``own[b, s]`` ((2, n, hid), its sample's), then with ``tanh`` (float32
    only) :func:`_tanh32` of it in the same pass."""
    n = mask.shape[0]
    hid = g.shape[1]
    half = g.shape[0] // 2
    r = 0
    for s in range(n):
        c = _slots(mask, s)
        for b in range(2):
            sh = own[b, s]
            for q in range(r, r + c):
                row = g[b * half + q]
                if tanh:
                    for j in range(hid):
                        row[j] = _tanh32(row[j] + sh[j])
                else:
                    for j in range(hid):
                        row[j] += sh[j]
        r += c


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
    w3: np.ndarray,
    b3: np.ndarray,
    w3_base: np.ndarray,
    b3_base: np.ndarray,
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
        g: The second layer's activations, (2 R, hid): the real slots' rows packed
            (:func:`pack_epoch`).
        w3, b3, w3_base, b3_base: The heads, each sub-policy's output layer (k, hid, 1)
            and (k, 1) plus the base's (1, hid, 1) and (1, 1).
        which: The sub-policy of each sample, (n,); ``action``, ``mask`` (n, a).
        old_logp, advantages: (n,) (the advantages normalized).
        log_std: The sub-policies' log standard deviations, (k, 1).
        dz2, dz2_ctx: Written: d loss / d the pre-activations (2 R, hid), and their
            sums over each sample's slots (2, n, hid) (the context's share).

    Returns:
        ``(loss, fraction, dlog_std, dheads_w, dheads_b)``: the clipped surrogate minus
        ``ent_coef`` times the mean entropy, the clipped fraction, d loss / d log_std
        (k, 1), d loss / d the heads (k, hid) and (k,).
    """
    n = mask.shape[0]
    k, hid = w3.shape[0], g.shape[1]
    dtype = g.dtype
    dlog_std = np.zeros((k, 1), dtype=dtype)
    dhw = np.zeros((k, hid))
    dhb = np.zeros(k)
    surrogate, entropy, clipped = joint_rows_head(
        g, w3, b3, w3_base, b3_base, which, action, mask, old_logp, advantages, log_std,
        clip, ent_coef, max_log_ratio, n, dz2, dz2_ctx, dlog_std, dhw, dhb,
    )  # fmt: skip
    loss = -surrogate / n - ent_coef * entropy / n
    return loss, clipped / n, dlog_std, dhw.astype(dtype), dhb.astype(dtype)


@kernel(nogil=True, error_model="numpy", fastmath=FASTMATH, inline="always")
def joint_rows_head(
    g: np.ndarray,
    w3: np.ndarray,
    b3: np.ndarray,
    w3_base: np.ndarray,
    b3_base: np.ndarray,
    which: np.ndarray,
    action: np.ndarray,
    mask: np.ndarray,
    old_logp: np.ndarray,
    advantages: np.ndarray,
    log_std: np.ndarray,
    clip: float,
    ent_coef: float,
    max_log_ratio: float,
    total: int,
    dz2: np.ndarray,
    dz2_ctx: np.ndarray,
    dlog_std: np.ndarray,
    dhw: np.ndarray,
    dhb: np.ndarray,
) -> tuple[float, float, int]:  # pragma: no cover
    """:func:`joint_head`'s pass over the rows of ``mask.shape[0]`` samples that are
    part of a minibatch of ``total``: their gradients, as their share of the
    minibatch's mean, written into ``dz2`` and ``dz2_ctx`` and added to ``dlog_std``
    (k, 1), ``dhw`` (k, hid) and ``dhb`` (k,) (float64); returns the sums of their
    surrogate terms and entropies, and how many were clipped."""
    n, a_dim = mask.shape
    hid = g.shape[1]
    half = g.shape[0] // 2
    k = w3.shape[0]
    dtype = g.dtype
    heads_w = np.empty((k, hid), dtype=dtype)  # in the inputs' type, as torch adds them
    heads_b = np.empty(k, dtype=dtype)
    for w in range(k):
        for j in range(hid):
            heads_w[w, j] = w3[w, j, 0] + w3_base[0, j, 0]
        heads_b[w] = b3[w, 0] + b3_base[0, 0]
    z = np.empty(a_dim)
    slot = np.empty(a_dim, dtype=np.int64)
    mu2 = np.empty((2, a_dim), dtype=dtype)
    surrogate = 0.0
    entropy = 0.0
    clipped = 0
    r = 0
    for s in range(n):
        w = which[s]
        hw = heads_w[w]
        c = 0
        for a in range(a_dim):
            if mask[s, a] != 0:
                slot[c] = a
                c += 1
        for b in range(2):
            for q in range(c):
                row = g[b * half + r + q]
                t = heads_b[w]
                for j in range(hid):
                    t += row[j] * hw[j]
                mu2[b, q] = t
        ls = np.float64(log_std[w, 0])
        inv = math.exp(-ls)
        logp = 0.0
        real = 0.0
        for q in range(c):
            a = slot[q]
            m = np.float64(mask[s, a])
            # the branches' difference in the inputs' type, as the networks compute it
            # (halving it is exact in either type)
            mu = 0.5 * np.float64(mu2[0, q] - mu2[1, q])
            z[q] = (np.float64(action[s, a]) - mu) * inv
            logp -= (ls + 0.5 * LOG_2PI + 0.5 * z[q] * z[q]) * m
            real += m
        entropy += (ls + 0.5 * (1.0 + LOG_2PI)) * real
        term, was_clipped, dlogp = _clipped(
            logp, np.float64(old_logp[s]), np.float64(advantages[s]), clip, max_log_ratio, total
        )
        surrogate += term
        clipped += was_clipped
        dls = 0.0
        for b in range(2):
            cx = dz2_ctx[b, s]
            for j in range(hid):
                cx[j] = 0.0
        dw = dhw[w]
        for q in range(c):
            m = np.float64(mask[s, slot[q]])
            dl = dlogp * m
            dmu = dl * z[q] * inv
            dls += (z[q] * z[q] - 1.0) * dl - ent_coef / total * m
            for b in range(2):
                # d loss / d this row's head output: half of d mu, of either sign
                do = dtype.type(0.5 * dmu) if b == 0 else dtype.type(-0.5 * dmu)
                row = g[b * half + r + q]
                out = dz2[b * half + r + q]
                cx = dz2_ctx[b, s]
                for j in range(hid):
                    gj = row[j]
                    v = do * hw[j] * (1 - gj * gj)
                    out[j] = v
                    cx[j] += v
                    dw[j] += do * gj
                dhb[w] += do
        dlog_std[w, 0] += dls
        r += c
    return surrogate, entropy, clipped


@kernel(nogil=True, error_model="numpy", fastmath=FASTMATH)
def first_back(
    dh: np.ndarray,
    h: np.ndarray,
    ctx_back: np.ndarray,
    mask: np.ndarray,
    inv_count: np.ndarray,
) -> np.ndarray:  # pragma: no cover
    """The gradient through the first layer's ``tanh``, in place: ``dh`` (2 R, hid,
    packed as :func:`pack_epoch`), d loss / d its activations ``h`` from the second
    layer's own product, becomes d loss / d its pre-activations, with the context's
    share (``ctx_back`` (2, n, hid) times ``inv_count[s]``) added first. Returns d loss
    / d its bias (hid,), summed in float64."""
    n = mask.shape[0]
    hid = dh.shape[1]
    half = dh.shape[0] // 2
    db1 = np.zeros(hid)
    r = 0
    for s in range(n):
        c = _slots(mask, s)
        ic = inv_count[s]
        for b in range(2):
            cb = ctx_back[b, s]
            for q in range(r, r + c):
                d = dh[b * half + q]
                hr = h[b * half + q]
                for j in range(hid):
                    hj = hr[j]
                    v = (d[j] + cb[j] * ic) * (1 - hj * hj)
                    d[j] = v
                    db1[j] += v
        r += c
    return db1.astype(dh.dtype)


@kernel(nogil=True, error_model="numpy", fastmath=FASTMATH, inline="always")
def value_rows(
    h2: np.ndarray,
    w: np.ndarray,
    b: float,
    target: np.ndarray,
    total: int,
    dz2: np.ndarray,
    acc_w: np.ndarray,
    acc_b: np.ndarray,
) -> tuple[float, float]:  # pragma: no cover
    """A value MLP's output layer (``w`` (hid,), ``b``) on the last hidden layer's
    activations ``h2`` (n, hid) of ``n`` samples that are part of a minibatch of
    ``total``: writes d (the minibatch's loss ``0.5 * mean((v - target) ** 2)``) / d
    the layer's pre-activations into ``dz2`` (n, hid), adds its sums over the rows (the
    bias' gradient) to ``acc_b`` and d loss / d ``w`` to ``acc_w`` (float64); returns
    the sum of the squared errors and d loss / d ``b``."""
    n, hid = h2.shape
    dtype = h2.dtype
    total_sq = 0.0
    bias = 0.0
    for i in range(n):
        row = h2[i]
        v = np.float64(b)
        for j in range(hid):
            v += np.float64(row[j]) * np.float64(w[j])
        err = v - np.float64(target[i])
        total_sq += err * err
        dv = err / total
        bias += dv
        dvt = dtype.type(dv)
        out = dz2[i]
        for j in range(hid):
            hj = row[j]
            acc_w[j] += dv * np.float64(hj)
            d = dvt * w[j] * (1 - hj * hj)
            out[j] = d
            acc_b[j] += d
    return total_sq, bias


@kernel(nogil=True, error_model="numpy", fastmath=FASTMATH)
def value_head(
    h2: np.ndarray, w3: np.ndarray, b3: np.ndarray, target: np.ndarray, dz2: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:  # pragma: no cover
    """Value MLPs' losses ``0.5 * mean((v - target) ** 2)`` from their last hidden
    layers' activations ``h2`` (owners, n, hid), with the output layers ``w3`` (owners,
    1, hid) and ``b3`` (owners, 1), and their gradients: written, d loss / d the last
    hidden layer's pre-activations ``dz2`` (owners, n, hid); returned, the losses
    (owners,) and d loss / d ``w3``, ``b3`` and that layer's bias (owners, hid). Values
    and errors in float64, stored in the inputs' type."""
    owners, n, hid = h2.shape
    dtype = h2.dtype
    loss = np.zeros(owners, dtype=dtype)
    dw3 = np.zeros((owners, 1, hid), dtype=dtype)
    db3 = np.zeros((owners, 1), dtype=dtype)
    db2 = np.zeros((owners, hid), dtype=dtype)
    acc_w = np.empty(hid)
    acc_b = np.empty(hid)
    for o in range(owners):
        acc_w[:] = 0.0
        acc_b[:] = 0.0
        total, bias = value_rows(h2[o], w3[o, 0], b3[o, 0], target[o], n, dz2[o], acc_w, acc_b)
        loss[o] = 0.5 * total / n
        db3[o, 0] = bias
        for j in range(hid):
            dw3[o, 0, j] = acc_w[j]
            db2[o, j] = acc_b[j]
    return loss, dw3, db3, db2


@kernel(nogil=True, error_model="numpy", fastmath=FASTMATH)
def categorical_head(
    logits: np.ndarray,
    choices: np.ndarray,
    old_logp: np.ndarray,
    advantages: np.ndarray,
    clip: float,
    ent_coef: float,
    max_log_ratio: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # pragma: no cover
    """The masters' clipped surrogate minus ``ent_coef`` times their mean entropy, from
    their logits (owners, n, k) and the choices made (owners, n), and its gradients:
    returns the losses (owners,), d loss / d the logits (owners, n, k) and their sums
    over the samples (the output bias' gradient, (owners, k)). Per sample in float64
    (the log-softmax as ``logsumexp``: shifted by the largest logit), stored in the
    inputs' type."""
    owners, n, k = logits.shape
    dtype = logits.dtype
    loss = np.zeros(owners, dtype=dtype)
    dlogits = np.empty((owners, n, k), dtype=dtype)
    db = np.zeros((owners, k), dtype=dtype)
    log_pmf = np.empty(k)
    probs = np.empty(k)
    acc = np.empty(k)
    for o in range(owners):
        acc[:] = 0.0
        surrogate = 0.0
        entropy_sum = 0.0
        for i in range(n):
            row = logits[o, i]
            top = np.float64(row[0])
            for c in range(1, k):
                top = max(top, np.float64(row[c]))
            total = 0.0
            for c in range(k):
                total += math.exp(np.float64(row[c]) - top)
            lse = top + math.log(total)
            entropy = 0.0
            for c in range(k):
                log_pmf[c] = np.float64(row[c]) - lse
                probs[c] = math.exp(log_pmf[c])
                entropy -= probs[c] * log_pmf[c]
            entropy_sum += entropy
            pick = choices[o, i]
            term, _, dlogp = _clipped(
                log_pmf[pick], np.float64(old_logp[o, i]), np.float64(advantages[o, i]),
                clip, max_log_ratio, n,
            )  # fmt: skip
            surrogate += term
            out = dlogits[o, i]
            for c in range(k):
                # d logp / d logits = onehot - p; d entropy / d logits = -p (log p + H)
                d = dlogp * ((1.0 if c == pick else 0.0) - probs[c])
                d += ent_coef / n * probs[c] * (log_pmf[c] + entropy)
                out[c] = d
                acc[c] += np.float64(out[c])
        loss[o] = -surrogate / n - ent_coef * entropy_sum / n
        for c in range(k):
            db[o, c] = acc[c]
    return loss, dlogits, db


@kernel(nogil=True, error_model="numpy", fastmath=FASTMATH)
def tanh_back(d: np.ndarray, h: np.ndarray) -> np.ndarray:  # pragma: no cover
    """The gradient through a layer's ``tanh``, in place: ``d`` (owners, n, hid), d
    loss / d its activations ``h``, becomes d loss / d its pre-activations; returns
    their sums over the rows (the bias' gradient, (owners, hid)), summed in float64."""
    owners, n, hid = d.shape
    db = np.zeros((owners, hid), dtype=d.dtype)
    acc = np.empty(hid)
    for o in range(owners):
        acc[:] = 0.0
        for i in range(n):
            dr, hr = d[o, i], h[o, i]
            for j in range(hid):
                hj = hr[j]
                v = dr[j] * (1 - hj * hj)
                dr[j] = v
                acc[j] += v
        for j in range(hid):
            db[o, j] = acc[j]
    return db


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
    surrogate, entropy, clipped = gaussian_rows(
        mu, log_std, which, action, mask, old_logp, advantages, clip, ent_coef,
        max_log_ratio, n, dmu, dls_sum,
    )  # fmt: skip
    loss = -surrogate / n - ent_coef * entropy / n
    return loss, clipped / n, dmu, dls_sum.astype(dtype)


@kernel(nogil=True, error_model="numpy", inline="always")
def gaussian_rows(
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
    total: int,
    dmu: np.ndarray,
    dls_sum: np.ndarray,
) -> tuple[float, float, int]:  # pragma: no cover
    """:func:`gaussian_surrogate`'s pass over ``mu.shape[0]`` samples that are part of a
    minibatch of ``total``: d (the minibatch's loss) / d ``mu`` written into ``dmu``, d
    loss / d ``log_std`` added to ``dls_sum`` (float64); returns the sums of their
    surrogate terms and entropies, and how many were clipped."""
    n, a_dim = mu.shape
    k, per = log_std.shape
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
            logp, np.float64(old_logp[s]), np.float64(advantages[s]), clip, max_log_ratio, total
        )
        surrogate += term
        clipped += was_clipped
        for a in range(a_dim):
            m = np.float64(mask[s, a])
            dl = dlogp * m
            dmu[s, a] = dl * z[a] * inv[a]
            dls_sum[w, a if per > 1 else 0] += (z[a] * z[a] - 1.0) * dl - ent_coef / total * m
    return surrogate, entropy, clipped


def warm(joint: bool = True) -> None:
    """Compile, or load from numba's cache, every update's kernels (:func:`tanh32_`,
    :func:`tanh_back`, :func:`value_head`, :func:`categorical_head`,
    :func:`gaussian_surrogate`), and with ``joint`` the joint-by-joint update's, for
    float32 and float64."""
    tanh32_(np.zeros(1, dtype=np.float32))
    for dtype in (np.float32, np.float64):
        one = np.zeros((1, 1), dtype=dtype)
        gaussian_surrogate(
            one, one, np.zeros(1, dtype=np.int64), one, np.ones((1, 1), dtype=dtype),
            np.zeros(1, dtype=dtype), np.zeros(1, dtype=dtype), 0.2, 0.0, 20.0,
        )  # fmt: skip
        h = np.zeros((1, 1, 1), dtype=dtype)
        value_head(h, h, one, one, h)
        tanh_back(h, h)
        categorical_head(h, np.zeros((1, 1), dtype=np.int64), one, one, 0.2, 0.0, 20.0)
    if not joint:
        return
    for dtype in (np.float32, np.float64):
        z = np.zeros((2, 1, 1, 1), dtype=dtype)
        mask = np.ones((1, 1), dtype=dtype)
        inv = np.ones(1, dtype=dtype)
        rows = np.zeros((2, 1), dtype=dtype)
        ctx = np.zeros((2, 1, 1), dtype=dtype)
        pack_epoch(z, np.zeros(1, dtype=np.int64), mask, 1, rows)
        masked_mean(rows, mask, ctx, inv)
        add_context(rows, ctx, mask, dtype == np.float32)
        joint_head(
            rows, np.zeros((1, 1, 1), dtype=dtype), np.zeros((1, 1), dtype=dtype),
            np.zeros((1, 1, 1), dtype=dtype), np.zeros((1, 1), dtype=dtype),
            np.zeros(1, dtype=np.int64), np.zeros((1, 1), dtype=dtype), mask,
            np.zeros(1, dtype=dtype), np.zeros(1, dtype=dtype),
            np.zeros((1, 1), dtype=dtype), 0.2, 0.0, 20.0, np.zeros((2, 1), dtype=dtype), ctx,
        )  # fmt: skip
        first_back(np.zeros((2, 1), dtype=dtype), rows, ctx, mask, inv)
