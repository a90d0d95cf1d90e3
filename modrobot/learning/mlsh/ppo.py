"""The pieces of PPO (Schulman et al. 2017) used at both levels of the hierarchy:
generalized advantage estimation and the clipped surrogate, as plain functions."""

from __future__ import annotations

import numpy as np
import torch


def gae(
    rewards: np.ndarray,
    values: np.ndarray,
    dones: np.ndarray,
    last_values: np.ndarray,
    gamma: float,
    lam: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Generalized advantage estimates and returns.

    Args:
        rewards: Shape (T, N): reward after each step, for N parallel environments.
        values: Shape (T, N): value of the state each step started from.
        dones: Shape (T, N): 1 where the episode ended at that step by termination (no
            bootstrap), 0 otherwise (truncation at the end of the rollout bootstraps from
            ``last_values``).
        last_values: Shape (N,): value of the state after the last step.
        gamma: Discount per step.
        lam: GAE's lambda.

    Returns:
        ``(advantages, returns)``, each of shape (T, N), with ``returns = advantages +
        values``.
    """
    steps = rewards.shape[0]
    adv = np.zeros_like(rewards, dtype=np.float64)
    running = np.zeros(rewards.shape[1])
    next_value = np.asarray(last_values, dtype=np.float64)
    for t in reversed(range(steps)):
        live = 1.0 - dones[t]
        delta = rewards[t] + gamma * next_value * live - values[t]
        running = delta + gamma * lam * live * running
        adv[t] = running
        next_value = values[t]
    return adv, adv + values


MAX_LOG_RATIO = 20.0


def clipped_surrogate(
    logp: torch.Tensor, old_logp: torch.Tensor, advantages: torch.Tensor, clip: float
) -> tuple[torch.Tensor, torch.Tensor]:
    """PPO's clipped policy loss (to minimize) and the fraction of clipped samples.

    The log-ratio is bounded (|.| <= 20) before ``exp``: an action the policy has made all
    but impossible (a master's random choice, say) would otherwise overflow the ratio to
    infinity and the loss to NaN. Within the bound nothing changes; beyond it the sample
    is far outside the clip range either way.
    """
    ratio = torch.exp(torch.clamp(logp - old_logp, -MAX_LOG_RATIO, MAX_LOG_RATIO))
    unclipped = ratio * advantages
    clipped = torch.clamp(ratio, 1.0 - clip, 1.0 + clip) * advantages
    loss = -torch.minimum(unclipped, clipped).mean()
    fraction = ((ratio - 1.0).abs() > clip).float().mean()
    return loss, fraction


def normalize(adv: torch.Tensor) -> torch.Tensor:
    """Advantages scaled to zero mean and unit variance (unchanged when fewer than two)."""
    if adv.numel() < 2:
        return adv
    return (adv - adv.mean()) / (adv.std() + 1e-8)
