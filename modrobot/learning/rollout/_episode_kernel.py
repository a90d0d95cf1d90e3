"""A rollout's episodes in one compiled call per robot: :func:`episodes`.

:func:`~modrobot.learning.rollout.numpy_actor.collect` steps its environments one
control period at a time, from Python: the masters' choices, the policy's actions, the
physics (``mujoco.batch``), the observations and their normalization, each a call. Here
the whole episode of every environment of one :class:`~modrobot.learning.envs.
reach_batch.ReachBatch` runs in one numba call, without the GIL and with no Python
between the periods, by the same row functions in the same order: the masters'
(:func:`~modrobot.learning.mlsh._forward_kernel._choose_row`), the sub-policies' and the
critic's rows, :mod:`~modrobot.learning.envs._step_kernel`'s ``control``, ``observe``
and ``finish``, and between them MuJoCo's C functions
(:mod:`~modrobot.learning.rollout._native`: the state row loaded into a MuJoCo data,
``mj_step`` for each substep, the positions and velocities the observation reads
computed at the new state, the row saved: ``mujoco.batch``'s numbers). The random
draws are made beforehand, in the order the generators give them in ``collect``. So
the arrays are ``collect``'s, to the bit (``tests/learning/test_episodes.py``).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from llvmlite import ir
from numba.core import types
from numba.extending import intrinsic

from ..._compiled import kernel
from ..envs import _step_kernel as step
from ..mlsh._forward_kernel import (
    _choose_row,
    _gaussian_row,
    _joint_row,
    _mlp_row,
    _normalize_row,
)

SET_STATE, GET_STATE, STEP, KINEMATICS, COM_POS, COM_VEL, DGESV = range(7)
"""Rows of the functions' addresses (:data:`~._native.MUJOCO_NAMES`, then ``dgesv``)."""


def _pointer(builder: Any, value: Any) -> Any:
    return builder.inttoptr(value, ir.IntType(8).as_pointer())


def _call_typing(typingctx: Any, fn: Any, *args: Any) -> Any:  # pragma: no cover
    """``fn(*args)``: a C function of pointers returning nothing, called at the address
    ``fn`` with the addresses ``args`` (all unsigned 64-bit integers)."""
    sig = types.void(fn, *args)

    def codegen(context: Any, builder: Any, signature: Any, values: Any) -> Any:
        pointer = ir.IntType(8).as_pointer()
        fnty = ir.FunctionType(ir.VoidType(), [pointer] * len(args))
        callee = builder.inttoptr(values[0], fnty.as_pointer())
        builder.call(callee, [_pointer(builder, v) for v in values[1:]])
        return context.get_dummy_value()

    return sig, codegen


def _state_typing(  # pragma: no cover
    typingctx: Any, fn: Any, m: Any, d: Any, row: Any, sig: Any
) -> Any:
    """``fn(m, d, row, sig)``: ``mj_setState`` or ``mj_getState`` (three pointers and an
    ``int``)."""
    signature = types.void(fn, m, d, row, sig)

    def codegen(context: Any, builder: Any, signature: Any, values: Any) -> Any:
        pointer, i32 = ir.IntType(8).as_pointer(), ir.IntType(32)
        fnty = ir.FunctionType(ir.VoidType(), [pointer, pointer, pointer, i32])
        callee = builder.inttoptr(values[0], fnty.as_pointer())
        args = [_pointer(builder, v) for v in values[1:4]]
        builder.call(callee, [*args, builder.trunc(values[4], i32)])
        return context.get_dummy_value()

    return signature, codegen


def _call2_typing(typingctx: Any, fn: Any, a: Any, b: Any) -> Any:  # pragma: no cover
    return _call_typing(typingctx, fn, a, b)


def _call8_typing(  # pragma: no cover
    typingctx: Any, fn: Any, a: Any, b: Any, c: Any, d: Any, e: Any, f: Any, g: Any, h: Any
) -> Any:
    return _call_typing(typingctx, fn, a, b, c, d, e, f, g, h)


_call2: Any = intrinsic(_call2_typing)
_call8: Any = intrinsic(_call8_typing)
_state: Any = intrinsic(_state_typing)


