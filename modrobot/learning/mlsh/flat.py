"""The parameters of an update as one flat vector per owner, with their Adam moments.

An update reads its networks' parameters and Adam states once
(:meth:`FlatParams.gather`), trains on the flat copies (one gradient-norm clipping and one
Adam step per minibatch, a few kernels whatever the number of tensors), and writes them
back (:meth:`FlatParams.scatter`): the networks and their
:class:`~modrobot.learning.mlsh.adam.Adam` optimizers end as the per-tensor steps would
leave them, up to float rounding (the norm sums in another order), and checkpoints keep
torch's layout.

Several owners (the workers' masters) stack as rows: each row is clipped by its own norm
and stepped on its own moments, as separate updates would do.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch
from torch import nn

from .adam import Adam


class FlatParams:
    """Parameters and Adam moments of one or more owners, one row each.

    Args:
        params: Each owner's parameters, in the same order and shapes for every owner.
        optimizers: Each owner's optimizer (same settings; their states are read here).
    """

    def __init__(self, params: Sequence[Sequence[nn.Parameter]], optimizers: Sequence[Adam]):
        if len(params) != len(optimizers) or not params:
            raise ValueError("one optimizer per owner, at least one owner")
        self.params = [list(p) for p in params]
        self.optimizers = list(optimizers)
        self.shapes = [tuple(p.shape) for p in self.params[0]]
        self.sizes = [p.numel() for p in self.params[0]]
        with torch.no_grad():
            self.flat = torch.stack([_cat([p.detach() for p in ps]) for ps in self.params])
            states = [
                [opt.state.get(p) for p in ps] for opt, ps in zip(optimizers, params, strict=True)
            ]
            # each owner's moments as its optimizer has them (zeros for a parameter it
            # has not stepped yet) and its own step count: an owner without state does
            # not reset the others'
            self.exp_avg = _stack_state(states, "exp_avg", self.params)
            self.exp_avg_sq = _stack_state(states, "exp_avg_sq", self.params)
            self.steps = [
                next((float(st["step"]) for st in sts if st is not None), 0.0) for sts in states
            ]
        owners = self.flat.shape[0]
        self.views: list[torch.Tensor] = []
        """Each parameter of every owner as a view of :attr:`flat`, (owners, *shape)."""
        start = 0
        for shape, size in zip(self.shapes, self.sizes, strict=True):
            self.views.append(self.flat[:, start : start + size].view(owners, *shape))
            start += size

    def flatten(self, grads: Sequence[torch.Tensor]) -> torch.Tensor:
        """Gradients of :attr:`views`' shapes (owners, *shape) as one (owners, size) tensor."""
        owners = self.flat.shape[0]
        return torch.cat([g.reshape(owners, -1) for g in grads], 1)

    @torch.no_grad()
    def clip_and_step(self, grad: torch.Tensor, max_norm: float) -> None:
        """Each owner's gradient scaled to norm ``max_norm`` at most (as
        ``clip_grad_norm_``), then one Adam step with the formulas of
        :meth:`~modrobot.learning.mlsh.adam.Adam.step` on each owner's own moments: one
        compiled pass (:mod:`~modrobot.learning.mlsh._adam_kernel`)."""
        from . import _adam_kernel

        group = self.optimizers[0].param_groups[0]
        lr, (beta1, beta2), eps = float(group["lr"]), group["betas"], float(group["eps"])
        self.steps = [t + 1.0 for t in self.steps]
        _adam_kernel.clip_and_adam(
            self.flat.numpy(), self.exp_avg.numpy(), self.exp_avg_sq.numpy(),
            np.ascontiguousarray(grad.numpy()), float(max_norm), lr, float(beta1),
            float(beta2), eps, np.array([1 - beta1**t for t in self.steps]),
            np.array([(1 - beta2**t) ** 0.5 for t in self.steps]),
        )  # fmt: skip

    @torch.no_grad()
    def scatter(self) -> None:
        """Write the parameters and Adam states back into the networks and optimizers."""
        for row, (opt, ps) in enumerate(zip(self.optimizers, self.params, strict=True)):
            start = 0
            for p, size in zip(ps, self.sizes, strict=True):
                end = start + size
                p.copy_(self.flat[row, start:end].view_as(p))
                opt.state[p] = {
                    "step": torch.tensor(self.steps[row]),
                    "exp_avg": self.exp_avg[row, start:end].view_as(p).clone(),
                    "exp_avg_sq": self.exp_avg_sq[row, start:end].view_as(p).clone(),
                }
                start = end


def _cat(tensors: Sequence[torch.Tensor]) -> torch.Tensor:
    return torch.cat([t.reshape(-1) for t in tensors])


def _stack_state(
    states: list[list[dict[str, torch.Tensor] | None]],
    key: str,
    params: Sequence[Sequence[nn.Parameter]],
) -> torch.Tensor:
    """Each owner's ``key`` moments flat, one row each (zeros where a parameter has no
    state yet)."""
    return torch.stack(
        [
            _cat(
                [
                    torch.zeros_like(p) if st is None else st[key]
                    for st, p in zip(sts, ps, strict=True)
                ]
            )
            for sts, ps in zip(states, params, strict=True)
        ]
    )
