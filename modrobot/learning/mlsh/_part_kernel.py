"""Every update's minibatches in compiled calls: :func:`part`, :func:`part_mlp` and
:func:`master_part`.

:func:`~modrobot.learning.mlsh.gradients.joint_grads` and
:func:`~modrobot.learning.mlsh.gradients.value_grads` take a minibatch in about 30
calls of torch and of :mod:`~modrobot.learning.mlsh._update_kernel`, and the calls cost
about as much as the arithmetic of these small networks. Here one call takes a part of a
minibatch (a range of its samples) through the sub-policies and the critic: it gathers
the part's rows (the joint features of its real slots packed, the critic's observations),
runs both networks forward and back, and writes both gradients, flat, in the layout of
:class:`~modrobot.learning.mlsh.flat.FlatParams`: :func:`part` for the joint-by-joint
sub-policies, :func:`part_mlp` for sub-policies of one shared trunk (flat PPO too), and
:func:`master_part` for an epoch of the masters (each on all of its decisions). The
passes between the products are the ones the torch path's kernels run (``masked_mean``,
``add_context``, ``first_back``, the rows of ``joint_head``, ``value_head``,
``gaussian_surrogate`` and ``categorical_head``; inlined, they take the callers' float
rules); the products are BLAS's ``sgemm``, the one NumPy links, called at its address
(as :mod:`~modrobot.learning.rollout._episode_kernel` calls LAPACK), on one thread.

The losses are means over the whole minibatch, so a part's gradients are its samples'
share of them: the parts' gradients add up to the minibatch's. Two parts run side by side
on two threads (the GIL released), each on one core, and their sums are the gradients
that are clipped and stepped (``modrobot.learning.mlsh.sub_update``,
``modrobot.learning.mlsh.masters``). The numbers are autograd's up to float rounding
(another BLAS, sums in parts): ``tests/learning/test_part_kernel.py`` checks each kind of
part against autograd, and the updates that run them against autograd's updates.

numba's cache tracks each kernel's own file only: after an edit of
:mod:`~modrobot.learning.mlsh._update_kernel`'s passes, clear this module's cache too
(``__pycache__/_part_kernel.*``).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numba.extending import intrinsic

from ..._compiled import kernel
from ..rollout._episode_kernel import _call_typing
from ._update_kernel import (
    FASTMATH,
    _tanh32,
    add_context,
    categorical_head,
    first_back,
    gaussian_rows,
    joint_rows_head,
    masked_mean,
    value_rows,
)

N_CHAR, T_CHAR = 78, 84
"""``'N'`` and ``'T'``: BLAS's flags for a matrix as it is stored, or transposed."""

POLICY = ("w1", "b1", "w2", "b2", "w3", "b3", "w3_base", "b3_base", "log_std")
"""The sub-policies' parameters in the order of :func:`part`'s ``p_at`` offsets."""


def _call13_typing(  # pragma: no cover
    typingctx: Any, fn: Any, a: Any, b: Any, c: Any, d: Any, e: Any, f: Any, g: Any,
    h: Any, i: Any, j: Any, k: Any, l_: Any, m: Any,
) -> Any:  # fmt: skip
    return _call_typing(typingctx, fn, a, b, c, d, e, f, g, h, i, j, k, l_, m)


_call13: Any = intrinsic(_call13_typing)


@kernel(nogil=True, inline="always")
def _address(a: np.ndarray, start: int) -> np.uint64:  # pragma: no cover
    """The address of element ``start`` of a contiguous array's flat memory."""
    return np.uint64(a.ctypes.data) + np.uint64(start * a.itemsize)


