"""PPO for all the workers' masters at once: their weights stacked, gradients by hand.

Each worker keeps its own :class:`~modrobot.learning.mlsh.networks.Master` and Adam
optimizer (saved in checkpoints as before). An update stacks their weights and Adam
moments as the rows of one :class:`~modrobot.learning.mlsh.flat.FlatParams` and runs
every epoch as one forward and backward pass over the stack
(:func:`~modrobot.learning.mlsh.gradients.master_grads`), one clipping (each master by
its own gradient norm) and one Adam step (each on its own moments); then it writes the
results back. Each master ends as its own PPO update with autograd, ``clip_grad_norm_``
and its own Adam would leave it, up to float rounding.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import nn

from .adam import Adam
from .flat import FlatParams
from .gradients import master_grads
from .networks import Master

_LAYERS = (0, 2, 4)  # the Linear layers of networks.mlp


def _params(master: Master) -> list[nn.Parameter]:
    """A master's parameters in a fixed order: pi's weights and biases, then v's."""
    out: list[nn.Parameter] = []
    for net in (master.pi, master.v):
        for i in _LAYERS:
            layer = net[i]
            out += [layer.weight, layer.bias]  # type: ignore[list-item]
    return out


def update_masters(
    masters: Sequence[Master],
    optimizers: Sequence[Adam],
    obs: torch.Tensor,
    choices: torch.Tensor,
    old_logp: torch.Tensor,
    advantages: torch.Tensor,
    returns: torch.Tensor,
    *,
    epochs: int,
    clip: float,
    ent_coef: float,
    max_grad_norm: float,
) -> float:
    """``epochs`` of PPO for every master on its own samples.

    Args:
        masters: The workers' masters.
        optimizers: Their Adam optimizers (one parameter group each, same settings).
        obs: Normalized observations of each master's decisions, (W, n, obs_dim).
        choices: The sub-policies chosen, (W, n).
        old_logp: Their log-probabilities when chosen, (W, n).
        advantages: Normalized advantages, (W, n).
        returns: Value targets, (W, n).

    Returns:
        The last epoch's loss, averaged over the masters.
    """
    flat = FlatParams([_params(m) for m in masters], optimizers)
    loss = torch.zeros(len(masters))
    with torch.no_grad():
        for _ in range(epochs):
            loss, grads = master_grads(
                flat.views, obs, choices, old_logp, advantages, returns, clip, ent_coef
            )
            flat.clip_and_step(flat.flatten(grads), max_grad_norm)
    flat.scatter()
    return float(loss.mean())
