"""The parameters of an update as one flat vector per owner, with their Adam moments.

An update reads its networks' parameters and Adam states once (:class:`FlatParams`),
trains on the flat copies (one gradient-norm clipping and one Adam step per minibatch:
:func:`clip_and_step`, a few kernels whatever the number of tensors and of networks), and
writes them back (:meth:`FlatParams.scatter`): the networks and their
:class:`~modrobot.learning.mlsh.adam.Adam` optimizers end as the per-tensor steps would
leave them, up to float rounding (the norm sums in another order, torch's fused Adam
kernel rounds its last place its own way), and checkpoints keep torch's layout.

Several owners (the workers' masters) stack as rows: each row is clipped by its own norm
and stepped on its own moments and step count, as separate updates would do; several
networks (the sub-policies and the critic) step together the same way.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence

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
            self.step_counts: list[torch.Tensor] = [
                torch.tensor(next((float(st["step"]) for st in sts if st is not None), 0.0))
                for sts in states
            ]
            """Each owner's step count, a float32 scalar (as Adam's state holds it)."""
        owners = self.flat.shape[0]
        # each owner's row of the parameters and moments (views): the step's tensors
        self.rows = list(self.flat.unbind(0))
        self.avg_rows = list(self.exp_avg.unbind(0))
        self.sq_rows = list(self.exp_avg_sq.unbind(0))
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

    @property
    def steps(self) -> list[float]:
        """Each owner's Adam step count."""
        return [float(t) for t in self.step_counts]

    def clip_and_step(self, grad: torch.Tensor, max_norm: float) -> None:
        """Each owner's gradient scaled to norm ``max_norm`` at most (as
        ``clip_grad_norm_``), then one Adam step on each owner's own moments and step
        count (:func:`clip_and_step`)."""
        clip_and_step([self], [grad], max_norm)

    @torch.no_grad()
    def scatter(self) -> None:
        """Write the parameters and Adam states back into the networks and optimizers."""
        for row, (opt, ps) in enumerate(zip(self.optimizers, self.params, strict=True)):
            start = 0
            for p, size in zip(ps, self.sizes, strict=True):
                end = start + size
                p.copy_(self.flat[row, start:end].view_as(p))
                opt.state[p] = {
                    "step": self.step_counts[row].clone(),
                    "exp_avg": self.exp_avg[row, start:end].view_as(p).clone(),
                    "exp_avg_sq": self.exp_avg_sq[row, start:end].view_as(p).clone(),
                }
                start = end


@torch.no_grad()
def clip_and_step(
    flats: Sequence[FlatParams], grads: Sequence[torch.Tensor], max_norm: float
) -> None:
    """Every owner of every :class:`FlatParams` (its gradient in ``grads``, (owners,
    size) each): its gradient scaled to norm ``max_norm`` at most (as
    ``clip_grad_norm_``), then one Adam step on its own moments and step count.

    A few kernels whatever the number of owners: the norms and the scaling as
    ``torch._foreach_*`` over the owners' rows, the steps as one ``torch._fused_adam_``
    (torch's fused Adam, the arithmetic of ``torch.optim.Adam(fused=True)``: that of
    the multi-tensor Adam up to float rounding), per setting of the optimizers. Where
    torch has no fused Adam on the CPU (before 2.4), the multi-tensor Adam's kernels.
    """
    rows = [row for g in grads for row in g.unbind(0)]
    scale = torch._foreach_norm(rows)
    torch._foreach_add_(scale, 1e-6)
    torch._foreach_reciprocal_(scale)
    torch._foreach_mul_(scale, max_norm)
    torch._foreach_clamp_max_(scale, 1.0)
    torch._foreach_mul_(rows, scale)
    # owners of optimizers with the same settings step together
    groups: dict[tuple[float, float, float, float], list[tuple[FlatParams, list[torch.Tensor]]]]
    groups = {}
    start = 0
    for flat, grad in zip(flats, grads, strict=True):
        group = flat.optimizers[0].param_groups[0]
        beta1, beta2 = group["betas"]
        key = (float(group["lr"]), float(beta1), float(beta2), float(group["eps"]))
        groups.setdefault(key, []).append((flat, rows[start : start + grad.shape[0]]))
        start += grad.shape[0]
    for (lr, beta1, beta2, eps), members in groups.items():
        steps = [t for flat, _ in members for t in flat.step_counts]
        torch._foreach_add_(steps, 1.0)
        _adam(
            [r for flat, _ in members for r in flat.rows],
            [r for _, mine in members for r in mine],
            [r for flat, _ in members for r in flat.avg_rows],
            [r for flat, _ in members for r in flat.sq_rows],
            steps, lr, beta1, beta2, eps,
        )  # fmt: skip


def _adam(
    params: list[torch.Tensor],
    grads: list[torch.Tensor],
    avgs: list[torch.Tensor],
    sqs: list[torch.Tensor],
    steps: list[torch.Tensor],
    lr: float,
    beta1: float,
    beta2: float,
    eps: float,
) -> None:
    """One Adam step (the step counts already advanced)."""
    if _fused_on_cpu():
        torch._fused_adam_(
            params, grads, avgs, sqs, [], steps,
            lr=lr, beta1=beta1, beta2=beta2, weight_decay=0.0, eps=eps,
            amsgrad=False, maximize=False,
        )  # fmt: skip
        return
    # the kernels and order of torch.optim.adam._multi_tensor_adam (as Adam.step)
    torch._foreach_lerp_(avgs, grads, 1 - beta1)
    torch._foreach_mul_(sqs, beta2)
    torch._foreach_addcmul_(sqs, grads, grads, 1 - beta2)
    counts = [float(t) for t in steps]
    denom = torch._foreach_sqrt(sqs)
    torch._foreach_div_(denom, [(1 - beta2**t) ** 0.5 for t in counts])
    torch._foreach_add_(denom, eps)
    torch._foreach_addcdiv_(params, avgs, denom, [-(lr / (1 - beta1**t)) for t in counts])


@functools.cache
def _fused_on_cpu() -> bool:
    """Whether this torch has its fused Adam kernel for CPU tensors (torch >= 2.4)."""
    p, zero = torch.zeros(1), torch.zeros(1)
    try:
        torch._fused_adam_(
            [p], [zero], [zero.clone()], [zero.clone()], [], [torch.ones(())],
            lr=0.0, beta1=0.9, beta2=0.999, weight_decay=0.0, eps=1e-8,
            amsgrad=False, maximize=False,
        )  # fmt: skip
    except (AttributeError, NotImplementedError, RuntimeError):
        return False
    return True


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
