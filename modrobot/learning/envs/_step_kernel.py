""":meth:`ReachBatch.step`'s NumPy as compiled loops (numba, the GIL released).

:func:`control` does what comes before the physics (the action clip, the servo targets'
update, the latency buffer, the controls written into the batch's state), :func:`observe`
what comes after it (the end-effector error, distance, reward, episode ends, the
observation with its joint features and noise, the clip, the float32 cast and the
scatter into the caller's padded rows), one row (environment) after the other: no row
depends on the others or on how many there are.

Same numbers as the NumPy path, to the bit: every product, sum and comparison is the one
the NumPy code makes, in the same order, with no fused multiply-adds (numba contracts
nothing without ``fastmath``):

- elementwise NumPy is one IEEE operation per element here as there; ``np.maximum`` and
  ``np.minimum`` keep their second operand on ties (signed zeros) and propagate NaN;
- a BLAS ``dot`` of a few numbers (the distance, the action penalty) and NumPy's own
  matrix loop (the error gradient ``error @ columns``: a stride-0 row is not handed to
  BLAS) add their products one by one from zero; ``np.mean`` of three squares too. A
  dot of more numbers (16 and more on OpenBLAS's x86 kernels) adds them in blocks:
  :func:`dot_matches` compares the two once per joint count, and where they differ the
  action penalty is NumPy's dot, subtracted after :func:`observe` (the reward's last
  operation there as in :func:`~.reach.reward_of`);
- ``math.log`` is libm's ``log`` in both.

The damped least-squares step ``-columns^T (columns columns^T + damping)^-1 error``:
NumPy hands its products to OpenBLAS (``syrk``, ``gemm``, ``gemv``), whose kernels on a
CPU with fused multiply-adds add each product fused, in an order reproduced here
(:func:`_gram`, :func:`_ik`); LAPACK's inverse of the damped 3x3 matrix stays NumPy's,
one batched call between :func:`observe` and :func:`finish`. Other kernels (another
CPU, another BLAS) may add in other orders: :func:`products_match` compares the two on
random stacks once per joint count, and where they differ the whole step stays in
NumPy, batched, between :func:`observe` and :func:`emit`.

The kernels are compiled on first use and cached on disk (:mod:`modrobot._compiled`);
:func:`warm` loads them with a tiny call.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any, cast

import numpy as np
from llvmlite import ir
from numba.core import cgutils, types
from numba.extending import intrinsic

from ..._compiled import kernel

# ints: the packed integer parameters of a batch (see ReachBatch._compiled_parameters)
SITE, BODY, ROOT, DELTA, SQUARE, FEATURES, FRAMES, NOISE, SEED, TERMINATE, MAX_STEPS = range(11)
PENALTY, EMIT, PRODUCTS = 11, 12, 13
Q, QDOT, CTRL, ERROR, VELOCITY, JACOBIAN, GRADIENT, SERVO, IK, FRAME_ERROR = range(14, 24)
FRAME_VELOCITY = 24
INTS = 25
"""Length of the integer parameters; field offsets are -1 where the layout lacks them."""

# floats: the packed float parameters
THRESHOLD, DISTANCE_WEIGHT, LOG_WEIGHT, LOG_EPS, BONUS, ACTION_PENALTY, DEGENERATE = range(7)
DAMPING = 7
FLOATS = 8

# idx rows, per joint: its position's, velocity's and control's columns in the state
# rows, its dof (a row of cdof) and whether it moves the end effector
QPOS, QVEL, ACT, VADR, MOVED = range(5)
# lim rows: per joint
LOWER, UPPER, STEP_SIZE, HALF_RANGE = range(4)


def _fma_typing(typingctx: Any, a: Any, b: Any, c: Any) -> Any:  # pragma: no cover
    """``a * b + c`` rounded once (LLVM's ``llvm.fma.f64``), as OpenBLAS's kernels on
    CPUs with fused multiply-adds compute their products."""
    sig = types.float64(types.float64, types.float64, types.float64)

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        double = ir.DoubleType()
        fn = cgutils.get_or_insert_function(
            builder.module, ir.FunctionType(double, [double] * 3), "llvm.fma.f64"
        )
        return builder.call(fn, args)

    return sig, codegen


_fma = cast(Callable[[float, float, float], float], intrinsic(_fma_typing))


@kernel(nogil=True)
def _gram(columns: np.ndarray, damping: float, gram: np.ndarray) -> None:  # pragma: no cover
    """``columns @ columns^T + damping * I`` of one row, into ``gram`` (3, 3): OpenBLAS's
    ``syrk`` (the products added in order, each fused)."""
    for a in range(3):
        for b in range(3):
            s = 0.0
            for j in range(columns.shape[1]):
                s = _fma(columns[a, j], columns[b, j], s)
            gram[a, b] = s + (damping if a == b else 0.0)


@kernel(nogil=True)
def _ik(  # pragma: no cover
    columns: np.ndarray,
    inverse: np.ndarray,
    x0: float,
    x1: float,
    x2: float,
    out: np.ndarray,
    start: int,
) -> None:
    """``-(columns^T @ inverse) @ x`` of one row into ``out[start:]``: OpenBLAS's ``gemm``
    (each entry's three products fused in order) and its ``gemv`` of three columns."""
    for j in range(columns.shape[1]):
        d0, d1, d2 = 0.0, 0.0, 0.0
        for k in range(3):
            d0 = _fma(columns[k, j], inverse[k, 0], d0)
            d1 = _fma(columns[k, j], inverse[k, 1], d1)
            d2 = _fma(columns[k, j], inverse[k, 2], d2)
        out[start + j] = 0.0 + _fma(-d2, x2, _fma(-d0, x0, -d1 * x1))


@kernel(nogil=True)
def _maximum(a: float, b: float) -> float:  # pragma: no cover
    """``np.maximum``: NaN propagates, ties keep ``b``."""
    return a if a > b or math.isnan(a) else b


@kernel(nogil=True)
def _minimum(a: float, b: float) -> float:  # pragma: no cover
    """``np.minimum``: NaN propagates, ties keep ``b``."""
    return a if a < b or math.isnan(a) else b


@kernel(nogil=True)
def control(  # pragma: no cover
    actions: np.ndarray,
    rows: np.ndarray,
    ints: np.ndarray,
    idx: np.ndarray,
    lim: np.ndarray,
    ctrl: np.ndarray,
    latency: np.ndarray,
    clipped: np.ndarray,
    state: np.ndarray,
) -> None:
    """Before the physics: ``actions[rows[i], :dof]`` clipped to [-1, 1] into
    ``clipped[i]``, the servo targets ``ctrl[i]`` updated (delta from the targets, or from
    the joints' positions with ``ints[DELTA]`` 2; square or absolute), the latency buffer
    shifted and the applied controls written into the state row ``state[i]``."""
    n, dof = ctrl.shape
    delay = latency.shape[1]
    delta, relative, square = ints[DELTA] != 0, ints[DELTA] == 2, ints[SQUARE] != 0
    for i in range(n):
        r = rows[i]
        for j in range(dof):
            a = _minimum(_maximum(np.float64(actions[r, j]), -1.0), 1.0)
            clipped[i, j] = a
            if delta:
                s = a * abs(a) if square else a
                base = state[i, idx[QPOS, j]] if relative else ctrl[i, j]
                c = base + s * lim[i, STEP_SIZE, j]
                ctrl[i, j] = _minimum(_maximum(c, lim[i, LOWER, j]), lim[i, UPPER, j])
            else:
                ctrl[i, j] = lim[i, LOWER, j] + (a + 1.0) * lim[i, HALF_RANGE, j]
        for j in range(dof):
            if delay:
                applied = latency[i, 0, j]
                for k in range(delay - 1):
                    latency[i, k, j] = latency[i, k + 1, j]
                latency[i, delay - 1, j] = ctrl[i, j]
            else:
                applied = ctrl[i, j]
            state[i, idx[ACT, j]] = applied


@kernel(nogil=True)
def _in_frame(  # pragma: no cover
    frame: np.ndarray, v0: float, v1: float, v2: float, out: np.ndarray, start: int
) -> None:
    """``frames.in_frames`` of one vector for every joint, into ``out[start:]``."""
    for j in range(frame.shape[0]):
        for r in range(3):
            out[start + 3 * j + r] = frame[j, r, 0] * v0 + frame[j, r, 1] * v1 + frame[j, r, 2] * v2


@kernel(nogil=True)
def _frames(  # pragma: no cover
    cdof: np.ndarray, vadr: np.ndarray, columns: np.ndarray, degenerate: float, frame: np.ndarray
) -> None:
    """``frames.frames(joint_axes(cdof[vadr], columns^T), columns^T)`` of one row into
    ``frame`` (dof, 3, 3)."""
    for j in range(vadr.shape[0]):
        cd = cdof[vadr[j]]
        if cd[0] * cd[0] + cd[1] * cd[1] + cd[2] * cd[2] > 0.0:  # revolute
            z0, z1, z2 = cd[0], cd[1], cd[2]
        else:
            z0, z1, z2 = cd[3], cd[4], cd[5]
        c0, c1, c2 = columns[0, j], columns[1, j], columns[2, j]
        cz = c0 * z0 + c1 * z1 + c2 * z2
        a0, a1, a2 = c0 - z0 * cz, c1 - z1 * cz, c2 - z2 * cz
        length = math.sqrt(a0 * a0 + a1 * a1 + a2 * a2)
        if length > degenerate:
            y0, y1, y2 = a0 / length, a1 / length, a2 / length
            x0, x1, x2 = y1 * z2 - y2 * z1, y2 * z0 - y0 * z2, y0 * z1 - y1 * z0
        else:  # the world axis least aligned with z (np.argmin: the first), made across z
            w0, w1, w2 = 1.0, 0.0, 0.0
            m0, m1, m2 = abs(z0), abs(z1), abs(z2)
            if m1 < m0 and m1 <= m2:
                w0, w1 = 0.0, 1.0
            elif m2 < m0 and m2 < m1:
                w0, w2 = 0.0, 1.0
            wz = w0 * z0 + w1 * z1 + w2 * z2
            x0, x1, x2 = w0 - z0 * wz, w1 - z1 * wz, w2 - z2 * wz
            norm = math.sqrt(x0 * x0 + x1 * x1 + x2 * x2)
            x0, x1, x2 = x0 / norm, x1 / norm, x2 / norm
            y0, y1, y2 = z1 * x2 - z2 * x1, z2 * x0 - z0 * x2, z0 * x1 - z1 * x0
        frame[j, 0, 0], frame[j, 0, 1], frame[j, 0, 2] = x0, x1, x2
        frame[j, 1, 0], frame[j, 1, 1], frame[j, 1, 2] = y0, y1, y2
        frame[j, 2, 0], frame[j, 2, 1], frame[j, 2, 2] = z0, z1, z2


@kernel(nogil=True)
def _derived(  # pragma: no cover
    obs: np.ndarray, columns: np.ndarray, frame: np.ndarray, ctrl: np.ndarray, ints: np.ndarray
) -> None:
    """The features computed from the measurements in ``obs`` (one row): the error
    gradient ``error @ columns``, the servo error, and in joint frames the error and the
    velocity."""
    dof = ctrl.shape[0]
    e, g = ints[ERROR], ints[GRADIENT]
    for j in range(dof):
        s = 0.0
        for k in range(3):
            s += obs[e + k] * columns[k, j]
        obs[g + j] = s
        obs[ints[SERVO] + j] = ctrl[j] - obs[ints[Q] + j]
    if ints[FRAMES]:
        v = ints[VELOCITY]
        _in_frame(frame, obs[e], obs[e + 1], obs[e + 2], obs, ints[FRAME_ERROR])
        _in_frame(frame, obs[v], obs[v + 1], obs[v + 2], obs, ints[FRAME_VELOCITY])


@kernel(nogil=True)
def _emit_row(  # pragma: no cover
    obs: np.ndarray,
    bounds: np.ndarray,
    out: np.ndarray,
    row: int,
    source: np.ndarray,
    target: np.ndarray,
    descriptor: np.ndarray,
    start: int,
) -> None:
    """One row of ``obs`` clipped to ``bounds`` (2, size), cast to float32 and scattered
    into ``out[row, target]`` (from ``source``), the descriptor at ``start`` (if >= 0)."""
    for m in range(source.shape[0]):
        k = source[m]
        out[row, target[m]] = np.float32(_minimum(_maximum(obs[k], bounds[0, k]), bounds[1, k]))
    if start >= 0:
        for k in range(descriptor.shape[0]):
            out[row, start + k] = descriptor[k]


@kernel(nogil=True)
def observe(  # pragma: no cover
    site_xpos: np.ndarray,
    cvel: np.ndarray,
    com: np.ndarray,
    k_site_xpos: np.ndarray,
    k_com: np.ndarray,
    k_cdof: np.ndarray,
    state: np.ndarray,
    target: np.ndarray,
    ctrl: np.ndarray,
    clipped: np.ndarray,
    steps: np.ndarray,
    ints: np.ndarray,
    floats: np.ndarray,
    idx: np.ndarray,
    noise: np.ndarray,
    std: np.ndarray,
    obs: np.ndarray,
    error: np.ndarray,
    columns: np.ndarray,
    frame: np.ndarray,
    gram: np.ndarray,
    bounds: np.ndarray,
    rows: np.ndarray,
    out: np.ndarray,
    source: np.ndarray,
    out_target: np.ndarray,
    descriptor: np.ndarray,
    start: int,
    reward: np.ndarray,
    terminated: np.ndarray,
    truncated: np.ndarray,
    distance: np.ndarray,
) -> None:
    """After the physics, every row ``i``: its step count, distance, reward, episode ends
    (into ``reward[rows[i]]`` ...), the observed error ``error[i]``, its float64 measurements
    ``obs[i]`` (with ``noise[i] * std`` added when ``ints[NOISE]``; joint features but the
    damped least-squares step; Jacobian columns into ``columns[i]``, joint frames into
    ``frame[i]``, with ``ints[PRODUCTS]`` the damped Gram matrix into ``gram[i]``) and,
    when ``ints[EMIT]``, the clipped float32 row into ``out[rows[i]]`` (:func:`emit`).
    The observed error, the Jacobian columns and the joint frames come from ``k_site_xpos``,
    ``k_com`` and ``k_cdof`` (the measured arrays again, or those of the arm at its servo
    targets: ``observe_targets``); the distance, the reward and the velocity from the
    measured ones."""
    n, dof = ctrl.shape
    site, body, root = ints[SITE], ints[BODY], ints[ROOT]
    features, frames = ints[FEATURES] != 0, ints[FRAMES] != 0
    threshold = floats[THRESHOLD]
    for i in range(n):
        ee = site_xpos[i, site]
        e0, e1, e2 = ee[0] - target[i, 0], ee[1] - target[i, 1], ee[2] - target[i, 2]
        kee = k_site_xpos[i, site]
        k0, k1, k2 = kee[0] - target[i, 0], kee[1] - target[i, 1], kee[2] - target[i, 2]
        error[i, 0], error[i, 1], error[i, 2] = k0, k1, k2
        s = 0.0  # a BLAS dot of 3
        s += e0 * e0
        s += e1 * e1
        s += e2 * e2
        d = math.sqrt(s)
        # reach.reward_of
        if ints[SEED]:
            rmse = math.sqrt(s / 3.0)
            value = -rmse + (1.0 if rmse < 0.005 else 0.0)
        else:
            value = -floats[DISTANCE_WEIGHT] * d - floats[LOG_WEIGHT] * math.log(
                d + floats[LOG_EPS]
            )
            if d < threshold:
                value += floats[BONUS]
        if ints[PENALTY]:
            p = 0.0
            for j in range(dof):
                p += clipped[i, j] * clipped[i, j]
            value -= floats[ACTION_PENALTY] * p
        steps[i] += 1
        r = rows[i]
        reward[r] = value
        distance[r] = d
        terminated[r] = d < threshold and ints[TERMINATE] != 0
        truncated[r] = steps[i] >= ints[MAX_STEPS]
        # ReachBatch._measure
        o = obs[i]
        for j in range(dof):
            o[ints[Q] + j] = state[i, idx[QPOS, j]]
            o[ints[QDOT] + j] = state[i, idx[QVEL, j]]
            o[ints[CTRL] + j] = ctrl[i, j]
        e = ints[ERROR]
        o[e], o[e + 1], o[e + 2] = k0, k1, k2
        f0, f1, f2 = ee[0] - com[i, root, 0], ee[1] - com[i, root, 1], ee[2] - com[i, root, 2]
        cv = cvel[i, body]
        v = ints[VELOCITY]
        o[v] = cv[3] - (f1 * cv[2] - f2 * cv[1])
        o[v + 1] = cv[4] - (f2 * cv[0] - f0 * cv[2])
        o[v + 2] = cv[5] - (f0 * cv[1] - f1 * cv[0])
        if features:
            kc = k_com[i, root]
            f0, f1, f2 = kee[0] - kc[0], kee[1] - kc[1], kee[2] - kc[2]
            c = columns[i]
            for j in range(dof):
                if idx[MOVED, j]:
                    cd = k_cdof[i, idx[VADR, j]]
                    c[0, j] = cd[3] + (cd[1] * f2 - cd[2] * f1)
                    c[1, j] = cd[4] + (cd[2] * f0 - cd[0] * f2)
                    c[2, j] = cd[5] + (cd[0] * f1 - cd[1] * f0)
                else:
                    c[0, j], c[1, j], c[2, j] = 0.0, 0.0, 0.0
            jac = ints[JACOBIAN]
            if frames:
                _frames(k_cdof[i], idx[VADR], c, floats[DEGENERATE], frame[i])
                for j in range(dof):
                    _in_frame(frame[i, j : j + 1], c[0, j], c[1, j], c[2, j], o, jac + 3 * j)
            else:
                for j in range(dof):
                    for k in range(3):
                        o[jac + 3 * j + k] = c[k, j]
            _derived(o, c, frame[i], ctrl[i], ints)
            if ints[PRODUCTS]:
                _gram(c, floats[DAMPING], gram[i])
        if ints[NOISE]:
            for k in range(o.shape[0]):
                o[k] += noise[i, k] * std[k]
            if features:  # derived from the noisy measurements
                _derived(o, columns[i], frame[i], ctrl[i], ints)
        if ints[EMIT]:
            _emit_row(o, bounds[i], out, r, source, out_target, descriptor[i], start)


@kernel(nogil=True)
def emit(  # pragma: no cover
    obs: np.ndarray,
    bounds: np.ndarray,
    rows: np.ndarray,
    out: np.ndarray,
    source: np.ndarray,
    target: np.ndarray,
    descriptor: np.ndarray,
    start: int,
) -> None:
    """Every row of ``obs`` clipped to ``bounds[i]``, cast to float32, scattered into
    ``out[rows[i], target]`` (from ``source``), the descriptor ``descriptor[i]`` at
    ``start`` (when >= 0)."""
    for i in range(obs.shape[0]):
        _emit_row(obs[i], bounds[i], out, rows[i], source, target, descriptor[i], start)


_WARM: list[float] = []
"""The seconds the first :func:`warm` of this process took (empty before it)."""


def warm() -> float:
    """Load the kernels (compile them when no cache holds them) with a tiny call of the
    types of a real one (float32 and float64 actions), once per process (every compiled
    batch built asks); returns the seconds it took (0 after the first call)."""
    if _WARM:
        return 0.0
    start = time.perf_counter()
    n, dof, size = 1, 1, 9
    ints = np.full(INTS, -1, dtype=np.int64)
    ints[[SITE, BODY, ROOT, DELTA, SQUARE, FEATURES, FRAMES, NOISE, SEED, TERMINATE]] = 0
    ints[[MAX_STEPS, PENALTY, EMIT]] = 1
    ints[[Q, QDOT, CTRL, ERROR, VELOCITY]] = 0, 1, 2, 3, 6
    floats = np.ones(FLOATS)
    idx = np.zeros((5, dof), dtype=np.int64)
    rows = np.zeros(n, dtype=np.int64)
    ctrl, clipped, state = np.zeros((n, dof)), np.zeros((n, dof)), np.zeros((n, 4))
    for actions in (np.zeros((n, dof), dtype=np.float32), np.zeros((n, dof))):
        control(actions, rows, ints, idx, np.zeros((n, 4, dof)), ctrl, np.zeros((n, 0, dof)),
                clipped, state)  # fmt: skip
    xpos, cvel, com, cdof = (np.zeros((n, 1, m)) for m in (3, 6, 3, 6))
    for a in (xpos, cvel, com, cdof):
        a.flags.writeable = False  # as mujoco.batch's outputs
    obs, bounds = np.zeros((n, size)), np.zeros((n, 2, size))
    out, every = np.zeros((n, size), dtype=np.float32), np.arange(size, dtype=np.int64)
    descriptor = np.zeros((n, 0), dtype=np.float32)
    reward, distance = np.zeros(n), np.zeros(n)
    terminated, truncated = np.zeros(n, dtype=bool), np.zeros(n, dtype=bool)
    steps, target, error = np.zeros(n, dtype=np.int64), np.zeros((n, 3)), np.zeros((n, 3))
    observe(xpos, cvel, com, xpos, com, cdof, state, target, ctrl, clipped, steps, ints, floats,
            idx,
            np.zeros((1, 1)), np.zeros(1), obs, error, np.zeros((n, 3, dof)),
            np.zeros((n, dof, 3, 3)), np.zeros((n, 3, 3)), bounds, rows, out, every, every,
            descriptor, -1,
            reward, terminated, truncated, distance)  # fmt: skip
    emit(obs, bounds, rows, out, every, every, descriptor, -1)
    finish(obs, np.zeros((n, 3, dof)), np.eye(3)[None], ints, bounds, rows, out, every, every,
           descriptor, -1)  # fmt: skip
    products_match(dof, 1.0)
    _WARM.append(time.perf_counter() - start)
    return _WARM[0]


@kernel(nogil=True)
def finish(  # pragma: no cover
    obs: np.ndarray,
    columns: np.ndarray,
    inverse: np.ndarray,
    ints: np.ndarray,
    bounds: np.ndarray,
    rows: np.ndarray,
    out: np.ndarray,
    source: np.ndarray,
    target: np.ndarray,
    descriptor: np.ndarray,
    start: int,
) -> None:
    """The damped least-squares step of every row (``inverse[i]``: the inverse of its
    damped Gram matrix) from its error in ``obs[i]``, then :func:`emit`."""
    e, ik = ints[ERROR], ints[IK]
    for i in range(obs.shape[0]):
        o = obs[i]
        _ik(columns[i], inverse[i], o[e], o[e + 1], o[e + 2], o, ik)
        _emit_row(o, bounds[i], out, rows[i], source, target, descriptor[i], start)


@kernel(nogil=True)
def _products(  # pragma: no cover
    columns: np.ndarray, damping: float, error: np.ndarray, gram: np.ndarray, out: np.ndarray
) -> None:
    """:func:`_gram` and :func:`_ik` of every row (``gram`` inverted in place between
    them by the caller: see :func:`products_match`)."""
    for i in range(columns.shape[0]):
        if out.shape[1] == 0:
            _gram(columns[i], damping, gram[i])
        else:
            _ik(columns[i], gram[i], error[i, 0], error[i, 1], error[i, 2], out[i], 0)


_MATCHES: dict[tuple[int, float], bool] = {}
_DOTS: dict[int, bool] = {}


def dot_matches(dof: int) -> bool:
    """Whether the products of ``dof`` numbers added one by one from zero (the action
    penalty in :func:`observe`) give NumPy's (this CPU's BLAS) ``dot`` to the bit: else
    the penalty is NumPy's dot."""
    if dof not in _DOTS:
        rows = np.random.default_rng(0).uniform(-1.0, 1.0, (64, dof))
        same = True
        for row in rows:
            s = 0.0
            for v in row.tolist():
                s += v * v
            same = same and s == float(np.dot(row, row))
        _DOTS[dof] = same
    return _DOTS[dof]


def products_match(dof: int, damping: float) -> bool:
    """Whether :func:`_gram` and :func:`_ik` give NumPy's (this CPU's OpenBLAS) numbers
    to the bit on stacks of ``dof`` Jacobian columns (random, with zero rows and columns
    as a planar arm's): else the damped least-squares step stays in NumPy."""
    key = (dof, damping)
    if key not in _MATCHES:
        rng = np.random.default_rng(0)
        columns = rng.normal(size=(256, 3, dof)) * 10.0 ** rng.uniform(-3, 0, (256, 1, 1))
        columns[::4, 2] = 0.0  # planar
        columns[1::8, :, 0] = 0.0  # a joint that does not move the end effector
        columns[2::8, :2, -1] = 0.0  # a prismatic joint along z
        error = rng.normal(size=(256, 3)) * 10.0 ** rng.uniform(-5, 0, (256, 1))
        t_columns = columns.transpose(0, 2, 1)
        want_gram = columns @ t_columns + np.eye(3) * damping
        dls = t_columns @ np.linalg.inv(want_gram)
        want = (-dls @ error[:, :, None])[..., 0]
        gram = np.zeros((256, 3, 3))
        _products(columns, damping, error, gram, np.zeros((256, 0)))
        same = np.array_equal(gram, want_gram)
        got = np.zeros((256, dof))
        _products(columns, damping, error, np.linalg.inv(gram), got)
        same = (
            same and np.array_equal(got, want) and bool(np.all(np.signbit(got) == np.signbit(want)))
        )
        _MATCHES[key] = bool(same)
    return _MATCHES[key]
