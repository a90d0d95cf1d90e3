"""The sub-policy and critic update with torch's autograd, ``clip_grad_norm_`` and the
per-tensor Adam: the oracle of :func:`~modrobot.learning.mlsh.sub_update.update_subpolicies`
(the same signature and arithmetic, up to float rounding)."""

from __future__ import annotations

import numpy as np
import torch
from torch import nn

from modrobot.learning.mlsh.adam import Adam
from modrobot.learning.mlsh.networks import Critic, JointSubPolicies, SubPolicies
from modrobot.learning.mlsh.ppo import clipped_surrogate, normalize
from modrobot.learning.mlsh.sub_update import UpdateSettings


def autograd_update(
    subs: SubPolicies | JointSubPolicies,
    critic: Critic,
    sub_opt: Adam,
    critic_opt: Adam,
    x: torch.Tensor,
    act: torch.Tensor,
    old: torch.Tensor,
    which: torch.Tensor,
    mask: torch.Tensor,
    advantages: torch.Tensor,
    returns: torch.Tensor,
    s: UpdateSettings,
    gen: torch.Generator,
    train_policy: bool,
) -> dict[str, float]:
    """The update as the trainer ran it with autograd."""
    n = x.shape[0]
    pg_losses, v_losses, clips = [], [], []
    for _ in range(s.epochs):
        order = torch.randperm(n, generator=gen)
        for start in range(0, n, s.minibatch_size):
            idx = order[start : start + s.minibatch_size]
            vloss = 0.5 * ((critic(x[idx]) - returns[idx]) ** 2).mean()
            loss = vloss
            if train_policy:
                logp, entropy = subs.log_prob(x[idx], which[idx], act[idx], mask[idx])
                pg, frac = clipped_surrogate(logp, old[idx], normalize(advantages[idx]), s.clip)
                loss = loss + pg - s.ent_coef * entropy.mean()
                pg_losses.append(float(pg.detach()))
                clips.append(float(frac))
                sub_opt.zero_grad()
            critic_opt.zero_grad()
            loss.backward()
            nn.utils.clip_grad_norm_(critic.parameters(), s.max_grad_norm, foreach=True)
            critic_opt.step()
            if train_policy:
                nn.utils.clip_grad_norm_(subs.parameters(), s.max_grad_norm, foreach=True)
                sub_opt.step()
            v_losses.append(float(vloss.detach()))
    return {
        "policy_loss": float(np.mean(pg_losses)) if pg_losses else 0.0,
        "value_loss": float(np.mean(v_losses)),
        "clip_fraction": float(np.mean(clips)) if clips else 0.0,
    }