@kernel(nogil=True)
def gemm(  # pragma: no cover
    fn: np.uint64,
    ints: np.ndarray,
    floats: np.ndarray,
    flags: np.ndarray,
    ta: bool,
    tb: bool,
    m: int,
    n: int,
    k: int,
    a: np.ndarray,
    a_at: int,
    lda: int,
    b: np.ndarray,
    b_at: int,
    ldb: int,
    beta: float,
    c: np.ndarray,
    c_at: int,
) -> None:
    """``C = op(A) @ op(B) + beta C`` of row-major float32 matrices, by BLAS's ``sgemm``
    at the address ``fn`` (Fortran's interface, 64-bit integers): ``op(A)`` (m, k) is
    ``A`` or its transpose (``ta``), stored from element ``a_at`` of ``a`` with rows
    ``lda`` apart, the same for ``B`` (k, n); ``C`` (m, n) from element ``c_at`` of ``c``,
    rows ``n`` apart. ``ints`` (6,), ``floats`` (2,) and ``flags`` (2,) are the call's
    work space (the arguments are passed by address). Row-major ``C`` is column-major
    ``C^T = op(B)^T op(A)^T``: so ``B`` is BLAS's first matrix."""
    if m == 0 or n == 0:
        return
    if k == 0:  # BLAS leaves C scaled by beta; the product of nothing is zero
        for i in range(m):
            for j in range(n):
                c[c_at + i * n + j] = beta * c[c_at + i * n + j] if beta != 0.0 else 0.0
        return
    ints[0], ints[1], ints[2] = n, m, k
    ints[3], ints[4], ints[5] = ldb, lda, n
    floats[0], floats[1] = 1.0, beta
    flags[0] = T_CHAR if tb else N_CHAR
    flags[1] = T_CHAR if ta else N_CHAR
    pi, size = np.uint64(ints.ctypes.data), np.uint64(ints.itemsize)
    pf = np.uint64(floats.ctypes.data)
    pc = np.uint64(flags.ctypes.data)
    _call13(
        fn, pc, pc + np.uint64(1), pi, pi + size, pi + np.uint64(2) * size, pf,
        _address(b, b_at), pi + np.uint64(3) * size, _address(a, a_at),
        pi + np.uint64(4) * size, pf + np.uint64(floats.itemsize), _address(c, c_at),
        pi + np.uint64(5) * size,
    )  # fmt: skip


@kernel(nogil=True, error_model="numpy", fastmath=FASTMATH, inline="always")
def _bias_tanh(m: np.ndarray, v: np.ndarray, at: int) -> None:  # pragma: no cover
    """A layer's activations in place: ``m`` (n, hid) of pre-activations less the bias,
    the bias at ``v[at:at + hid]``."""
    for i in range(m.shape[0]):
        for j in range(m.shape[1]):
            m[i, j] = _tanh32(m[i, j] + v[at + j])


@kernel(nogil=True, error_model="numpy", fastmath=FASTMATH, inline="always")
def _tanh_back(d: np.ndarray, h: np.ndarray, acc: np.ndarray) -> None:  # pragma: no cover
    """The gradient through a layer's ``tanh`` in place: ``d`` (n, hid), d loss / d its
    activations ``h``, becomes d loss / d its pre-activations, their sums over the rows
    added to ``acc`` (the bias' gradient, float64)."""
    for i in range(d.shape[0]):
        for j in range(d.shape[1]):
            hj = h[i, j]
            v = d[i, j] * (1 - hj * hj)
            d[i, j] = v
            acc[j] += v


@kernel(nogil=True, error_model="numpy", inline="always")
def _gather(  # pragma: no cover
    lo: int,
    n: int,
    order: np.ndarray,
    obs: np.ndarray,
    returns: np.ndarray,
    which: np.ndarray,
    action: np.ndarray,
    mask: np.ndarray,
    old_logp: np.ndarray,
    advantages: np.ndarray,
    x: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, int]:
    """A part's samples ``order[lo:lo + n]``: their observations written into ``x`` (n
    obs, flat), and returned their mask, action, sub-policy, old log-probability,
    advantage (by the epoch's position) and the critic's target, and how many of their
    slots are real."""
    a_dim, obs_dim = mask.shape[1], obs.shape[1]
    m_c = np.empty((n, a_dim), dtype=mask.dtype)
    act_c = np.empty((n, a_dim), dtype=action.dtype)
    which_c = np.empty(n, dtype=which.dtype)
    old_c = np.empty(n, dtype=old_logp.dtype)
    adv_c = np.empty(n, dtype=advantages.dtype)
    target = np.empty(n, dtype=returns.dtype)
    real = 0
    for p in range(n):
        s = order[lo + p]
        for a in range(a_dim):
            m_c[p, a] = mask[s, a]
            act_c[p, a] = action[s, a]
            if mask[s, a] != 0:
                real += 1
        which_c[p] = which[s]
        old_c[p] = old_logp[s]
        adv_c[p] = advantages[lo + p]
        target[p] = returns[s]
        for j in range(obs_dim):
            x[p * obs_dim + j] = obs[s, j]
    return m_c, act_c, which_c, old_c, adv_c, target, real


