"""Whole episodes in compiled code: :func:`run_episodes`, the compiled path of
:func:`~modrobot.learning.rollout.numpy_actor.collect`.

With the compiled policy (``compiled_policy``) and the compiled batches, ``collect``
hands the control periods of its episodes to one call of
:func:`~modrobot.learning.rollout._episode_kernel.episodes` per robot: no Python, and
no GIL, from the first period to the last, so two slices of the environments step on
two cores side by side at MuJoCo's speed. The arrays are those of the period-by-period
loop, to the bit (the loop stays for everything this path does not cover:
:func:`supported`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import mujoco
import numpy as np

_SPEC = int(mujoco.mjtState.mjSTATE_INTEGRATION.value)  # ReachBatch's state rows


def supported(envs: Any, actor: Any, masters: Sequence[Any], horizon: int) -> bool:
    """Whether :func:`run_episodes` can run these episodes: the C functions found
    (:func:`~._native.functions`), the compiled policy, masters and batches, and batches
    whose periods need nothing from Python: no observation noise, no observation at the
    servo targets, no action penalty summed by NumPy's ``dot``, the damped least-squares
    step compiled (or none), no episode that ends before the horizon (no success
    termination, every task's ``max_steps`` the horizon, each batch just reset)."""
    from . import _native

    batch = envs.batch
    if batch is None or not batch.compiled or not actor.compiled:
        return False
    if any(m is not None and not m.compiled for m in masters):
        return False
    if _native.functions() is None:
        return False
    from ..envs import _step_kernel as k

    batch._take_resets()  # the groups of the sets' tasks (the next step's own first call)
    if not _steps_in_kernel(batch):
        return False
    for group in batch._groups:
        b = group.batch
        if b._ints[k.TERMINATE] or b._ints[k.MAX_STEPS] != horizon or np.any(b.steps != 0):
            return False
    return True


def _draws(
    gens: Sequence[np.random.Generator],
    masters: Sequence[Any],
    horizon: int,
    macro: int,
    act_dim: int,
    k: int,
    random_subpolicy: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every random number ``collect`` draws, in the order each generator gives them
    there: at every master decision the master's uniform draw, the draw against
    ``random_subpolicy`` and, below it, the random sub-policy; then the period's action
    noise."""
    n, n_macro = len(gens), -(-horizon // macro)
    u = np.zeros((n, n_macro))
    override = np.full((n, n_macro), -1, dtype=np.int64)
    normals = np.empty((n, horizon, act_dim))
    for m in range(n_macro):
        for i, nm in enumerate(masters):
            if nm is None:
                continue
            g = gens[i]
            u[i, m] = g.random(1)[0]
            if g.random() < random_subpolicy:
                override[i, m] = int(g.integers(k))
        t = m * macro
        span = min(macro, horizon - t)
        for i, g in enumerate(gens):
            normals[i, t : t + span] = g.standard_normal((span, act_dim))
    return u, override, normals


def _stacked_masters(
    masters: Sequence[Any],
) -> tuple[np.ndarray, tuple[Any, ...], tuple[Any, ...]]:
    """Which rows have a master, and their policies' and values' layers stacked by row
    (zeros where none)."""
    has = np.array([m is not None for m in masters], dtype=np.bool_)
    first = next((m for m in masters if m is not None), None)
    if first is None:
        n = len(masters)
        dummy = tuple(np.zeros((n, 1, 1)) if i % 2 == 0 else np.zeros((n, 1)) for i in range(6))
        return has, dummy, dummy
    pi_shapes = [a.shape for a in first._pi]
    v_shapes = [a[0].shape for a in first._v]

    def stack(get: Any, shapes: list[tuple[int, ...]]) -> tuple[np.ndarray, ...]:
        return tuple(
            np.ascontiguousarray(
                np.stack([get(m)[j] if m is not None else np.zeros(shapes[j]) for m in masters])
            )
            for j in range(6)
        )

    return (
        has,
        stack(lambda m: m._pi, pi_shapes),
        stack(lambda m: [a[0] for a in m._v], v_shapes),
    )


def _policy(actor: Any) -> tuple[Any, ...]:
    """The kernel's view of the actor: joint-by-joint or not, both weight sets (the one
    not used as placeholders), the shared trunk, ``log_std`` and the critic's layers."""
    joint = actor.joint is not None
    jw = tuple(actor._joint_c) if joint else _policy_placeholders()[0]
    layers = (actor.w1, actor.b1, actor.w2, actor.b2, actor.w3, actor.b3)
    mw = tuple(np.ascontiguousarray(w, dtype=np.float64) for w in layers)
    critic = tuple(np.ascontiguousarray(a[0]) for a in actor._critic)
    shared = bool(actor.w1.shape[0] == 1)
    log_std = np.ascontiguousarray(actor.log_std, dtype=np.float64)
    return joint, jw, mw, shared, log_std, critic


def _policy_placeholders() -> tuple[tuple[np.ndarray, ...], tuple[np.ndarray, ...]]:
    """Arrays of the types of the joint-by-joint and of the MLP weights, for the set a
    policy does not use (one specialization of each kernel serves both)."""
    joint = (
        np.zeros((1, 1), dtype=np.int64), np.zeros(0, dtype=np.int64),
        np.ones(1, dtype=np.float32), np.zeros(1, dtype=np.float32),
        np.zeros(0, dtype=np.int64), np.zeros((1, 1), dtype=np.float32),
        np.zeros(1, dtype=np.float32), np.zeros((2, 1), dtype=np.float32),
        np.zeros(1, dtype=np.float32), np.zeros((1, 1, 1), dtype=np.float32),
        np.zeros((1, 1), dtype=np.float32),
    )  # fmt: skip
    mlp = tuple(np.zeros((1, 1, 1)) if i % 2 == 0 else np.zeros((1, 1)) for i in range(6))
    return joint, mlp


def _sim(batch: Any, fns: Any) -> tuple[Any, ...]:
    """The physics of a batch as the kernel reads it (its work data made once)."""
    cached = getattr(batch, "_episode_sim", None)
    if cached is None:
        data = mujoco.MjData(batch._models[0])
        fields = (data.site_xpos, data.cvel, data.subtree_com, data.cdof)
        copies = tuple(np.zeros((batch.n, *f.shape)) for f in fields)
        cached = batch._episode_sim = (data, fields, copies)
    data, fields, copies = cached
    models = np.array([m._address for m in batch._models], dtype=np.uint64)
    return (
        fns.addresses, models, np.uint64(data._address), _SPEC, int(batch._substeps),
        fields, copies,
    )  # fmt: skip


def _batch(tsb: Any, group: Any, fns: Any) -> tuple[Any, ...]:
    """A group's batch as the kernels read it: its compiled parameters and state, as
    ``ReachBatch.step_into`` passes them, its rows in the sets' arrays and the inverse's
    work space."""
    b = group.batch
    start = -1 if tsb._descriptor is None else int(tsb._descriptor.start or 0)
    itype = fns.lapack_int
    return (
        b._ints, b._floats, b._idx, b._lim, b.ctrl, b._latency, b._clipped, b._rows,
        b.target, b.steps, b._no_noise, b._std_row, b._obs, b._error, b._columns_rows,
        b._frame, b._gram, b._bounds, group.sets, group.source, group.target,
        group.descriptor, start, np.zeros((b.n, 3, 3)), np.zeros(9), np.zeros(9),
        np.zeros(3, dtype=itype), np.zeros(5, dtype=itype),
    )  # fmt: skip


def _steps_in_kernel(tsb: Any) -> bool:
    """Whether every batch of ``tsb`` (its groups as they are) steps with nothing from
    Python and on one MuJoCo thread (the kernel steps a batch's simulations on the
    calling thread; slices give the parallelism): no observation noise, no observation
    at the servo targets, no action penalty summed by NumPy's ``dot``, the damped
    least-squares step compiled (or none)."""
    from ..envs import _step_kernel as k

    for group in tsb._groups:
        b = group.batch
        if (
            b.threads != 1
            or b._noise
            or b._kin is not None
            or b._penalty_dot
            or (b._features and not b._ints[k.PRODUCTS])
        ):
            return False
    return True


def run_episodes(
    envs: Any,
    obs: np.ndarray,
    omask: np.ndarray,
    amask: np.ndarray,
    out: dict[str, np.ndarray],
    gens: Sequence[np.random.Generator],
    actor: Any,
    masters: Sequence[Any],
    normalizer: Any,
    *,
    horizon: int,
    macro: int,
    k: int,
    random_subpolicy: float,
    values: bool,
) -> None:
    """The episodes ``collect`` runs from the reset observations ``obs`` (float32,
    padded), into ``out`` (its arrays, allocated; the bootstrap arrays and the final
    distance added), when :func:`supported`: as its loop would, to the bit, with the
    sets that ended an episode at the horizon reset as its loop resets them."""
    from ..mlsh import _forward_kernel as fk
    from . import _native
    from ._episode_kernel import episodes

    fns = _native.functions()
    assert fns is not None  # supported() found them
    n = envs.n
    mean, std, clip = normalizer.kernel_statistics()
    x = fk.normalize(np.ascontiguousarray(obs), omask, mean, std, clip)
    carry = (
        np.ascontiguousarray(obs, dtype=np.float32), x,
        np.zeros(n, dtype=np.int64), np.zeros((n, envs.act_dim), dtype=np.float32),
    )  # fmt: skip
    draws = _draws(gens, masters, horizon, macro, envs.act_dim, k, random_subpolicy)
    policy = _policy(actor)
    stacked = _stacked_masters(masters)
    out["last_x"] = np.zeros((n, envs.obs_dim), dtype=np.float32)
    out["last_value"] = np.zeros(n)
    out["last_mvalue"] = np.zeros(n)
    out["final_distance"] = np.zeros(n)
    names = (
        "raw", "x", "act", "logp", "value", "reward", "term", "done", "which", "m_x", "m_k",
        "m_logp", "m_val", "last_x", "last_value", "last_mvalue", "final_distance",
    )  # fmt: skip
    arrays = tuple(out[name] for name in names)
    tsb = envs.batch
    for group in tsb._groups:
        info = episodes(
            _sim(group.batch, fns), _batch(tsb, group, fns), policy, stacked, draws,
            (mean, std, clip), (omask, amask), carry, arrays, horizon, macro, values,
        )  # fmt: skip
        if info:
            raise np.linalg.LinAlgError("Singular matrix")  # as np.linalg.inv's
    _ends(tsb)
    # as the loop's last step: the sets whose episode ended start the next one
    for i in np.flatnonzero(out["done"][horizon - 1]).tolist():
        envs.sets[i].reset(options={"task": envs.tasks[i]})


def evaluation_supported(tsb: Any, acting: Any, drivers: Sequence[str | None]) -> bool:
    """Whether :func:`run_evaluation` can run an evaluation's episodes (all in the batch
    ``tsb``): the compiled means and batches, no unseen rule (which reads each macro
    step's observations in NumPy: see :meth:`NumpyPolicy.choose`), the C functions
    found and batches that step with nothing from Python."""
    from ..mlsh.numpy_policy import UNSEEN
    from . import _native

    if tsb is None or not tsb.compiled or not acting.compiled or UNSEEN in drivers:
        return False
    if _native.functions() is None:
        return False
    tsb._take_resets()
    return _steps_in_kernel(tsb)


def run_evaluation(
    tsb: Any,
    obs: np.ndarray,
    omask: np.ndarray,
    amask: np.ndarray,
    acting: Any,
    drivers: Sequence[str | None],
    horizon: int,
    ee: np.ndarray,
    which: np.ndarray,
) -> None:
    """An evaluation's deterministic episodes from the reset observations ``obs`` (every
    environment in ``tsb``, in its order), as ``Evaluator.run``'s loop runs them, to the
    bit: at each macro step the masters choose in NumPy (:meth:`NumpyPolicy.choose`),
    and the periods up to the next run in one compiled call per batch
    (:func:`~._episode_kernel.deterministic`). Fills the end effector's positions ``ee``
    (n, horizon, 3) and the sub-policies run ``which`` (n, horizon)."""
    from . import _native
    from ._episode_kernel import deterministic

    fns = _native.functions()
    assert fns is not None  # evaluation_supported() found them
    norm = acting.normalizer
    mean, std, clip = norm.kernel_statistics()
    args = acting.kernel_arguments()
    joint = acting.joint is not None
    placeholder = _policy_placeholders()
    jw = tuple(args) if joint else placeholder[0]
    mw = placeholder[1] if joint else tuple(np.ascontiguousarray(a, np.float64) for a in args)
    policy = (joint, jw, mw, bool(acting.w1.shape[0] == 1))
    n = len(obs)
    carry = (
        np.ascontiguousarray(obs, dtype=np.float32),
        np.zeros((n, obs.shape[1]), dtype=np.float32),
        np.zeros((n, amask.shape[1]), dtype=np.float32),
    )
    masks = (np.ascontiguousarray(omask, np.float32), np.ascontiguousarray(amask, np.float32))
    sims = [(_sim(g.batch, fns), _batch(tsb, g, fns)) for g in tsb._groups]
    current = np.zeros(n, dtype=np.int64)
    for first in range(0, horizon, acting.macro):
        last = min(first + acting.macro, horizon)
        x = norm(carry[0], omask)
        current = acting.choose(carry[0], x, masks[1], drivers, current, first)
        which[:, first:last] = current[:, None]
        for sim, batch in sims:
            info = deterministic(
                sim, batch, policy, (mean, std, clip), masks, carry, ee, which, first, last
            )
            if info:
                raise np.linalg.LinAlgError("Singular matrix")  # as np.linalg.inv's
    _ends(tsb)


def _ends(tsb: Any) -> None:
    """Each batch's end effectors after the kernels' last period
    (:meth:`ReachBatch.ee_positions` reads them until its next step)."""
    for group in tsb._groups:
        b = group.batch
        b.ee_after = np.array(b._episode_sim[2][0][:, b._site])
