"""The descent of :mod:`.batch_ik` as one compiled loop (numba).

:func:`descend` runs :func:`.batch_ik._descend`'s Levenberg-Marquardt on every row of a
batch, pair after pair (the ``per`` consecutive rows of one (candidate, goal) pair step
together; rows of different pairs never meet, so a pair's result does not depend on the
rest of the batch). Everything one iteration needs is computed here, row by row, on
scalars and 3-vectors: the bodies' poses on the tool's path, the tool frame, its Jacobian
(linear rows; angular rows weighted per goal when some goal has an orientation), the
rotation error ``log(R_goal R^T)``, the damped solve (a Cholesky factorization of the
symmetric positive definite ``J J^T + lambda I``), the step clip and the projection onto
the joint limits. The results equal the NumPy formulation's to rounding (another order of
summation, another solve).

The kernel is compiled on its first call and cached next to this file (or in numba's user
cache when this folder is not writable; in each process when neither is:
:mod:`modrobot._compiled`); :func:`warm` loads it with a tiny call of the
very types of a real call, so that a worker does not pay for it on its first batch.
"""

from __future__ import annotations

import math

import numpy as np

from .._compiled import kernel

TWO_PI = 2.0 * math.pi


@kernel(nogil=True)
def _rotation_error(  # pragma: no cover
    target: np.ndarray, rot: np.ndarray, out: np.ndarray, r: np.ndarray
) -> float:
    """``log(target rot^T)`` as a rotation vector into ``out`` (3,) [rad] (``r``: 3x3
    scratch); returns its norm."""
    for i in range(3):
        for j in range(3):
            r[i, j] = target[i, 0] * rot[j, 0] + target[i, 1] * rot[j, 1] + target[i, 2] * rot[j, 2]
    v0 = 0.5 * (r[2, 1] - r[1, 2])
    v1 = 0.5 * (r[0, 2] - r[2, 0])
    v2 = 0.5 * (r[1, 0] - r[0, 1])
    s = math.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
    c = 0.5 * (r[0, 0] + r[1, 1] + r[2, 2] - 1.0)
    angle = math.atan2(s, c)
    scale = angle / max(s, 1e-300) if s > 1e-12 else 1.0
    out[0], out[1], out[2] = v0 * scale, v1 * scale, v2 * scale
    if s < 1e-6 and c < 0.0:  # a half turn: the axis from R + I, its longest column
        best, col = -1.0, 0
        for j in range(3):
            a0, a1, a2 = r[0, j] + (j == 0), r[1, j] + (j == 1), r[2, j] + (j == 2)
            length = math.sqrt(a0 * a0 + a1 * a1 + a2 * a2)
            if length > best:
                best, col = length, j
        for i in range(3):
            out[i] = math.pi * (r[i, col] + (i == col)) / best
    return math.sqrt(out[0] * out[0] + out[1] * out[1] + out[2] * out[2])


@kernel(nogil=True)
def _tool(  # pragma: no cover
    q: np.ndarray,
    ci: int,
    rk0: np.ndarray,
    rk1: np.ndarray,
    rk2: np.ndarray,
    t: np.ndarray,
    raxis: np.ndarray,
    tool_place: np.ndarray,
    parent: np.ndarray,
    order: np.ndarray,
    on_path: np.ndarray,
    prismatic: np.ndarray,
    tool_body: int,
    rot: np.ndarray,
    pos: np.ndarray,
    scratch: np.ndarray,
) -> None:
    """The poses of the bodies on the tool's path (``rot`` (n + 1, 3, 3), ``pos``
    (n + 1, 3), in the base frame) and the tool frame (``scratch[1]``: [R | p]) of
    configuration ``q`` of chain row ``ci`` (``scratch[0]``: work space)."""
    n = parent.shape[0]
    lr, lt = scratch[0, :, :3], scratch[0, :, 3]
    r_tool, p_tool = scratch[1, :, :3], scratch[1, :, 3]
    for i in range(3):
        for j in range(3):
            rot[0, i, j] = 1.0 if i == j else 0.0
        pos[0, i] = 0.0
    for k in range(n):
        if not on_path[k]:
            continue
        x = q[order[k]]
        b = parent[k]
        if prismatic[k]:
            for i in range(3):
                for j in range(3):
                    lr[i, j] = rk0[ci, k, i, j]
                lt[i] = t[ci, k, i] + x * raxis[ci, k, i]
        else:
            sn, c1 = math.sin(x), 1.0 - math.cos(x)
            for i in range(3):
                for j in range(3):
                    lr[i, j] = rk0[ci, k, i, j] + (sn * rk1[ci, k, i, j] + c1 * rk2[ci, k, i, j])
                lt[i] = t[ci, k, i]
        if b == 0:
            for i in range(3):
                for j in range(3):
                    rot[k + 1, i, j] = lr[i, j]
                pos[k + 1, i] = lt[i]
        else:
            for i in range(3):
                for j in range(3):
                    rot[k + 1, i, j] = (
                        rot[b, i, 0] * lr[0, j] + rot[b, i, 1] * lr[1, j] + rot[b, i, 2] * lr[2, j]
                    )
                pos[k + 1, i] = (
                    rot[b, i, 0] * lt[0] + rot[b, i, 1] * lt[1] + rot[b, i, 2] * lt[2] + pos[b, i]
                )
    # the tool frame
    tb = tool_body
    for i in range(3):
        for j in range(3):
            r_tool[i, j] = (
                rot[tb, i, 0] * tool_place[ci, 0, j]
                + rot[tb, i, 1] * tool_place[ci, 1, j]
                + rot[tb, i, 2] * tool_place[ci, 2, j]
            )
        p_tool[i] = pos[tb, i] + (
            rot[tb, i, 0] * tool_place[ci, 0, 3]
            + rot[tb, i, 1] * tool_place[ci, 1, 3]
            + rot[tb, i, 2] * tool_place[ci, 2, 3]
        )