@kernel(nogil=True, error_model="numpy", fastmath=FASTMATH, inline="always")
def _critic(  # pragma: no cover
    fn: np.uint64,
    ints: np.ndarray,
    floats: np.ndarray,
    flags: np.ndarray,
    n: int,
    total: int,
    x: np.ndarray,
    target: np.ndarray,
    critic: np.ndarray,
    hid: int,
    obs_dim: int,
    c_grad: np.ndarray,
    h1: np.ndarray,
    h2: np.ndarray,
    d2: np.ndarray,
    d1: np.ndarray,
) -> float:
    """The critic's share of a minibatch's value loss on a part's ``n`` samples, their
    observations ``x`` (n obs, flat) and targets: its gradients written into ``c_grad``
    (the layout of ``critic``, ``nn.Linear``'s ``(w1, b1, w2, b2, w3, b3)``); returns
    the sum of their squared errors. ``h1`` ... ``d1``: work space (n hid each)."""
    cw1, cb1 = 0, hid * obs_dim
    cw2, cb2 = cb1 + hid, cb1 + hid + hid * hid
    cw3, cb3 = cb2 + hid, cb2 + 2 * hid
    h1m = h1[: n * hid].reshape((n, hid))
    h2m = h2[: n * hid].reshape((n, hid))
    d2m = d2[: n * hid].reshape((n, hid))
    d1m = d1[: n * hid].reshape((n, hid))
    gemm(
        fn,
        ints,
        floats,
        flags,
        False,
        True,
        n,
        hid,
        obs_dim,
        x,
        0,
        obs_dim,
        critic,
        cw1,
        obs_dim,
        0.0,
        h1,
        0,
    )
    _bias_tanh(h1m, critic, cb1)
    gemm(
        fn, ints, floats, flags, False, True, n, hid, hid, h1, 0, hid, critic, cw2, hid, 0.0, h2, 0
    )
    _bias_tanh(h2m, critic, cb2)
    acc_w = np.zeros(hid)
    acc_b = np.zeros(hid)
    value_sum, bias = value_rows(
        h2m, critic[cw3 : cw3 + hid], critic[cb3], target, total, d2m, acc_w, acc_b
    )
    gemm(
        fn, ints, floats, flags, False, False, n, hid, hid, d2, 0, hid, critic, cw2, hid, 0.0, d1, 0
    )
    db = np.zeros(hid)
    _tanh_back(d1m, h1m, db)
    gemm(
        fn,
        ints,
        floats,
        flags,
        True,
        False,
        hid,
        obs_dim,
        n,
        d1,
        0,
        hid,
        x,
        0,
        obs_dim,
        0.0,
        c_grad,
        cw1,
    )
    gemm(
        fn, ints, floats, flags, True, False, hid, hid, n, d2, 0, hid, h1, 0, hid, 0.0, c_grad, cw2
    )
    for j in range(hid):
        c_grad[cb1 + j] = db[j]
        c_grad[cb2 + j] = acc_b[j]
        c_grad[cw3 + j] = acc_w[j]
    c_grad[cb3] = bias
    return value_sum


