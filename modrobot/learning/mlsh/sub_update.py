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

from dataclasses import dataclass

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
from .ppo import normalize


@dataclass(frozen=True)
class UpdateSettings:
    """What :func:`update_subpolicies` runs (``TrainConfig``'s fields of the same name)."""

    epochs: int
    minibatch_size: int
    clip: float
    ent_coef: float
    max_grad_norm: float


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
    onehot = F.one_hot(which, subs.k).to(obs.dtype)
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