@kernel(nogil=True)
def _evaluate(  # pragma: no cover
    q: np.ndarray,
    ci: int,
    rk0: np.ndarray,
    rk1: np.ndarray,
    rk2: np.ndarray,
    t: np.ndarray,
    raxis: np.ndarray,
    axis: np.ndarray,
    tool_place: np.ndarray,
    parent: np.ndarray,
    order: np.ndarray,
    on_path: np.ndarray,
    prismatic: np.ndarray,
    tool_body: int,
    goal_pos: np.ndarray,
    goal_rot: np.ndarray,
    oriented: bool,
    weight: float,
    rot: np.ndarray,
    pos: np.ndarray,
    e: np.ndarray,
    jac: np.ndarray,
    e_rot: np.ndarray,
    scratch: np.ndarray,
) -> tuple[float, float, float]:
    """The weighted error ``e`` (m,) and Jacobian ``jac`` (m, dof) of configuration ``q``
    of chain row ``ci`` at one goal (``weight``: of its orientation rows, when m = 6; 0 when
    it has none), from the poses of the bodies on the tool's path (``rot``, ``pos``,
    ``scratch`` (3, 3, 4): work space). Returns the squared norm of ``e``, the position
    error [m] and the angle error [rad]."""
    n = parent.shape[0]
    m = e.shape[0]
    _tool(
        q, ci, rk0, rk1, rk2, t, raxis, tool_place, parent, order, on_path, prismatic,
        tool_body, rot, pos, scratch,
    )  # fmt: skip
    r_tool, p_tool = scratch[1, :, :3], scratch[1, :, 3]
    # the Jacobian: joint axes in the base frame, linear rows w x (tool - joint)
    jac[:, :] = 0.0
    for k in range(n):
        if not on_path[k]:
            continue
        col = order[k]
        w0 = rot[k + 1, 0, 0] * axis[ci, k, 0] + rot[k + 1, 0, 1] * axis[ci, k, 1]
        w0 += rot[k + 1, 0, 2] * axis[ci, k, 2]
        w1 = rot[k + 1, 1, 0] * axis[ci, k, 0] + rot[k + 1, 1, 1] * axis[ci, k, 1]
        w1 += rot[k + 1, 1, 2] * axis[ci, k, 2]
        w2 = rot[k + 1, 2, 0] * axis[ci, k, 0] + rot[k + 1, 2, 1] * axis[ci, k, 1]
        w2 += rot[k + 1, 2, 2] * axis[ci, k, 2]
        if prismatic[k]:
            jac[0, col], jac[1, col], jac[2, col] = w0, w1, w2
        else:
            d0 = p_tool[0] - pos[k + 1, 0]
            d1 = p_tool[1] - pos[k + 1, 1]
            d2 = p_tool[2] - pos[k + 1, 2]
            jac[0, col] = w1 * d2 - w2 * d1
            jac[1, col] = w2 * d0 - w0 * d2
            jac[2, col] = w0 * d1 - w1 * d0
            if m == 6:
                jac[3, col], jac[4, col], jac[5, col] = w0 * weight, w1 * weight, w2 * weight
    cost = 0.0
    for i in range(3):
        e[i] = goal_pos[i] - p_tool[i]
        cost += e[i] * e[i]
    err = math.sqrt(cost)
    angle = 0.0
    if m == 6:
        norm = _rotation_error(goal_rot, r_tool, e_rot, scratch[2, :, :3])
        for i in range(3):
            e[3 + i] = e_rot[i] * weight
            cost += e[3 + i] * e[3 + i]
        if oriented:
            angle = norm
    return cost, err, angle