@kernel(nogil=True, error_model="numpy", fastmath=FASTMATH)
def part(  # pragma: no cover
    fn: np.uint64,
    lo: int,
    hi: int,
    total: int,
    order: np.ndarray,
    feats: np.ndarray,
    obs: np.ndarray,
    returns: np.ndarray,
    which: np.ndarray,
    action: np.ndarray,
    mask: np.ndarray,
    old_logp: np.ndarray,
    advantages: np.ndarray,
    policy: np.ndarray,
    p_at: np.ndarray,
    k: int,
    critic: np.ndarray,
    hid: int,
    clip: float,
    ent_coef: float,
    max_log_ratio: float,
    p_grad: np.ndarray,
    c_grad: np.ndarray,
    work: tuple[np.ndarray, ...],
) -> tuple[float, float, int]:
    """The sub-policies' and the critic's gradients on the samples ``order[lo:hi]`` of a
    minibatch of ``total`` samples: their share of the minibatch's losses and gradients.

    Args:
        fn: ``sgemm``'s address (:func:`gemm`).
        order: The epoch's sample order (N,); the minibatch's samples are some range of
            it, and this part's ``order[lo:hi]``.
        feats: :func:`~modrobot.learning.mlsh.gradients.joint_features` of every
            sample (2, N, a, F), in the samples' own order, of the slots some arm has.
        obs, returns: The critic's normalized observations (N, obs) and targets (N,).
        which, action, mask, old_logp: Sub-policy, action (N, a), real-joint mask and
            log-probability when acting, of every sample.
        advantages: The minibatch's normalized advantages by the epoch's position (N,):
            sample ``order[i]``'s at ``i``.
        policy: The sub-policies' parameters, flat; ``p_at`` (10,) where each of
            :data:`POLICY` starts, then where ``log_std`` ends; ``k`` sub-policies.
        critic: The critic's ``(w1, b1, w2, b2, w3, b3)`` (``nn.Linear`` layout), flat,
            its hidden layers ``hid`` wide.
        p_grad, c_grad: Written: the part's gradients in the layouts of ``policy`` and
            ``critic``.
        work: Work space: ``(ints, floats, flags)`` for :func:`gemm`, then float32
            arrays at least as large as the part's rows need (:func:`work_space`).

    Returns:
        The part's terms of the sub-policies' loss and the critic's, and how many of
        its samples' ratios were clipped.
    """
    ints, floats, flags, z, h, g, dz2, dh, ctx, own, dctx, cback, x, h1, h2, d2, d1 = work
    n = hi - lo
    a_dim = mask.shape[1]
    f = feats.shape[3]
    obs_dim = obs.shape[1]
    # ------------------------------------------------------------ the part's rows
    m_c, act_c, which_c, old_c, adv_c, target, real = _gather(
        lo, n, order, obs, returns, which, action, mask, old_logp, advantages, x
    )
    rows = 2 * real
    r = 0
    for b in range(2):
        for p in range(n):
            s = order[lo + p]
            for a in range(a_dim):
                if mask[s, a] != 0:
                    for j in range(f):
                        z[r * f + j] = feats[b, s, a, j]
                    r += 1
    hm = h[: rows * hid].reshape((rows, hid))
    gm = g[: rows * hid].reshape((rows, hid))
    dz2m = dz2[: rows * hid].reshape((rows, hid))
    dhm = dh[: rows * hid].reshape((rows, hid))
    ctxm = ctx[: 2 * n * hid].reshape((2, n, hid))
    ownm = own[: 2 * n * hid].reshape((2, n, hid))
    dctxm = dctx[: 2 * n * hid].reshape((2, n, hid))
    cbm = cback[: 2 * n * hid].reshape((2, n, hid))
    w1_at, b1_at, w2_at, b2_at, w3_at, b3_at, w3b_at, b3b_at, ls_at = p_at[:9]
    b2 = policy[b2_at : b2_at + hid]
    w3 = policy[w3_at : w3_at + k * hid].reshape((k, hid, 1))
    b3 = policy[b3_at : b3_at + k].reshape((k, 1))
    w3b = policy[w3b_at : w3b_at + hid].reshape((1, hid, 1))
    b3b = policy[b3b_at : b3b_at + 1].reshape((1, 1))
    log_std = policy[ls_at : ls_at + k].reshape((k, 1))
    # ------------------------------------------------------------ sub-policies forward
    gemm(
        fn, ints, floats, flags, False, False, rows, hid, f, z, 0, f, policy, w1_at, hid, 0.0, h, 0
    )
    _bias_tanh(hm, policy, b1_at)
    inv_count = np.empty(n, dtype=h.dtype)
    masked_mean(hm, m_c, ctxm, inv_count)
    gemm(
        fn,
        ints,
        floats,
        flags,
        False,
        False,
        rows,
        hid,
        hid,
        h,
        0,
        hid,
        policy,
        w2_at,
        hid,
        0.0,
        g,
        0,
    )
    gemm(
        fn, ints, floats, flags, False, False, 2 * n, hid, hid, ctx, 0, hid, policy,
        w2_at + hid * hid, hid, 0.0, own, 0,
    )  # fmt: skip
    for b in range(2):
        for p in range(n):
            for j in range(hid):
                ownm[b, p, j] += b2[j]
    add_context(gm, ownm, m_c, True)
    # ------------------------------------------------------------ heads, surrogate, back
    dlog_std = np.zeros((k, 1))
    dhw = np.zeros((k, hid))
    dhb = np.zeros(k)
    surrogate, entropy, clipped = joint_rows_head(
        gm, w3, b3, w3b, b3b, which_c, act_c, m_c, old_c, adv_c, log_std, clip, ent_coef,
        max_log_ratio, total, dz2m, dctxm, dlog_std, dhw, dhb,
    )  # fmt: skip
    policy_loss = -surrogate / total - ent_coef * entropy / total
    gemm(
        fn,
        ints,
        floats,
        flags,
        False,
        True,
        rows,
        hid,
        hid,
        dz2,
        0,
        hid,
        policy,
        w2_at,
        hid,
        0.0,
        dh,
        0,
    )
    gemm(
        fn, ints, floats, flags, False, True, 2 * n, hid, hid, dctx, 0, hid, policy,
        w2_at + hid * hid, hid, 0.0, cback, 0,
    )  # fmt: skip
    gemm(
        fn,
        ints,
        floats,
        flags,
        True,
        False,
        hid,
        hid,
        rows,
        h,
        0,
        hid,
        dz2,
        0,
        hid,
        0.0,
        p_grad,
        w2_at,
    )
    gemm(
        fn, ints, floats, flags, True, False, hid, hid, 2 * n, ctx, 0, hid, dctx, 0, hid,
        0.0, p_grad, w2_at + hid * hid,
    )  # fmt: skip
    db1 = first_back(dhm, hm, cbm, m_c, inv_count)
    gemm(
        fn, ints, floats, flags, True, False, f, hid, rows, z, 0, f, dh, 0, hid, 0.0, p_grad, w1_at
    )
    for j in range(hid):
        p_grad[b1_at + j] = db1[j]
        acc = 0.0
        for b in range(2):
            for p in range(n):
                acc += np.float64(dctxm[b, p, j])
        p_grad[b2_at + j] = acc
    for w in range(k):
        p_grad[b3_at + w] = dhb[w]
        p_grad[ls_at + w] = dlog_std[w, 0]
        for j in range(hid):
            p_grad[w3_at + w * hid + j] = dhw[w, j]
    base = 0.0
    for w in range(k):
        base += dhb[w]
    p_grad[b3b_at] = base
    for j in range(hid):
        acc = 0.0
        for w in range(k):
            acc += dhw[w, j]
        p_grad[w3b_at + j] = acc
    value_sum = _critic(
        fn, ints, floats, flags, n, total, x, target, critic, hid, obs_dim, c_grad, h1, h2, d2, d1
    )
    return policy_loss, 0.5 * value_sum / total, clipped


