"""Compiled kernels of the rollouts' policy: the NumPy actor's, masters' and normalizer's
arithmetic, one environment (row) at a time, without the GIL.

:class:`~modrobot.learning.rollout.numpy_actor.NumpyActor`,
:class:`~modrobot.learning.rollout.numpy_actor.NumpyMaster` (``compiled=True``) and
:meth:`~modrobot.learning.mlsh.normalizer.ObsNormalizer.frozen` (``compiled=True``) run
these instead of NumPy: the 2-hidden-layer tanh MLPs (standard sub-policies, critic,
masters), the joint-by-joint mean (:func:`~modrobot.learning.mlsh.forward.joint_mean`),
the Gaussian actions and log-probabilities, the masters' sampling and the observations'
normalization. Each row is computed on its own, in a fixed order (a sum over a layer's
inputs runs from the first input to the last), so a row's numbers do not depend on the
batch it is computed in; the rounding differs from NumPy's products (BLAS, ``einsum``)
by a few units in the last place, and the normalization is NumPy's to the bit. Calls
release the GIL (``nogil``): two threads run two batches at once.

This module imports numba: only the compiled paths load it (the rollouts with
``compiled``, and the evaluations of runs trained with ``compiled_policy``). The
first compile takes about 13 s; numba's on-disk cache serves later processes (about 1 s:
:func:`warm` loads every kernel before a timed run).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..._compiled import kernel

LOG_2PI = math.log(2.0 * math.pi)


_E = tuple(1.0 / math.factorial(k) for k in range(15))
"""Taylor coefficients of ``exp``, to degree 14."""

_T = (
    1.0,
    -1 / 3,
    2 / 15,
    -17 / 315,
    62 / 2835,
    -1382 / 155925,
    21844 / 6081075,
    -929569 / 638512875,
)
"""Coefficients of ``tanh``'s odd series (of ``a``, ``a^3``, ... ``a^15``)."""


@kernel(nogil=True, error_model="numpy", inline="always")
def _tanh32(v: np.float32) -> np.float32:  # pragma: no cover
    """``tanh`` of a float32 as float32: ``1 - 2 / (exp(2|v|) + 1)`` in float64, ``exp``
    as ``exp(2|v| / 64)`` (its Taylor polynomial to degree 14, ``|v|`` clamped to 20)
    squared 6 times; below 0.1, ``tanh``'s odd series to ``v^15``; ``v`` itself below
    1e-4. The relative error before rounding is about 1e-15 at most: the float32
    result is the exact value's rounding but on (vanishingly rare) near-ties, and, with
    no call, a loop of them vectorizes (about 4 times faster than libm's ``tanh``)."""
    a = min(abs(np.float64(v)), 20.0)
    y = a * (2.0 / 64.0)
    p = _E[13] + y * _E[14]
    p = _E[12] + y * p
    p = _E[11] + y * p
    p = _E[10] + y * p
    p = _E[9] + y * p
    p = _E[8] + y * p
    p = _E[7] + y * p
    p = _E[6] + y * p
    p = _E[5] + y * p
    p = _E[4] + y * p
    p = _E[3] + y * p
    p = _E[2] + y * p
    p = 1.0 + y * p
    p = 1.0 + y * p
    for _ in range(6):
        p = p * p
    t = 1.0 - 2.0 / (p + 1.0)  # cancels below 0.1: there, tanh's odd series instead
    a2 = a * a
    q = _T[7]
    for k in range(6, -1, -1):
        q = _T[k] + a2 * q
    t = a * q if a < 0.1 else t
    t = t if v >= 0.0 else -t
    return v if a < 1e-4 else np.float32(t)


@kernel(nogil=True, error_model="numpy", inline="always")
def _tanh_layer(
    inp: np.ndarray, w: np.ndarray, b: np.ndarray, out: np.ndarray
) -> None:  # pragma: no cover
    """``out = tanh(inp @ w + b)``, the products summed over ``inp`` in order."""
    out[:] = 0.0
    for i in range(inp.shape[0]):
        v = inp[i]
        for j in range(out.shape[0]):
            out[j] += v * w[i, j]
    for j in range(out.shape[0]):
        out[j] = np.tanh(out[j] + b[j])