@kernel(nogil=True)
def inverse3(  # pragma: no cover
    fn: np.uint64,
    gram: np.ndarray,
    out: np.ndarray,
    a: np.ndarray,
    b: np.ndarray,
    ipiv: np.ndarray,
    sizes: np.ndarray,
) -> int:
    """``out = np.linalg.inv(gram)`` of one 3x3 matrix as NumPy computes it: LAPACK's
    ``dgesv`` (at the address ``fn``) of the matrix in column order against the identity
    (``a``, ``b`` (9,), ``ipiv`` (3,) and ``sizes`` (5,: n, nrhs, lda, ldb, info) of
    LAPACK's integer type: work space); returns LAPACK's ``info`` (0: inverted)."""
    for c in range(3):
        for r in range(3):
            a[c * 3 + r] = gram[r, c]
            b[c * 3 + r] = 1.0 if r == c else 0.0
    for k in range(4):
        sizes[k] = 3
    sizes[4] = 0
    p, size = np.uint64(sizes.ctypes.data), np.uint64(sizes.itemsize)
    _call8(
        fn, p, p + size, np.uint64(a.ctypes.data), p + np.uint64(2) * size,
        np.uint64(ipiv.ctypes.data), np.uint64(b.ctypes.data), p + np.uint64(3) * size,
        p + np.uint64(4) * size,
    )  # fmt: skip
    for c in range(3):
        for r in range(3):
            out[r, c] = b[c * 3 + r]
    return int(sizes[4])


@kernel(nogil=True)
def _physics(  # pragma: no cover
    fns: np.ndarray,
    models: np.ndarray,
    data: np.uint64,
    spec: int,
    substeps: int,
    state: np.ndarray,
    fields: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    copies: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
) -> None:
    """One control period of every row of ``state`` (``mujoco.batch``'s step with
    ``stage=mjSTAGE_VEL`` for the fields read here, one simulation after the other on the
    data ``data``): the row loaded, ``substeps`` steps, ``mj_kinematics``, ``mj_comPos``
    and ``mj_comVel`` at the new state, the row saved; the data's ``site_xpos``,
    ``cvel``, ``subtree_com`` and ``cdof`` (``fields``: views of it) copied into the
    rows' (``copies``)."""
    row_bytes = np.uint64(state.strides[0])
    base = np.uint64(state.ctypes.data)
    for i in range(state.shape[0]):
        m = models[i]
        row = base + np.uint64(i) * row_bytes
        _state(fns[SET_STATE], m, data, row, spec)
        for _ in range(substeps):
            _call2(fns[STEP], m, data)
        _call2(fns[KINEMATICS], m, data)
        _call2(fns[COM_POS], m, data)
        _call2(fns[COM_VEL], m, data)
        _state(fns[GET_STATE], m, data, row, spec)
        copies[0][i] = fields[0]
        copies[1][i] = fields[1]
        copies[2][i] = fields[2]
        copies[3][i] = fields[3]


@kernel(nogil=True, error_model="numpy", inline="always")
def _mean_work(  # pragma: no cover
    jw: tuple[Any, ...], mw: tuple[Any, ...], a_dim: int
) -> tuple[Any, ...]:
    """Work space of :func:`_mean_row` (the joint rows', then the mean and the MLP's)."""
    joint_index, global_index, jw1 = jw[0], jw[1], jw[5]
    n_in = joint_index.shape[1] + global_index.shape[0]
    hid = jw1.shape[1]
    return (
        np.empty((a_dim, n_in), dtype=np.float32),
        np.empty((a_dim, n_in), dtype=np.float32),
        np.empty((a_dim, hid), dtype=np.float32),
        np.empty(hid, dtype=np.float32),
        np.empty(hid, dtype=np.float32),
        np.empty((a_dim, hid), dtype=np.float32),
        np.empty((2, a_dim), dtype=np.float32),
        np.empty(a_dim, dtype=np.float32),
        np.empty(a_dim),
        np.empty(mw[0].shape[2]),
        np.empty(mw[2].shape[2]),
    )


@kernel(nogil=True, error_model="numpy", inline="always")
def _mean_row(  # pragma: no cover
    policy: tuple[Any, ...], x: np.ndarray, mask: np.ndarray, s: int, work: tuple[Any, ...]
) -> np.ndarray:
    """The mean action of sub-policy ``s`` at the normalized row ``x`` (float64, into
    ``work``'s): the joint-by-joint network's in float32, or the MLP's (hidden layers of
    the shared trunk or of ``s``), as ``NumpyActor``'s and ``NumpyPolicy``'s kernels."""
    joint, jw, mw, shared = policy[0], policy[1], policy[2], policy[3]
    joint_index, global_index, sign, scaled, error_inputs, jw1, jb1, jw2, jb2, jw3, jb3 = jw
    w1, b1, w2, b2, w3, b3 = mw
    jx, jz, jh, context, shift, jg, branch, mean32, mu, h1, h2 = work
    if joint:
        _joint_row(
            x, joint_index, global_index, sign, scaled, error_inputs, jw1, jb1, jw2, jb2,
            jw3[s, :, 0], jb3[s, 0], mask, jx, jz, jh, context, shift, jg, branch, mean32,
        )  # fmt: skip
        for j in range(mu.shape[0]):
            mu[j] = np.float64(mean32[j])
    else:
        tr = 0 if shared else s
        _mlp_row(x, w1[tr], b1[tr], w2[tr], b2[tr], w3[s], b3[s], h1, h2, mu)
    return mu