@kernel(nogil=True, error_model="numpy", fastmath=FASTMATH)
def part_mlp(  # pragma: no cover
    fn: np.uint64,
    lo: int,
    hi: int,
    total: int,
    order: np.ndarray,
    obs: np.ndarray,
    returns: np.ndarray,
    which: np.ndarray,
    action: np.ndarray,
    mask: np.ndarray,
    old_logp: np.ndarray,
    advantages: np.ndarray,
    policy: np.ndarray,
    p_at: np.ndarray,
    k: int,
    critic: np.ndarray,
    hid: int,
    clip: float,
    ent_coef: float,
    max_log_ratio: float,
    p_grad: np.ndarray,
    c_grad: np.ndarray,
    work: tuple[np.ndarray, ...],
) -> tuple[float, float, int]:
    """:func:`part` for :class:`~modrobot.learning.mlsh.networks.SubPolicies` with a
    shared trunk (``sharing: trunk`` or ``residual``; flat PPO is one sub-policy): the
    same arguments without the joint features; ``p_at`` gives -1 for the residual base's
    ``w3_base`` and ``b3_base`` where there is none, and ``log_std`` is (k, a) or (k, 1)
    (its size says which). ``work``: :func:`mlp_work_space`'s."""
    ints, floats, flags, x, h1, h2, d2, d1, c1, c2, e2, e1, mu, dmu = work
    n = hi - lo
    a_dim = mask.shape[1]
    obs_dim = obs.shape[1]
    m_c, act_c, which_c, old_c, adv_c, target, _ = _gather(
        lo, n, order, obs, returns, which, action, mask, old_logp, advantages, x
    )
    w1_at, b1_at, w2_at, b2_at, w3_at, b3_at, w3b_at, b3b_at, ls_at, end = p_at
    per = (end - ls_at) // k  # log_std (k, a) or (k, 1): it ends at p_at[9]
    log_std = policy[ls_at:end].reshape((k, per))
    h1m = h1[: n * hid].reshape((n, hid))
    h2m = h2[: n * hid].reshape((n, hid))
    d2m = d2[: n * hid].reshape((n, hid))
    d1m = d1[: n * hid].reshape((n, hid))
    mum = mu[: n * a_dim].reshape((n, a_dim))
    dmum = dmu[: n * a_dim].reshape((n, a_dim))
    # ------------------------------------------------------------ trunk and heads
    gemm(
        fn,
        ints,
        floats,
        flags,
        False,
        False,
        n,
        hid,
        obs_dim,
        x,
        0,
        obs_dim,
        policy,
        w1_at,
        hid,
        0.0,
        h1,
        0,
    )
    _bias_tanh(h1m, policy, b1_at)
    gemm(
        fn,
        ints,
        floats,
        flags,
        False,
        False,
        n,
        hid,
        hid,
        h1,
        0,
        hid,
        policy,
        w2_at,
        hid,
        0.0,
        h2,
        0,
    )
    _bias_tanh(h2m, policy, b2_at)
    # each head's weights by action dimension (k, a, hid): the rows' products run along
    # the hidden layer
    heads_t = np.empty((k, a_dim, hid), dtype=policy.dtype)  # as torch adds them
    heads_b = np.empty((k, a_dim), dtype=policy.dtype)
    for w in range(k):
        for a in range(a_dim):
            heads_b[w, a] = policy[b3_at + w * a_dim + a]
            if b3b_at >= 0:
                heads_b[w, a] += policy[b3b_at + a]
        for j in range(hid):
            for a in range(a_dim):
                heads_t[w, a, j] = policy[w3_at + (w * hid + j) * a_dim + a]
                if w3b_at >= 0:
                    heads_t[w, a, j] += policy[w3b_at + j * a_dim + a]
    for i in range(n):
        w = which_c[i] if k > 1 else 0
        row = h2m[i]
        for a in range(a_dim):
            hw = heads_t[w, a]
            t = heads_b[w, a]
            for j in range(hid):
                t += row[j] * hw[j]
            mum[i, a] = t
    dls = np.zeros((k, per))
    surrogate, entropy, clipped = gaussian_rows(
        mum, log_std, which_c, act_c, m_c, old_c, adv_c, clip, ent_coef, max_log_ratio,
        total, dmum, dls,
    )  # fmt: skip
    policy_loss = -surrogate / total - ent_coef * entropy / total
    # ------------------------------------------------------------ back
    dhw = np.zeros((k, a_dim, hid))  # (k, a, hid) as heads_t
    dhb = np.zeros((k, a_dim))
    db2 = np.zeros(hid)
    back = np.empty(hid, dtype=policy.dtype)
    for i in range(n):
        w = which_c[i] if k > 1 else 0
        row = h2m[i]
        back[:] = 0.0
        for a in range(a_dim):
            d = dmum[i, a]
            dhb[w, a] += d
            hw = heads_t[w, a]
            acc = dhw[w, a]
            d64 = np.float64(d)
            for j in range(hid):
                acc[j] += np.float64(row[j]) * d64
                back[j] += d * hw[j]
        out = d2m[i]
        for j in range(hid):
            hj = row[j]
            v = back[j] * (1 - hj * hj)
            out[j] = v
            db2[j] += v
    gemm(
        fn,
        ints,
        floats,
        flags,
        True,
        False,
        hid,
        hid,
        n,
        h1,
        0,
        hid,
        d2,
        0,
        hid,
        0.0,
        p_grad,
        w2_at,
    )
    gemm(
        fn,
        ints,
        floats,
        flags,
        False,
        True,
        n,
        hid,
        hid,
        d2,
        0,
        hid,
        policy,
        w2_at,
        hid,
        0.0,
        d1,
        0,
    )
    db1 = np.zeros(hid)
    _tanh_back(d1m, h1m, db1)
    gemm(
        fn,
        ints,
        floats,
        flags,
        True,
        False,
        obs_dim,
        hid,
        n,
        x,
        0,
        obs_dim,
        d1,
        0,
        hid,
        0.0,
        p_grad,
        w1_at,
    )
    for j in range(hid):
        p_grad[b1_at + j] = db1[j]
        p_grad[b2_at + j] = db2[j]
    for w in range(k):
        for a in range(a_dim):
            p_grad[b3_at + w * a_dim + a] = dhb[w, a]
        for j in range(hid):
            for a in range(a_dim):
                p_grad[w3_at + (w * hid + j) * a_dim + a] = dhw[w, a, j]
        for q in range(per):
            p_grad[ls_at + w * per + q] = dls[w, q]
    if b3b_at >= 0:
        for a in range(a_dim):
            acc = 0.0
            for w in range(k):
                acc += dhb[w, a]
            p_grad[b3b_at + a] = acc
        for j in range(hid):
            for a in range(a_dim):
                acc = 0.0
                for w in range(k):
                    acc += dhw[w, a, j]
                p_grad[w3b_at + j * a_dim + a] = acc
    value_sum = _critic(
        fn, ints, floats, flags, n, total, x, target, critic, hid, obs_dim, c_grad, c1, c2, e2, e1
    )
    return policy_loss, 0.5 * value_sum / total, clipped