@kernel(nogil=True, error_model="numpy")
def _tanh_rows32(
    inp: np.ndarray,
    w: np.ndarray,
    b: np.ndarray,
    shift: np.ndarray,
    out: np.ndarray,
    mask: np.ndarray,
) -> None:  # pragma: no cover
    """``out[a] = tanh(inp[a] @ w + shift + b)`` in float32 (``tanh`` by
    :func:`_tanh32`) for the rows ``a`` where ``mask`` is not 0, the products summed over
    ``inp[a]`` in order."""
    for a in range(inp.shape[0]):
        if mask[a] == 0.0:
            continue
        for j in range(out.shape[1]):
            out[a, j] = 0.0
        for i in range(inp.shape[1]):
            v = inp[a, i]
            for j in range(out.shape[1]):
                out[a, j] += v * w[i, j]
        for j in range(out.shape[1]):
            out[a, j] = _tanh32(out[a, j] + shift[j] + b[j])


@kernel(nogil=True, error_model="numpy", inline="always")
def _mlp_row(
    x: np.ndarray,
    w1: np.ndarray,
    b1: np.ndarray,
    w2: np.ndarray,
    b2: np.ndarray,
    w3: np.ndarray,
    b3: np.ndarray,
    h1: np.ndarray,
    h2: np.ndarray,
    out: np.ndarray,
) -> None:  # pragma: no cover
    """One row of :func:`~modrobot.learning.mlsh.numpy_policy.mlp_forward` into ``out``."""
    _tanh_layer(x, w1, b1, h1)
    _tanh_layer(h1, w2, b2, h2)
    out[:] = 0.0
    for i in range(h2.shape[0]):
        v = h2[i]
        for j in range(out.shape[0]):
            out[j] += v * w3[i, j]
    for j in range(out.shape[0]):
        out[j] = out[j] + b3[j]


@kernel(nogil=True, error_model="numpy")
def mlp(
    x: np.ndarray,
    w1: np.ndarray,
    b1: np.ndarray,
    w2: np.ndarray,
    b2: np.ndarray,
    w3: np.ndarray,
    b3: np.ndarray,
    trunk: np.ndarray,
    head: np.ndarray,
) -> np.ndarray:  # pragma: no cover
    """Row ``r`` of the MLP of hidden layers ``trunk[r]`` and output layer ``head[r]``
    at ``x[r]`` (float64): ``w1`` (T, in, h), ``b1`` (T, h), ``w2`` (T, h, h), ``b2``
    (T, h), ``w3`` (S, h, out), ``b3`` (S, out)."""
    n = x.shape[0]
    out = np.empty((n, w3.shape[2]))
    h1 = np.empty(w1.shape[2])
    h2 = np.empty(w2.shape[2])
    for r in range(n):
        t, s = trunk[r], head[r]
        _mlp_row(x[r], w1[t], b1[t], w2[t], b2[t], w3[s], b3[s], h1, h2, out[r])
    return out


@kernel(nogil=True, error_model="numpy", inline="always")
def _gaussian_row(
    mu: np.ndarray,
    log_std: np.ndarray,
    noise: np.ndarray,
    mask: np.ndarray,
    action: np.ndarray,
) -> float:  # pragma: no cover
    """``action = (mu + exp(log_std) * noise) * mask`` (float32) and its log-probability
    (``log_std`` of one entry or one per action)."""
    one = log_std.shape[0] == 1
    logp = 0.0
    for j in range(mu.shape[0]):
        ls = log_std[0] if one else log_std[j]
        m = np.float64(mask[j])
        action[j] = np.float32((mu[j] + np.exp(ls) * noise[j]) * m)
        logp += (-0.5 * noise[j] * noise[j] - ls - 0.5 * LOG_2PI) * m
    return logp


