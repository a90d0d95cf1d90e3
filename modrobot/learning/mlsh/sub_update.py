"""PPO for the sub-policies and the low-level critic on one iteration's steps.

Each epoch shuffles the samples (``torch.randperm`` on the update's generator) and walks
them in minibatches; each minibatch steps the critic on its value loss and, with
``train_policy``, the sub-policies on the clipped surrogate (minus the entropy bonus),
each network's gradient clipped to ``max_grad_norm`` first. The gradients are written out
by hand (:mod:`~modrobot.learning.mlsh.gradients`) and the steps are taken on flat copies
of the parameters (:class:`~modrobot.learning.mlsh.flat.FlatParams`), written back at
the end: the numbers of autograd, ``clip_grad_norm_`` and
:class:`~modrobot.learning.mlsh.adam.Adam` per minibatch, up to float rounding, at a
fraction of their cost. Everything a minibatch reads is laid out once per epoch.
"""

from __future__ import annotations

from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor, wait
from dataclasses import dataclass
from functools import partial
from typing import Any, TypeVar

import numpy as np
import torch
from torch.nn import functional as F

from .adam import Adam
from .flat import FlatParams
from .gradients import (
    joint_features,
    joint_grads,
    pack_minibatches,
    subpolicy_grads,
    value_grads,
)
from .networks import Critic, JointSubPolicies, SubPolicies
from .ppo import MAX_LOG_RATIO, normalize

T = TypeVar("T")


@dataclass(frozen=True)
class UpdateSettings:
    """What :func:`update_subpolicies` runs (``TrainConfig``'s fields of the same name)."""

    epochs: int
    minibatch_size: int
    clip: float
    ent_coef: float
    max_grad_norm: float
    parts: int = 1
    """Each minibatch in this many compiled parts side by side (1 or 2; ``threads``)."""