@kernel(nogil=True, error_model="numpy", fastmath=FASTMATH)
def master_part(  # pragma: no cover
    fn: np.uint64,
    first: int,
    last: int,
    obs: np.ndarray,
    choices: np.ndarray,
    old_logp: np.ndarray,
    advantages: np.ndarray,
    returns: np.ndarray,
    params: np.ndarray,
    v_at: int,
    hid: int,
    k: int,
    clip: float,
    ent_coef: float,
    max_log_ratio: float,
    grad: np.ndarray,
    losses: np.ndarray,
    work: tuple[np.ndarray, ...],
) -> None:
    """One PPO epoch's losses and gradients of the masters ``first`` to ``last - 1``
    (:func:`~modrobot.learning.mlsh.gradients.master_grads`' for those rows): each its
    categorical policy's clipped surrogate minus ``ent_coef`` times its entropy, plus
    its value loss, on all of its samples.

    Args:
        obs: Every master's decisions' observations, (W, n, obs); ``choices`` (W, n),
            ``old_logp``, ``advantages``, ``returns`` (W, n).
        params: Each master's parameters as a row (W, P): ``pi``'s then, from ``v_at``,
            ``v``'s ``(w1, b1, w2, b2, w3, b3)`` (``nn.Linear`` layout), ``hid`` wide,
            ``k`` choices.
        grad, losses: Written, those masters' rows: the gradients (W, P) and losses (W,).
        work: :func:`master_work_space`'s.
    """
    ints, floats, flags, h1, h2, d2, d1, c1, c2, e2, e1 = work
    n, obs_dim = obs.shape[1], obs.shape[2]
    w1, b1 = 0, hid * obs_dim
    w2, b2 = b1 + hid, b1 + hid + hid * hid
    w3, b3 = b2 + hid, b2 + hid + k * hid
    h1m = h1[: n * hid].reshape((n, hid))
    h2m = h2[: n * hid].reshape((n, hid))
    d2m = d2[: n * hid].reshape((n, hid))
    d1m = d1[: n * hid].reshape((n, hid))
    logits = np.empty((1, n, k), dtype=obs.dtype)
    for o in range(first, last):
        p, g = params[o], grad[o]
        x = obs[o].reshape(-1)
        gemm(
            fn,
            ints,
            floats,
            flags,
            False,
            True,
            n,
            hid,
            obs_dim,
            x,
            0,
            obs_dim,
            p,
            w1,
            obs_dim,
            0.0,
            h1,
            0,
        )
        _bias_tanh(h1m, p, b1)
        gemm(fn, ints, floats, flags, False, True, n, hid, hid, h1, 0, hid, p, w2, hid, 0.0, h2, 0)
        _bias_tanh(h2m, p, b2)
        for i in range(n):
            for c in range(k):
                t = p[b3 + c]
                for j in range(hid):
                    t += h2m[i, j] * p[w3 + c * hid + j]
                logits[0, i, c] = t
        loss, dlogits, db3 = categorical_head(
            logits, choices[o : o + 1], old_logp[o : o + 1], advantages[o : o + 1], clip,
            ent_coef, max_log_ratio,
        )  # fmt: skip
        dl = dlogits.reshape(-1)
        gemm(fn, ints, floats, flags, True, False, k, hid, n, dl, 0, k, h2, 0, hid, 0.0, g, w3)
        gemm(fn, ints, floats, flags, False, False, n, hid, k, dl, 0, k, p, w3, hid, 0.0, d2, 0)
        for c in range(k):
            g[b3 + c] = db3[0, c]
        acc = np.zeros(hid)
        _tanh_back(d2m, h2m, acc)
        for j in range(hid):
            g[b2 + j] = acc[j]
        gemm(fn, ints, floats, flags, True, False, hid, hid, n, d2, 0, hid, h1, 0, hid, 0.0, g, w2)
        gemm(fn, ints, floats, flags, False, False, n, hid, hid, d2, 0, hid, p, w2, hid, 0.0, d1, 0)
        acc[:] = 0.0
        _tanh_back(d1m, h1m, acc)
        for j in range(hid):
            g[b1 + j] = acc[j]
        gemm(
            fn,
            ints,
            floats,
            flags,
            True,
            False,
            hid,
            obs_dim,
            n,
            d1,
            0,
            hid,
            x,
            0,
            obs_dim,
            0.0,
            g,
            w1,
        )
        value_sum = _critic(
            fn, ints, floats, flags, n, n, x, returns[o], p[v_at:], hid, obs_dim, g[v_at:],
            c1, c2, e2, e1,
        )  # fmt: skip
        losses[o] = loss[0] + 0.5 * value_sum / n