@kernel(nogil=True, error_model="numpy", inline="always")
def _results(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:  # pragma: no cover
    """:func:`_period`'s outputs for ``n`` rows: rewards, terminations, truncations and
    distances."""
    return (
        np.empty(n), np.zeros(n, dtype=np.bool_), np.zeros(n, dtype=np.bool_), np.empty(n),
    )  # fmt: skip


@kernel(nogil=True, error_model="numpy", inline="always")
def _period(  # pragma: no cover
    sim: tuple[Any, ...],
    batch: tuple[Any, ...],
    action: np.ndarray,
    obs: np.ndarray,
    results: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
) -> int:
    """``ReachBatch.step_into`` of one batch: the actions' controls, the physics
    (:func:`_physics`), the observations into ``obs`` (padded rows) and the rewards,
    episode ends and distances into ``results``; returns 0, or LAPACK's ``info`` where
    a damped Gram matrix could not be inverted."""
    fns, models, data, spec, substeps, fields, copies = sim
    (
        ints, floats, idx, lim, ctrl, latency, clipped, state, target, steps, noise, std_row,
        obs_rows, error, columns, frame, gram, bounds, rows, source, out_target, descriptor,
        start, inverse, work_a, work_b, ipiv, sizes,
    ) = batch  # fmt: skip
    reward, terminated, truncated, distance = results
    step.control(action, rows, ints, idx, lim, ctrl, latency, clipped, state)
    _physics(fns, models, data, spec, substeps, state, fields, copies)
    site_xpos, cvel, com, cdof = copies
    step.observe(
        site_xpos, cvel, com, site_xpos, com, cdof, state, target, ctrl, clipped, steps, ints,
        floats, idx, noise, std_row, obs_rows, error, columns, frame, gram, bounds, rows, obs,
        source, out_target, descriptor, start, reward, terminated, truncated, distance,
    )  # fmt: skip
    if ints[step.PRODUCTS]:
        for i in range(rows.shape[0]):
            info = inverse3(fns[DGESV], gram[i], inverse[i], work_a, work_b, ipiv, sizes)
            if info != 0:
                return info
        step.finish(
            obs_rows, columns, inverse, ints, bounds, rows, obs, source, out_target,
            descriptor, start,
        )  # fmt: skip
    return 0


@kernel(nogil=True, error_model="numpy")
def episodes(  # pragma: no cover
    sim: tuple[Any, ...],
    batch: tuple[Any, ...],
    policy: tuple[Any, ...],
    masters: tuple[Any, ...],
    draws: tuple[np.ndarray, np.ndarray, np.ndarray],
    norm: tuple[np.ndarray, np.ndarray, np.ndarray],
    masks: tuple[np.ndarray, np.ndarray],
    carry: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    out: tuple[Any, ...],
    horizon: int,
    macro: int,
    values: bool,
) -> int:
    """Every control period of the episodes of one batch's environments, as ``collect``
    steps them, the results written at their rows of the slice's arrays.

    Args:
        sim: ``(fns, models, data, spec, substeps, fields, copies)``: the C functions'
            addresses, each row's model address, the work data's address, the state
            rows' specification, the substeps, the work data's field views and the rows'
            copies of them (:func:`_physics`).
        batch: The batch's compiled parameters, as ``ReachBatch.step_into`` passes
            them to ``control``, ``observe`` and ``finish``, with ``rows``, ``source``,
            ``target``, ``descriptor``, ``start`` and the inverse's work space.
        policy: ``(joint, joint weights, mlp weights, shared trunk, log_std, critic)``.
        masters: ``(has, pi, v)``: which rows have a master, its policy's and value's
            layers stacked by row.
        draws: ``(u, override, normals)``: each row's uniform draw of every master
            decision, the random sub-policy replacing its choice (-1: none), and the
            action noise of every period, (rows, periods, ...).
        norm: The frozen normalizer's ``(mean, std, clip)``.
        masks: The observation and action masks of the rows, float32.
        carry: ``(obs, x, current, action)``: the padded observations (float32), their
            normalized rows, each row's sub-policy and actions, kept between periods.
        out: ``collect``'s arrays: raw, x, act, logp, value, reward, term, done, which,
            m_x, m_k, m_logp, m_val, last_x, last_value, last_mvalue, final_distance.
        values: Evaluate the critic (else its values stay 0).

    Returns:
        0, or LAPACK's ``info`` where a damped Gram matrix could not be inverted.
    """
    rows = batch[18]
    joint, jw, mw, shared, log_std, critic = policy
    has_master, pi, vw = masters
    u, override, normals = draws
    mean, std, clip = norm
    omask, amask = masks
    obs, x, current, action = carry
    (
        raw, xo, act, logp, value, reward, term, done, which, m_x, m_k, m_logp, m_val,
        last_x, last_value, last_mvalue, final_distance,
    ) = out  # fmt: skip
    cw1, cb1, cw2, cb2, cw3, cb3 = critic
    pw1, pb1, pw2, pb2, pw3, pb3 = pi
    vw1, vb1, vw2, vb2, vw3, vb3 = vw
    means = (joint, jw, mw, shared)
    n = rows.shape[0]
    n_all, a_dim = action.shape
    # work space: the means', the critic's and the masters'
    work = _mean_work(jw, mw, a_dim)
    c1 = np.empty(cw1.shape[1])
    c2 = np.empty(cw2.shape[1])
    one = np.empty(1)
    k_dim = pw3.shape[2]
    p1 = np.empty(pw1.shape[2])
    p2 = np.empty(pw2.shape[2])
    logits = np.empty(k_dim)
    logp_all = np.empty(k_dim)
    v1 = np.empty(vw1.shape[2])
    v2 = np.empty(vw2.shape[2])
    results = _results(n_all)
    r_reward, r_term, r_trunc, r_dist = results
    tail = max(horizon - 10, 0)
    for t in range(horizon):
        if t % macro == 0:
            m = t // macro
            for i in range(n):
                r = rows[i]
                m_x[m, r] = x[r]
                if has_master[r]:
                    pick = _choose_row(
                        x[r], pw1[r], pb1[r], pw2[r], pb2[r], pw3[r], pb3[r], u[r, m],
                        p1, p2, logits, logp_all,
                    )  # fmt: skip
                    choice = pick if override[r, m] < 0 else override[r, m]
                    m_k[m, r] = choice
                    m_logp[m, r] = logp_all[choice]
                    _mlp_row(x[r], vw1[r], vb1[r], vw2[r], vb2[r], vw3[r], vb3[r], v1, v2, one)
                    m_val[m, r] = one[0]
                current[r] = m_k[m, r]
        for i in range(n):
            r = rows[i]
            s = current[r]
            mu = _mean_row(means, x[r], amask[r], s, work)
            logp[t, r] = _gaussian_row(mu, log_std[s], normals[r, t], amask[r], action[r])
            for k in range(obs.shape[1]):
                raw[t, r, k] = np.float64(obs[r, k])
            xo[t, r] = x[r]
            act[t, r] = action[r]
            if values:
                _mlp_row(x[r], cw1, cb1, cw2, cb2, cw3, cb3, c1, c2, one)
                value[t, r] = one[0]
            which[t, r] = s
        info = _period(sim, batch, action, obs, results)
        if info != 0:
            return info
        for i in range(n):
            r = rows[i]
            reward[t, r] = r_reward[r]
            term[t, r] = r_term[r]
            done[t, r] = r_term[r] or r_trunc[r]
            if t == tail:
                final_distance[r] = r_dist[r]
            elif t > tail:
                final_distance[r] += r_dist[r]
            _normalize_row(obs[r], omask[r], mean, std, clip, x[r])
    for i in range(n):
        r = rows[i]
        final_distance[r] = final_distance[r] / (horizon - tail)
        last_x[r] = x[r]
        if values:
            _mlp_row(x[r], cw1, cb1, cw2, cb2, cw3, cb3, c1, c2, one)
            last_value[r] = one[0]
        if has_master[r]:
            _mlp_row(x[r], vw1[r], vb1[r], vw2[r], vb2[r], vw3[r], vb3[r], v1, v2, one)
            last_mvalue[r] = one[0]
    return 0


@kernel(nogil=True, error_model="numpy")
def deterministic(  # pragma: no cover
    sim: tuple[Any, ...],
    batch: tuple[Any, ...],
    policy: tuple[Any, ...],
    norm: tuple[np.ndarray, np.ndarray, np.ndarray],
    masks: tuple[np.ndarray, np.ndarray],
    carry: tuple[np.ndarray, np.ndarray, np.ndarray],
    ee: np.ndarray,
    which: np.ndarray,
    first: int,
    last: int,
) -> int:
    """Control periods ``first`` to ``last - 1`` of an evaluation's episodes of one
    batch (:meth:`~modrobot.learning.results.evaluate.Evaluator.run` with the compiled
    means): each row's observation normalized, the mean action of its sub-policy
    ``which[r, t]`` (zero where masked, float32), the environments' step, and the end
    effector's position into ``ee[r, t]``.

    Args:
        sim, batch: As :func:`episodes`'.
        policy: ``(joint, joint weights, mlp weights, shared trunk)``.
        norm: The normalizer's ``(mean, std, clip)``.
        masks: The observation and action masks of the rows, float32.
        carry: ``(obs, x, action)``: the padded observations (float32), their normalized
            rows and the actions, kept between calls.

    Returns:
        0, or LAPACK's ``info`` where a damped Gram matrix could not be inverted.
    """
    rows, site = batch[18], batch[0][step.SITE]
    mean, std, clip = norm
    omask, amask = masks
    obs, x, action = carry
    n = rows.shape[0]
    n_all, a_dim = action.shape
    work = _mean_work(policy[1], policy[2], a_dim)
    results = _results(n_all)
    site_xpos = sim[6][0]
    for t in range(first, last):
        for i in range(n):
            r = rows[i]
            _normalize_row(obs[r], omask[r], mean, std, clip, x[r])
            mu = _mean_row(policy, x[r], amask[r], which[r, t], work)
            for j in range(a_dim):
                action[r, j] = np.float32(mu[j] * np.float64(amask[r, j]))
        info = _period(sim, batch, action, obs, results)
        if info != 0:
            return info
        for i in range(n):
            r = rows[i]
            for k in range(3):
                ee[r, t, k] = site_xpos[i, site, k]
    return 0


_WARM: list[float] = []
"""The seconds the first :func:`warm` of this process took (empty before it)."""


def warm(lapack_int: type = np.int64) -> float:
    """Load :func:`episodes` and :func:`deterministic` (compile them when numba's cache
    holds none: 30-40 s) with calls of no environment and no period, of the types of
    real ones (``lapack_int``: LAPACK's integers), which touch no C function; once per
    process, returning the seconds it took (0 after the first call)."""
    if _WARM:
        return 0.0
    import time

    start = time.perf_counter()
    f32, f64, i64, u64 = np.float32, np.float64, np.int64, np.uint64

    def z(ndim: int, dtype: Any = f64) -> np.ndarray:
        return np.zeros((1,) * ndim, dtype=dtype)

    def mlp() -> tuple[np.ndarray, ...]:
        return z(2), z(1), z(2), z(1), z(2), z(1)

    def stacked() -> tuple[np.ndarray, ...]:
        return z(3), z(2), z(3), z(2), z(3), z(2)

    no_rows = np.zeros(0, dtype=i64)
    sim = (
        np.zeros(7, dtype=u64), np.zeros(0, dtype=u64), u64(0), 0, 0,
        (z(2), z(2), z(2), z(2)), (z(3), z(3), z(3), z(3)),
    )  # fmt: skip
    batch = (
        z(1, i64), z(1), z(2, i64), z(3), z(2), z(3), z(2), z(2), z(2), z(1, i64), z(2), z(1),
        z(2), z(2), z(3), z(4), z(3), z(3), no_rows, z(1, i64), z(1, i64), z(2, f32), -1, z(3),
        z(1), z(1), z(1, lapack_int), z(1, lapack_int),
    )  # fmt: skip
    joint = (
        z(2, i64), z(1, i64), z(1, f32), z(1, f32), z(1, i64), z(2, f32), z(1, f32), z(2, f32),
        z(1, f32), z(3, f32), z(2, f32),
    )  # fmt: skip
    policy = (False, joint, stacked(), True, z(2), mlp())
    masters = (z(1, np.bool_), stacked(), stacked())
    draws = (z(2), z(2, i64), z(3))
    norm = (z(1), z(1), z(1))
    masks = (z(2, f32), z(2, f32))
    carry = (z(2, f32), z(2, f32), z(1, i64), z(2, f32))
    out = (
        z(3), z(3, f32), z(3, f32), z(2), z(2), z(2), z(2, np.bool_), z(2, np.bool_),
        z(2, i64), z(3, f32), z(2, i64), z(2), z(2), z(2, f32), z(1), z(1), z(1),
    )  # fmt: skip
    episodes(sim, batch, policy, masters, draws, norm, masks, carry, out, 0, 1, True)
    deterministic(
        sim, batch, policy[:4], norm, masks, (carry[0], carry[1], carry[3]), z(3), z(2, i64),
        0, 0,
    )  # fmt: skip
    _WARM.append(time.perf_counter() - start)
    return _WARM[0]
