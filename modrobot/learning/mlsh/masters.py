"""PPO for all the workers' masters at once: their weights stacked, gradients by hand.

Each worker keeps its own :class:`~modrobot.learning.mlsh.networks.Master` and Adam
optimizer (saved in checkpoints as before). An update stacks their weights and Adam
moments as the rows of one :class:`~modrobot.learning.mlsh.flat.FlatParams` and runs
every epoch as one forward and backward pass over the stack
(:func:`~modrobot.learning.mlsh.gradients.master_grads`), one clipping (each master by
its own gradient norm) and one Adam step (each on its own moments); then it writes the
results back. Each master ends as its own PPO update with autograd, ``clip_grad_norm_``
and its own Adam would leave it, up to float rounding. Float32 masters run each epoch
compiled instead (:func:`~modrobot.learning.mlsh._part_kernel.master_part`, the masters
in two halves side by side with ``parts`` 2), with the same clipping and Adam step.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import partial
from typing import Any

import numpy as np
import torch
from torch import nn

from .adam import Adam
from .flat import FlatParams
from .gradients import master_grads
from .networks import Master
from .ppo import MAX_LOG_RATIO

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
    parts: int = 1,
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
        parts: With float32 masters and NumPy's ``sgemm`` found, each epoch runs
            compiled (:func:`~modrobot.learning.mlsh._part_kernel.master_part`), the
            masters in this many parts side by side (1 or 2); else on torch.

    Returns:
        The last epoch's loss, averaged over the masters.
    """
    flat = FlatParams([_params(m) for m in masters], optimizers)
    loss = torch.zeros(len(masters))
    compiled = _compiled(masters, obs)
    if compiled is not None:
        return _compiled_epochs(
            compiled, flat, obs, choices, old_logp, advantages, returns, epochs, clip,
            ent_coef, max_grad_norm, parts,
        )  # fmt: skip
    with torch.no_grad():
        for _ in range(epochs):
            loss, grads = master_grads(
                flat.views, obs, choices, old_logp, advantages, returns, clip, ent_coef
            )
            flat.clip_and_step(flat.flatten(grads), max_grad_norm)
    flat.scatter()
    return float(loss.mean())


def _compiled(masters: Sequence[Master], obs: torch.Tensor) -> Any:
    """NumPy's ``sgemm`` where the masters' epochs can run compiled, else ``None``."""
    from ..rollout import _native

    params = [p for m in masters for p in _params(m)]
    if obs.dtype != torch.float32 or any(p.dtype != torch.float32 for p in params):
        return None
    return _native.blas()


def _compiled_epochs(
    blas: Any,
    flat: FlatParams,
    obs: torch.Tensor,
    choices: torch.Tensor,
    old_logp: torch.Tensor,
    advantages: torch.Tensor,
    returns: torch.Tensor,
    epochs: int,
    clip: float,
    ent_coef: float,
    max_grad_norm: float,
    parts: int,
) -> float:
    """:func:`update_masters`' epochs, each in compiled parts (the first half of the
    masters on this thread, the others on the update's worker thread with ``parts`` 2),
    BLAS on one thread meanwhile."""
    from . import _part_kernel as pk
    from .sub_update import side_by_side

    owners, n = choices.shape
    pi = int(sum(flat.sizes[:6]))  # where v's parameters start
    hid, k = flat.shapes[0][0], flat.shapes[4][0]
    x, chosen, old, adv, ret = (
        np.ascontiguousarray(t.numpy()) for t in (obs, choices, old_logp, advantages, returns)
    )
    params = flat.flat.numpy()
    grad = np.empty_like(params)
    losses = np.zeros(owners, dtype=np.float32)
    split = (owners + 1) // 2 if parts >= 2 else owners
    works = [pk.master_work_space(n, hid) for _ in range(2)]
    fn = np.uint64(blas.sgemm)

    def run(first: int, last: int, work: tuple[np.ndarray, ...]) -> None:
        pk.master_part(
            fn, first, last, x, chosen, old, adv, ret, params, pi, hid, k, float(clip),
            float(ent_coef), MAX_LOG_RATIO, grad, losses, work,
        )  # fmt: skip

    with blas.one_thread():
        for _ in range(epochs):
            side_by_side(
                partial(run, 0, split, works[0]),
                partial(run, split, owners, works[1]) if split < owners else None,
            )
            flat.clip_and_step(torch.from_numpy(grad), max_grad_norm)
    flat.scatter()
    return float(losses.mean())