def master_work_space(samples: int, hid: int) -> tuple[np.ndarray, ...]:
    """:func:`master_part`'s work space for masters of ``samples`` decisions each."""
    return (*gemm_work(), *(np.empty(samples * hid, dtype=np.float32) for _ in range(8)))


def work_space(
    rows: int, samples: int, features: int, obs: int, hid: int
) -> tuple[np.ndarray, ...]:
    """:func:`part`'s work space for at most ``rows`` packed rows (both branches) and
    ``samples`` samples."""
    return (
        *gemm_work(),
        np.empty(rows * features, dtype=np.float32),
        *(np.empty(rows * hid, dtype=np.float32) for _ in range(4)),  # h, g, dz2, dh
        *(np.empty(2 * samples * hid, dtype=np.float32) for _ in range(4)),  # ctx ...
        np.empty(samples * obs, dtype=np.float32),
        *(np.empty(samples * hid, dtype=np.float32) for _ in range(4)),  # critic
    )


def mlp_work_space(samples: int, obs: int, hid: int, act: int) -> tuple[np.ndarray, ...]:
    """:func:`part_mlp`'s work space for at most ``samples`` samples."""
    return (
        *gemm_work(),
        np.empty(samples * obs, dtype=np.float32),
        *(np.empty(samples * hid, dtype=np.float32) for _ in range(8)),  # trunk, critic
        np.empty(samples * act, dtype=np.float32),
        np.empty(samples * act, dtype=np.float32),
    )