@kernel(nogil=True, error_model="numpy")
def mlp_gaussian(
    x: np.ndarray,
    w1: np.ndarray,
    b1: np.ndarray,
    w2: np.ndarray,
    b2: np.ndarray,
    w3: np.ndarray,
    b3: np.ndarray,
    trunk: np.ndarray,
    which: np.ndarray,
    log_std: np.ndarray,
    noise: np.ndarray,
    mask: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:  # pragma: no cover
    """Actions (float32) and log-probabilities of the standard sub-policies: :func:`mlp`'s
    mean of sub-policy ``which[r]`` (hidden layers ``trunk[r]``) plus
    ``exp(log_std[which[r]]) * noise[r]``, zero where ``mask`` is."""
    n = x.shape[0]
    a = w3.shape[2]
    action = np.empty((n, a), dtype=np.float32)
    logp = np.empty(n)
    h1 = np.empty(w1.shape[2])
    h2 = np.empty(w2.shape[2])
    mu = np.empty(a)
    for r in range(n):
        t, s = trunk[r], which[r]
        _mlp_row(x[r], w1[t], b1[t], w2[t], b2[t], w3[s], b3[s], h1, h2, mu)
        logp[r] = _gaussian_row(mu, log_std[s], noise[r], mask[r], action[r])
    return action, logp


@kernel(nogil=True, error_model="numpy", inline="always")
def _joint_row(
    obs: np.ndarray,
    joint_index: np.ndarray,
    global_index: np.ndarray,
    sign: np.ndarray,
    scaled: np.ndarray,
    error_inputs: np.ndarray,
    w1: np.ndarray,
    b1: np.ndarray,
    w2: np.ndarray,
    b2: np.ndarray,
    w3: np.ndarray,
    b3: float,
    mask: np.ndarray,
    x: np.ndarray,
    z: np.ndarray,
    h: np.ndarray,
    context: np.ndarray,
    shift: np.ndarray,
    g: np.ndarray,
    branch: np.ndarray,
    out: np.ndarray,
) -> None:  # pragma: no cover
    """One row of :func:`~modrobot.learning.mlsh.forward.joint_mean` (float32) into
    ``out``: ``w3`` (h,) and ``b3`` the row's sub-policy's output layer; ``x`` (a, n),
    ``z`` (a, n), ``h`` (a, hid), ``context`` (hid,), ``shift`` (hid,), ``g`` (a, hid),
    ``branch`` (2, a): work space."""
    a_dim, f_dim = joint_index.shape
    hid = h.shape[1]
    for a in range(a_dim):  # joint_inputs: own features, then the shared ones
        for f in range(f_dim):
            x[a, f] = obs[joint_index[a, f]]
        for k in range(global_index.shape[0]):
            x[a, f_dim + k] = obs[global_index[k]]
    square = np.float32(0.0)
    for e in range(error_inputs.shape[0]):
        v = x[0, error_inputs[e]]
        square += v * v
    length = np.float32(np.sqrt(square))
    saturation = np.float32(3.0)  # forward.ERROR_SATURATION
    factor = saturation / max(length, saturation)
    for a in range(a_dim):
        for i in range(x.shape[1]):
            x[a, i] = x[a, i] * (np.float32(1.0) + scaled[i] * (factor - np.float32(1.0)))
    count = np.float32(0.0)
    for a in range(a_dim):
        count += mask[a]
    count = max(count, np.float32(1.0))
    for side in range(2):  # f(x), then f(x') with the odd inputs' signs flipped
        for a in range(a_dim):
            for i in range(x.shape[1]):
                z[a, i] = x[a, i] if side == 0 else x[a, i] * sign[i]
        shift[:] = 0.0
        _tanh_rows32(z, w1, b1, shift, h, mask)  # a padded slot: no context, action 0
        for j in range(hid):
            context[j] = 0.0
        for a in range(a_dim):
            if mask[a] != 0.0:
                for j in range(hid):
                    context[j] += h[a, j] * mask[a]
        for j in range(hid):
            context[j] = context[j] / count
        # the second layer reads (h, context): the context's products, the same for
        # every slot, summed once (into shift, 0 until here), then each slot's own
        for i in range(hid):
            v = context[i]
            for j in range(hid):
                shift[j] += v * w2[hid + i, j]
        _tanh_rows32(h, w2[:hid], b2, shift, g, mask)
        for a in range(a_dim):
            y = np.float32(0.0)
            if mask[a] != 0.0:
                for j in range(hid):
                    y += g[a, j] * w3[j]
                y = y + b3
            branch[side, a] = y
    for a in range(a_dim):
        out[a] = np.float32(0.5) * (branch[0, a] - branch[1, a])


@kernel(nogil=True, error_model="numpy")
def joint_mean(
    obs: np.ndarray,
    joint_index: np.ndarray,
    global_index: np.ndarray,
    sign: np.ndarray,
    scaled: np.ndarray,
    error_inputs: np.ndarray,
    w1: np.ndarray,
    b1: np.ndarray,
    w2: np.ndarray,
    b2: np.ndarray,
    w3: np.ndarray,
    b3: np.ndarray,
    which: np.ndarray,
    mask: np.ndarray,
) -> np.ndarray:  # pragma: no cover
    """:func:`~modrobot.learning.mlsh.forward.joint_mean` of float32 observations and
    weights (``w1`` (n, h), ``b1`` (h,), ``w2`` (2h, h), ``b2`` (h,): the shared network's;
    ``w3`` (k, h, 1), ``b3`` (k, 1): the heads), ``mask`` (float32) given: float32 means."""
    b = obs.shape[0]
    a_dim = joint_index.shape[0]
    n_in = joint_index.shape[1] + global_index.shape[0]
    hid = w1.shape[1]
    out = np.empty((b, a_dim), dtype=np.float32)
    x = np.empty((a_dim, n_in), dtype=np.float32)
    z = np.empty((a_dim, n_in), dtype=np.float32)
    h = np.empty((a_dim, hid), dtype=np.float32)
    context = np.empty(hid, dtype=np.float32)
    shift = np.empty(hid, dtype=np.float32)
    g = np.empty((a_dim, hid), dtype=np.float32)
    branch = np.empty((2, a_dim), dtype=np.float32)
    for r in range(b):
        s = which[r]
        _joint_row(
            obs[r], joint_index, global_index, sign, scaled, error_inputs, w1, b1, w2, b2,
            w3[s, :, 0], b3[s, 0], mask[r], x, z, h, context, shift, g, branch, out[r],
        )  # fmt: skip
    return out


@kernel(nogil=True, error_model="numpy")
def joint_gaussian(
    obs: np.ndarray,
    joint_index: np.ndarray,
    global_index: np.ndarray,
    sign: np.ndarray,
    scaled: np.ndarray,
    error_inputs: np.ndarray,
    w1: np.ndarray,
    b1: np.ndarray,
    w2: np.ndarray,
    b2: np.ndarray,
    w3: np.ndarray,
    b3: np.ndarray,
    which: np.ndarray,
    log_std: np.ndarray,
    noise: np.ndarray,
    mask: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:  # pragma: no cover
    """Actions (float32) and log-probabilities of the joint-by-joint sub-policies:
    :func:`joint_mean` (float32, then float64) plus ``exp(log_std[which[r]]) * noise[r]``,
    zero where ``mask`` is."""
    b = obs.shape[0]
    a_dim = joint_index.shape[0]
    n_in = joint_index.shape[1] + global_index.shape[0]
    hid = w1.shape[1]
    action = np.empty((b, a_dim), dtype=np.float32)
    logp = np.empty(b)
    mean = np.empty(a_dim, dtype=np.float32)
    mu = np.empty(a_dim)
    x = np.empty((a_dim, n_in), dtype=np.float32)
    z = np.empty((a_dim, n_in), dtype=np.float32)
    h = np.empty((a_dim, hid), dtype=np.float32)
    context = np.empty(hid, dtype=np.float32)
    shift = np.empty(hid, dtype=np.float32)
    g = np.empty((a_dim, hid), dtype=np.float32)
    branch = np.empty((2, a_dim), dtype=np.float32)
    for r in range(b):
        s = which[r]
        _joint_row(
            obs[r], joint_index, global_index, sign, scaled, error_inputs, w1, b1, w2, b2,
            w3[s, :, 0], b3[s, 0], mask[r], x, z, h, context, shift, g, branch, mean,
        )  # fmt: skip
        for j in range(a_dim):
            mu[j] = np.float64(mean[j])
        logp[r] = _gaussian_row(mu, log_std[s], noise[r], mask[r], action[r])
    return action, logp


@kernel(nogil=True, error_model="numpy", inline="always")
def _choose_row(
    x: np.ndarray,
    w1: np.ndarray,
    b1: np.ndarray,
    w2: np.ndarray,
    b2: np.ndarray,
    w3: np.ndarray,
    b3: np.ndarray,
    u: float,
    h1: np.ndarray,
    h2: np.ndarray,
    logits: np.ndarray,
    logp: np.ndarray,
) -> int:  # pragma: no cover
    """One row of :func:`choose`: the choice for the draw ``u``, the log-softmax into
    ``logp`` (``h1``, ``h2``, ``logits``: work space)."""
    k_dim = w3.shape[1]
    _mlp_row(x, w1, b1, w2, b2, w3, b3, h1, h2, logits)
    top = logits[0]
    for j in range(1, k_dim):
        top = max(top, logits[j])
    total = 0.0
    for j in range(k_dim):
        logits[j] = logits[j] - top
        total += np.exp(logits[j])
    log_total = np.log(total)
    below, cumulative = 0, 0.0
    for j in range(k_dim):
        logp[j] = logits[j] - log_total
        cumulative += np.exp(logp[j])
        if cumulative < u:
            below += 1
    return min(below, k_dim - 1)


@kernel(nogil=True, error_model="numpy")
def choose(
    x: np.ndarray,
    w1: np.ndarray,
    b1: np.ndarray,
    w2: np.ndarray,
    b2: np.ndarray,
    w3: np.ndarray,
    b3: np.ndarray,
    u: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:  # pragma: no cover
    """A master's choices at ``x`` (layers (in, h), (h,), ..., (h, K), (K,)) for the
    uniform draws ``u``: the first index whose cumulative probability reaches ``u[r]``
    (the last when rounding leaves them all below), and the log-softmax of the logits."""
    n = x.shape[0]
    k_dim = w3.shape[1]
    logp = np.empty((n, k_dim))
    pick = np.empty(n, dtype=np.int64)
    h1 = np.empty(w1.shape[1])
    h2 = np.empty(w2.shape[1])
    logits = np.empty(k_dim)
    for r in range(n):
        pick[r] = _choose_row(x[r], w1, b1, w2, b2, w3, b3, u[r], h1, h2, logits, logp[r])
    return pick, logp


@kernel(nogil=True, error_model="numpy")
def normalize(
    obs: np.ndarray, mask: np.ndarray, mean: np.ndarray, std: np.ndarray, clip: np.ndarray
) -> np.ndarray:  # pragma: no cover
    """``clip((obs - mean) / std, -clip, clip) * mask`` in float64, as float32 (``clip``
    one per entry): NumPy's numbers to the bit."""
    n, size = obs.shape
    out = np.empty((n, size), dtype=np.float32)
    for r in range(n):
        _normalize_row(obs[r], mask[r], mean, std, clip, out[r])
    return out


@kernel(nogil=True, error_model="numpy", inline="always")
def _normalize_row(
    obs: np.ndarray,
    mask: np.ndarray,
    mean: np.ndarray,
    std: np.ndarray,
    clip: np.ndarray,
    out: np.ndarray,
) -> None:  # pragma: no cover
    """One row of :func:`normalize` into ``out``."""
    for i in range(obs.shape[0]):
        v = (np.float64(obs[i]) - mean[i]) / std[i]
        c = clip[i]
        if v < -c:
            v = -c
        elif v > c:
            v = c
        out[i] = np.float32(v * np.float64(mask[i]))


def joint_arguments(p: Any) -> tuple[np.ndarray, ...]:
    """The joint-by-joint weights (a :class:`~modrobot.learning.mlsh.forward.
    JointWeights`) as :func:`joint_mean` and :func:`joint_gaussian` read them, after the
    observations: int64 indices and float32 numbers in C order (the kernels' loops over a
    layer's outputs then read consecutive floats and vectorize: torch's weights are
    transposed views, whose rows are strided)."""
    ints = (p.joint_index, p.global_index)
    floats = (p.sign, p.scaled)
    layers = (p.w1[0], p.b1[0], p.w2[0], p.b2[0], p.w3, p.b3)
    return (
        *(np.ascontiguousarray(a, dtype=np.int64) for a in ints),
        *(np.ascontiguousarray(a, dtype=np.float32) for a in floats),
        np.ascontiguousarray(p.error_inputs, dtype=np.int64),
        *(np.ascontiguousarray(a, dtype=np.float32) for a in layers),
    )


def joint_means(
    args: tuple[np.ndarray, ...], x: np.ndarray, which: np.ndarray, mask: np.ndarray | None
) -> np.ndarray:
    """:func:`joint_mean` of :func:`joint_arguments` ``args`` at the observations ``x``
    (float32 in the kernel), as float64; ``mask``: the real joints (``None``: all)."""
    slots = args[0].shape[0]
    real = (
        np.ones((len(x), slots), dtype=np.float32)
        if mask is None
        else np.ascontiguousarray(mask, dtype=np.float32)
    )
    x32 = np.ascontiguousarray(x, dtype=np.float32)
    kernel: Any = joint_mean  # its 11 weights' arrays are ``args``
    mu: np.ndarray = kernel(x32, *args, np.ascontiguousarray(which, dtype=np.int64), real)
    return mu.astype(np.float64)


_WARM: list[float] = []
"""The seconds :func:`warm` took, once it ran."""


def warm() -> float:
    """Compile, or load from numba's cache, every kernel here for the argument types the
    rollouts pass (float32 observations and masks, float64 weights and noise, int64
    indices; the joint-by-joint weights in float32) with tiny arrays, and return the
    seconds it took (0 after the first call in a process). The first call after install
    compiles them (about 13 s); later processes load them (about 1 s)."""
    if _WARM:
        return 0.0
    import time

    start = time.perf_counter()
    f32, f64, i64 = np.float32, np.float64, np.int64
    x = np.zeros((1, 3), dtype=f32)
    mask = np.ones((1, 2), dtype=f32)
    noise = np.zeros((1, 2))
    zero = np.zeros(1, dtype=i64)
    w = (np.zeros((1, 3, 2)), np.zeros((1, 2)), np.zeros((1, 2, 2)), np.zeros((1, 2)))
    heads = (np.zeros((1, 2, 2)), np.zeros((1, 2)))
    mlp(x, *w, *heads, zero, zero)
    mlp_gaussian(x, *w, *heads, zero, zero, np.zeros((1, 2)), noise, mask)
    choose(x, w[0][0], w[1][0], w[2][0], w[3][0], heads[0][0], heads[1][0], np.zeros(1))
    normalize(x, np.ones((1, 3), dtype=f32), np.zeros(3), np.ones(3), np.ones(3))
    joint = (
        np.zeros((2, 1), dtype=i64),
        np.zeros(1, dtype=i64),
        np.ones(2, dtype=f32),
        np.zeros(2, dtype=f32),
        np.zeros(1, dtype=i64),
        np.zeros((2, 2), dtype=f32),
        np.zeros(2, dtype=f32),
        np.zeros((4, 2), dtype=f32),
        np.zeros(2, dtype=f32),
        np.zeros((1, 2, 1), dtype=f32),
        np.zeros((1, 1), dtype=f32),
    )
    joint_mean(x, *joint, zero, mask)
    joint_gaussian(x, *joint, zero, np.zeros((1, 1), dtype=f64), noise, mask)
    _WARM.append(time.perf_counter() - start)
    return _WARM[0]