@torch.no_grad()
def update_subpolicies(
    subs: SubPolicies | JointSubPolicies,
    critic: Critic,
    sub_opt: Adam,
    critic_opt: Adam,
    obs: torch.Tensor,
    actions: torch.Tensor,
    old_logp: torch.Tensor,
    which: torch.Tensor,
    mask: torch.Tensor,
    advantages: torch.Tensor,
    returns: torch.Tensor,
    settings: UpdateSettings,
    generator: torch.Generator,
    train_policy: bool,
) -> dict[str, float]:
    """``settings.epochs`` of PPO on the samples; the networks and optimizers are updated
    in place.

    Args:
        subs, critic: The networks; ``sub_opt``, ``critic_opt`` their optimizers.
        obs: Normalized observations, (n, obs_dim) float32.
        actions: Actions taken, (n, act_dim); ``mask`` 1 for the real joints, same shape.
        old_logp: Their log-probabilities when taken, (n,).
        which: Sub-policy that acted, (n,) int64.
        advantages, returns: GAE advantages (normalized per minibatch here) and value
            targets, (n,).
        generator: Draws each epoch's order.
        train_policy: Train the sub-policies too (else the critic only).

    Returns:
        Mean ``policy_loss`` and ``clip_fraction`` (0 without ``train_policy``) and
        ``value_loss`` over the minibatches.
    """
    s = settings
    if isinstance(subs, SubPolicies) and next(critic.parameters()).shape[0] != subs.w1.shape[2]:
        raise ValueError("the critic's hidden layers must be as wide as the sub-policies'")
    names = [name for name, _ in subs.named_parameters()]
    crit = FlatParams([list(critic.parameters())], [critic_opt])
    pol = FlatParams([list(subs.parameters())], [sub_opt]) if train_policy else None
    feats = None
    if isinstance(subs, JointSubPolicies) and train_policy:
        feats = joint_features(
            obs, subs.joint_index, subs.global_index, subs.sign, subs.scaled, subs.error_inputs
        )
        # the slots no arm of the batch has add nothing anywhere: left out
        used = torch.nonzero(mask.any(0)).squeeze(1)
        if used.numel() < mask.shape[1]:
            feats, actions, mask = feats[:, :, used], actions[:, used], mask[:, used]
        feats, mask = feats.contiguous(), mask.contiguous()
    n = obs.shape[0]
    if pol is not None:
        compiled = _compiled_parts(subs, critic, obs)
        if compiled is not None:
            means = _part_epochs(
                compiled, pol, crit, names, feats, obs, actions, old_logp, which, mask,
                advantages, returns, s, generator,
            )  # fmt: skip
            crit.scatter()
            pol.scatter()
            return means
    onehot = F.one_hot(which, subs.k).to(obs.dtype)
    crit_p = [v[0] for v in crit.views]
    pol_p = dict(zip(names, (v[0] for v in pol.views), strict=True)) if pol is not None else {}
    pg_losses: list[torch.Tensor] = []
    v_losses: list[torch.Tensor] = []
    clips: list[torch.Tensor] = []
    e_feats = None  # the packed rows of the epoch's minibatches: one buffer for all epochs
    for _ in range(s.epochs):
        order = torch.randperm(n, generator=generator)
        e_x, e_ret = obs[order], returns[order]
        if pol is not None:
            e_act, e_old, e_adv = actions[order], old_logp[order], advantages[order]
            e_which, e_hot, e_mask = which[order], onehot[order], mask[order]
            e_norm = _normalized(e_adv, s.minibatch_size)
            if feats is not None:
                e_feats, offsets = pack_minibatches(feats, order, mask, s.minibatch_size, e_feats)
        for start in range(0, n, s.minibatch_size):
            mb = slice(start, start + s.minibatch_size)
            if pol is None or e_feats is not None:
                vloss, vgrads = value_grads(crit_p, e_x[mb], e_ret[mb])
            if pol is None:
                crit.clip_and_step(_rows(vgrads), s.max_grad_norm)
                v_losses.append(vloss)
                continue
            adv = e_norm[start // s.minibatch_size] if e_norm is not None else normalize(e_adv[mb])
            if e_feats is not None:
                i = start // s.minibatch_size
                z = e_feats[offsets[i] : offsets[i + 1]]
                out = joint_grads(
                    pol_p, z, e_which[mb], e_act[mb], e_mask[mb],
                    e_old[mb], adv, s.clip, s.ent_coef,
                )  # fmt: skip
            else:
                vloss, vgrads, out = subpolicy_grads(
                    pol_p, crit_p, subs.sharing, e_x[mb], e_ret[mb], e_which[mb], e_hot[mb],
                    e_act[mb], e_mask[mb], e_old[mb], adv, s.clip, s.ent_coef,
                )  # fmt: skip
            v_losses.append(vloss)
            crit.clip_and_step(_rows(vgrads), s.max_grad_norm)
            pg_losses.append(out.loss)
            clips.append(out.fraction)
            pol.clip_and_step(_rows([out.grads[name] for name in names]), s.max_grad_norm)
    crit.scatter()
    if pol is not None:
        pol.scatter()
    return {
        "policy_loss": _mean(pg_losses),
        "value_loss": _mean(v_losses),
        "clip_fraction": _mean(clips),
    }


def _normalized(adv: torch.Tensor, size: int) -> torch.Tensor | None:
    """Each minibatch's advantages normalized as :func:`~modrobot.learning.mlsh.ppo.normalize`
    does, all at once, (minibatches, size); ``None`` unless ``size`` divides the samples."""
    n = adv.shape[0]
    if n % size or size < 2:
        return None
    rows = adv.view(n // size, size)
    return (rows - rows.mean(1, keepdim=True)) / (rows.std(1, keepdim=True) + 1e-8)


def _rows(grads: list[torch.Tensor]) -> torch.Tensor:
    """One owner's gradients as :class:`FlatParams` takes them, (1, size)."""
    return torch.cat([g.reshape(1, -1) for g in grads], 1)


def _mean(values: list[torch.Tensor]) -> float:
    return float(torch.stack(values).double().mean()) if values else 0.0


_POOL: list[ThreadPoolExecutor] = []


def worker() -> ThreadPoolExecutor:
    """The thread that takes an update's second part (one per process): each minibatch's
    second half, the second half of the masters."""
    if not _POOL:
        _POOL.append(ThreadPoolExecutor(1, thread_name_prefix="modrobot-update"))
    return _POOL[0]


def side_by_side(first: Callable[[], T], second: Callable[[], T] | None) -> tuple[T, T | None]:
    """``first()`` on this thread and ``second()`` beside it on :func:`worker`'s thread
    (the compiled parts release the GIL); both results. ``second`` is done before this
    returns, also when ``first`` raises."""
    future = worker().submit(second) if second is not None else None
    try:
        done = first()
    finally:
        if future is not None:
            wait([future])
    return done, future.result() if future is not None else None


def _compiled_parts(subs: SubPolicies | JointSubPolicies, critic: Critic, obs: torch.Tensor) -> Any:
    """NumPy's ``sgemm`` (:func:`~modrobot.learning.rollout._native.blas`) where the
    minibatches can run as compiled parts (:mod:`~modrobot.learning.mlsh._part_kernel`):
    float32 sub-policies, joint by joint or of one shared trunk (``sharing: trunk``,
    ``residual``, flat PPO), and a critic of two hidden layers as wide; else ``None``
    (the update runs on torch: ``sharing: none``, float64)."""
    from ..rollout import _native

    c_params = list(critic.parameters())
    if (
        not (isinstance(subs, JointSubPolicies) or subs.shared_trunk)
        or obs.dtype != torch.float32
        or any(p.dtype != torch.float32 for p in (*subs.parameters(), *c_params))
        or len(c_params) != 6
        or {int(subs.w1.shape[-1]), int(c_params[0].shape[0]), int(c_params[2].shape[0])}
        != {int(subs.w1.shape[-1])}
    ):
        return None
    return _native.blas()


def _part_epochs(
    blas: Any,
    pol: FlatParams,
    crit: FlatParams,
    names: list[str],
    feats: torch.Tensor | None,
    obs: torch.Tensor,
    actions: torch.Tensor,
    old_logp: torch.Tensor,
    which: torch.Tensor,
    mask: torch.Tensor,
    advantages: torch.Tensor,
    returns: torch.Tensor,
    s: UpdateSettings,
    generator: torch.Generator,
) -> dict[str, float]:
    """:func:`update_subpolicies`' epochs with each minibatch in compiled parts
    (:func:`~modrobot.learning.mlsh._part_kernel.part` with the joint features ``feats``,
    else :func:`~modrobot.learning.mlsh._part_kernel.part_mlp`): its first half on this
    thread and its second on a worker thread with ``parts`` 2, else the whole on this
    one; their gradients summed, then clipped and stepped as on torch. NumPy's BLAS runs
    on one thread meanwhile (each part on its own core; the count is the process's, so
    NumPy's products elsewhere, as in a collection beside the update, run on one thread
    too until it is restored)."""
    from . import _part_kernel as jk

    n = obs.shape[0]
    hid = pol.views[names.index("w1")].shape[-1]
    k = pol.views[names.index("log_std")].shape[1]
    at = np.cumsum([0, *pol.sizes])
    starts = [at[names.index(name)] if name in names else -1 for name in jk.POLICY]
    p_at = np.array([*starts, at[names.index("log_std") + 1]], dtype=np.int64)
    obs_np, returns_np, which_np, actions_np, mask_np, old_np = (
        np.ascontiguousarray(t.numpy()) for t in (obs, returns, which, actions, mask, old_logp)
    )
    feats_np = None if feats is None else np.ascontiguousarray(feats.numpy())
    size = s.minibatch_size
    two = s.parts >= 2 and size >= 2
    half = (size + 1) // 2 if two else size
    a_dim = mask_np.shape[1]
    parts = [
        jk.mlp_work_space(half, obs.shape[1], hid, a_dim)
        if feats_np is None
        else jk.work_space(2 * half * a_dim, half, feats_np.shape[-1], obs.shape[1], hid)
        for _ in range(2)
    ]
    grads = [(np.empty(pol.flat.shape[1], np.float32), np.empty(crit.flat.shape[1], np.float32))
             for _ in range(2)]  # fmt: skip
    policy, critic = pol.flat.numpy()[0], crit.flat.numpy()[0]
    fn = np.uint64(blas.sgemm)
    pg_losses: list[float] = []
    v_losses: list[float] = []
    clips: list[float] = []

    def run(i: int, order: np.ndarray, adv: np.ndarray, lo: int, hi: int, total: int) -> Any:
        rest = (
            returns_np, which_np, actions_np, mask_np, old_np, adv, policy, p_at, k, critic,
            hid, float(s.clip), float(s.ent_coef), MAX_LOG_RATIO, grads[i][0], grads[i][1],
            parts[i],
        )  # fmt: skip
        if feats_np is None:
            return jk.part_mlp(fn, lo, hi, total, order, obs_np, *rest)
        return jk.part(fn, lo, hi, total, order, feats_np, obs_np, *rest)

    with blas.one_thread():
        for _ in range(s.epochs):
            order_t = torch.randperm(n, generator=generator)
            order = order_t.numpy()
            e_adv = advantages[order_t]
            e_norm = _normalized(e_adv, size)
            if e_norm is None:
                e_norm = torch.cat([normalize(e_adv[i : i + size]) for i in range(0, n, size)])
            adv = np.ascontiguousarray(e_norm.reshape(-1).numpy())
            for start in range(0, n, size):
                end = min(n, start + size)
                total = end - start
                mid = start + (total + 1) // 2 if two and total >= 2 else end
                (loss, vloss, clipped), other = side_by_side(
                    partial(run, 0, order, adv, start, mid, total),
                    partial(run, 1, order, adv, mid, end, total) if mid < end else None,
                )
                if other is not None:
                    loss, vloss, clipped = loss + other[0], vloss + other[1], clipped + other[2]
                    np.add(grads[0][0], grads[1][0], out=grads[0][0])
                    np.add(grads[0][1], grads[1][1], out=grads[0][1])
                crit.clip_and_step(torch.from_numpy(grads[0][1]).view(1, -1), s.max_grad_norm)
                pol.clip_and_step(torch.from_numpy(grads[0][0]).view(1, -1), s.max_grad_norm)
                pg_losses.append(loss)
                v_losses.append(vloss)
                clips.append(clipped / total)
    return {
        "policy_loss": float(np.mean(pg_losses)) if pg_losses else 0.0,
        "value_loss": float(np.mean(v_losses)) if v_losses else 0.0,
        "clip_fraction": float(np.mean(clips)) if clips else 0.0,
    }