def gemm_work() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`gemm`'s work space: ``(ints, floats, flags)``."""
    return np.zeros(6, dtype=np.int64), np.zeros(2, dtype=np.float32), np.zeros(2, dtype=np.uint8)


def warm(joint: bool = True) -> None:
    """Compile, or load from numba's cache, :func:`part_mlp`, :func:`master_part` and
    with ``joint`` :func:`part` for the types an update passes (on an empty part: no
    product is taken), and :func:`gemm` (NumPy's ``sgemm`` is found and checked:
    :func:`~modrobot.learning.rollout._native.blas`)."""
    from ..rollout import _native

    hid, k = 2, 1
    f32, i64 = np.float32, np.int64
    critic = np.zeros(hid + hid + hid * hid + hid + hid + 1, dtype=f32)
    rows = (np.zeros(1, f32), np.zeros(1, i64), np.zeros((1, 1), f32), np.ones((1, 1), f32))
    # w1 (1 input), b1, w2, b2, w3 (1 action), b3, w3_base, b3_base, log_std
    sizes = [hid, hid, hid * hid, hid, k * hid, k, hid, 1, k]
    p_at = np.cumsum([0, *sizes]).astype(i64)
    part_mlp(
        np.uint64(0), 0, 0, 1, np.zeros(1, i64), np.zeros((1, 1), f32), *rows,
        np.zeros(1, f32), np.zeros(1, f32), np.zeros(p_at[-1], f32), p_at, k, critic, hid,
        0.2, 0.0, 20.0, np.zeros(p_at[-1], f32), np.zeros_like(critic),
        mlp_work_space(1, 1, hid, 1),
    )  # fmt: skip
    grid = np.zeros((1, 1), f32)
    master_part(
        np.uint64(0), 0, 0, np.zeros((1, 1, 1), f32), np.zeros((1, 1), i64), grid, grid, grid,
        np.zeros((1, 2), f32), 1, hid, k, 0.2, 0.0, 20.0, np.zeros((1, 2), f32),
        np.zeros(1, f32), master_work_space(1, hid),
    )  # fmt: skip
    if joint:
        sizes[2] = 2 * hid * hid  # the second layer takes the context too
        p_at = np.cumsum([0, *sizes]).astype(i64)
        part(
            np.uint64(0), 0, 0, 1, np.zeros(1, i64), np.zeros((2, 1, 1, 1), f32),
            np.zeros((1, 1), f32), *rows, np.zeros(1, f32), np.zeros(1, f32),
            np.zeros(p_at[-1], f32), p_at, k, critic, hid, 0.2, 0.0, 20.0,
            np.zeros(p_at[-1], f32), np.zeros_like(critic), work_space(2, 1, 1, 1, hid),
        )  # fmt: skip
    _native.blas()