@kernel(nogil=True)
def _project(  # pragma: no cover
    q: np.ndarray,
    wrapped: np.ndarray,
    wrap_lo: np.ndarray,
    clipped: np.ndarray,
    clip_lo: np.ndarray,
    clip_hi: np.ndarray,
) -> None:
    """:class:`.batch_ik.Projector` on one configuration, in place (``np.mod``'s
    rounding: a remainder of the divisor's sign)."""
    for i in range(wrapped.shape[0]):
        j = wrapped[i]
        r = np.fmod(q[j] - wrap_lo[i], TWO_PI)
        if r != 0.0:
            if r < 0.0:
                r += TWO_PI
        else:
            r = 0.0
        q[j] = wrap_lo[i] + r
    for i in range(clipped.shape[0]):
        j = clipped[i]
        q[j] = min(max(q[j], clip_lo[i]), clip_hi[i])


@kernel(nogil=True)
def descend(  # pragma: no cover
    rk0: np.ndarray,
    rk1: np.ndarray,
    rk2: np.ndarray,
    t: np.ndarray,
    raxis: np.ndarray,
    axis: np.ndarray,
    tool_place: np.ndarray,
    chain_of: np.ndarray,
    parent: np.ndarray,
    order: np.ndarray,
    on_path: np.ndarray,
    prismatic: np.ndarray,
    tool_body: int,
    goal_pos: np.ndarray,
    goal_rot: np.ndarray,
    goal_oriented: np.ndarray,
    goal_tol: np.ndarray,
    goal_atol: np.ndarray,
    oriented_any: bool,
    rows: np.ndarray,
    start: np.ndarray,
    per: int,
    wrapped: np.ndarray,
    wrap_lo: np.ndarray,
    clipped: np.ndarray,
    clip_lo: np.ndarray,
    clip_hi: np.ndarray,
    max_iterations: int,
    patience: int,
    progress: float,
    window: int,
    slow: float,
    max_step: float,
    orientation_weight: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Levenberg-Marquardt from ``start`` (B, dof), ``per`` consecutive rows per pair.

    Args:
        rk0, rk1, rk2, t, raxis, axis, tool_place: The chain arrays with a leading chain
            dimension (:attr:`.fastkin.FastChain._ROW_ARRAYS`); row ``r`` of the batch is
            chain ``chain_of[r]``.
        parent, order, on_path, prismatic, tool_body: The topology (traversal order).
        goal_pos, goal_rot, goal_oriented, goal_tol, goal_atol: The goal set's arrays.
        oriented_any: Some goal has an orientation (6 error rows, else 3).
        rows: The goal of each row (B,).
        wrapped, wrap_lo, clipped, clip_lo, clip_hi: The projector's joints and bounds.

    Returns:
        The best configurations (B, dof), their position and angle errors (B,), and the
        steps each row took (B,).
    """
    n_rows, dof = start.shape
    n = parent.shape[0]
    m = 6 if oriented_any else 3
    q_out = start.copy()
    err_out = np.zeros(n_rows)
    ang_out = np.zeros(n_rows)
    steps = np.zeros(n_rows, dtype=np.int64)
    # scratch: one pair's rows, one try
    q = np.empty((per, dof))
    e = np.empty((per, m))
    jac = np.empty((per, m, dof))
    cost = np.empty(per)
    mark = np.empty(per)
    mu = np.empty(per)
    err = np.empty(per)
    ang = np.empty(per)
    stall = np.empty(per, dtype=np.int64)
    active = np.empty(per, dtype=np.bool_)
    q_try = np.empty(dof)
    e_t = np.empty(m)
    jac_t = np.empty((m, dof))
    rot = np.empty((n + 1, 3, 3))
    pos = np.empty((n + 1, 3))
    e_rot = np.empty(3)
    scratch = np.empty((3, 3, 4))
    a = np.empty((m, m))
    low = np.empty((m, m))
    x = np.empty(m)
    step = np.empty(dof)
    for p in range(n_rows // per):
        first = p * per
        for r in range(per):
            row = first + r
            g = rows[row]
            ci = chain_of[row]
            oriented = goal_oriented[g]
            weight = orientation_weight if oriented else 0.0
            for j in range(dof):
                q[r, j] = start[row, j]
            _project(q[r], wrapped, wrap_lo, clipped, clip_lo, clip_hi)
            c, er, an = _evaluate(
                q[r], ci, rk0, rk1, rk2, t, raxis, axis, tool_place, parent, order,
                on_path, prismatic, tool_body, goal_pos[g], goal_rot[g], oriented,
                weight, rot, pos, e[r], jac[r], e_rot, scratch,
            )  # fmt: skip
            cost[r], err[r], ang[r] = c, er, an
            mark[r] = c
            mu[r] = 1.0
            stall[r] = 0
            active[r] = True
        for it in range(max_iterations):
            if it > 0 and it % window == 0:  # too slow over the window: stopped
                for r in range(per):
                    if cost[r] > (1.0 - slow) * mark[r]:
                        stall[r] = patience
                    mark[r] = cost[r]
            done = False
            for r in range(per):
                g = rows[first + r]
                if err[r] <= 0.1 * goal_tol[g] and ang[r] <= 0.1 * goal_atol[g]:
                    done = True
            if done:
                break
            count = 0
            for r in range(per):
                active[r] = active[r] and stall[r] < patience
                count += active[r]
            if count == 0:
                break
            for r in range(per):
                if not active[r]:
                    continue
                row = first + r
                g = rows[row]
                ci = chain_of[row]
                oriented = goal_oriented[g]
                weight = orientation_weight if oriented else 0.0
                # the damped step J^T (J J^T + lambda I)^-1 e, by Cholesky
                lam = mu[r] * cost[r] + 1e-9
                for i in range(m):
                    for k in range(i + 1):
                        s = 0.0
                        for j in range(dof):
                            s += jac[r, i, j] * jac[r, k, j]
                        a[i, k] = s
                    a[i, i] += lam
                for i in range(m):
                    for k in range(i + 1):
                        s = a[i, k]
                        for j in range(k):
                            s -= low[i, j] * low[k, j]
                        if i == k:
                            low[i, i] = math.sqrt(s)
                        else:
                            low[i, k] = s / low[k, k]
                for i in range(m):  # L y = e
                    s = e[r, i]
                    for j in range(i):
                        s -= low[i, j] * x[j]
                    x[i] = s / low[i, i]
                for i in range(m - 1, -1, -1):  # L^T x = y
                    s = x[i]
                    for j in range(i + 1, m):
                        s -= low[j, i] * x[j]
                    x[i] = s / low[i, i]
                norm = 0.0
                for j in range(dof):
                    s = 0.0
                    for i in range(m):
                        s += jac[r, i, j] * x[i]
                    step[j] = s
                    norm = max(norm, abs(s))
                scale = min(1.0, max_step / max(norm, 1e-300))
                for j in range(dof):
                    q_try[j] = q[r, j] + step[j] * scale
                _project(q_try, wrapped, wrap_lo, clipped, clip_lo, clip_hi)
                c, er, an = _evaluate(
                    q_try, ci, rk0, rk1, rk2, t, raxis, axis, tool_place, parent, order,
                    on_path, prismatic, tool_body, goal_pos[g], goal_rot[g], oriented,
                    weight, rot, pos, e_t, jac_t, e_rot, scratch,
                )  # fmt: skip
                steps[row] += 1
                if c < cost[r]:  # kept only when it lowers the error
                    gained = c < cost[r] * (1.0 - progress)
                    q[r, :] = q_try
                    e[r, :] = e_t
                    jac[r, :, :] = jac_t
                    err[r], ang[r], cost[r] = er, an, c
                    mu[r] = max(mu[r] * 0.3, 1e-4)
                    stall[r] = 0 if gained else stall[r] + 1
                else:
                    mu[r] *= 8.0
                    stall[r] += 1
        for r in range(per):
            row = first + r
            q_out[row, :] = q[r]
            err_out[row], ang_out[row] = err[r], ang[r]
    return q_out, err_out, ang_out, steps


@kernel(nogil=True)
def tool_positions(  # pragma: no cover
    rk0: np.ndarray,
    rk1: np.ndarray,
    rk2: np.ndarray,
    t: np.ndarray,
    raxis: np.ndarray,
    axis: np.ndarray,
    tool_place: np.ndarray,
    chain_of: np.ndarray,
    parent: np.ndarray,
    order: np.ndarray,
    on_path: np.ndarray,
    prismatic: np.ndarray,
    tool_body: int,
    q: np.ndarray,
) -> np.ndarray:
    """The tool frame's position (B, 3) [m] of each configuration ``q`` (B, dof), row
    ``r`` on chain ``chain_of[r]`` (the arguments as :func:`descend`'s)."""
    n = parent.shape[0]
    out = np.empty((q.shape[0], 3))
    rot = np.empty((n + 1, 3, 3))
    pos = np.empty((n + 1, 3))
    scratch = np.empty((3, 3, 4))
    for r in range(q.shape[0]):
        _tool(
            q[r], chain_of[r], rk0, rk1, rk2, t, raxis, tool_place, parent, order, on_path,
            prismatic, tool_body, rot, pos, scratch,
        )  # fmt: skip
        out[r, 0], out[r, 1], out[r, 2] = scratch[1, 0, 3], scratch[1, 1, 3], scratch[1, 2, 3]
    return out
