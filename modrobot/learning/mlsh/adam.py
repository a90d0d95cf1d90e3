"""Adam with the arithmetic of ``torch.optim.Adam(foreach=True)``, without its start-up.

Building a ``torch.optim.Optimizer`` imports ``torch._dynamo`` (about 1.5-2 s at every
``modrobot train`` start). This class runs the same ``torch._foreach_*`` kernels in the
same order as torch's multi-tensor Adam (no weight decay, no AMSGrad, not capturable),
so the weights are those of ``torch.optim.Adam`` to the bit, and its ``state_dict`` has
torch's layout: checkpoints written with either load into either.

Training's updates hold the parameters and this optimizer's moments as flat vectors for
the length of an update and step them there with the same formulas in one compiled pass
(:class:`~modrobot.learning.mlsh.flat.FlatParams`; the same numbers to float rounding);
this class keeps the state between updates and in checkpoints.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

import torch
from torch import nn


class Adam:
    """Adam (Kingma and Ba 2015) over one parameter group.

    Args:
        params: The parameters to train.
        lr: Learning rate (``param_groups[0]["lr"]`` may be changed between steps).
        betas: Decay rates of the first and second moment estimates.
        eps: Added to the denominator.
    """

    def __init__(
        self,
        params: Iterable[nn.Parameter],
        lr: float,
        betas: tuple[float, float] = (0.9, 0.999),
        eps: float = 1e-8,
    ) -> None:
        self.params: list[nn.Parameter] = list(params)
        self.param_groups: list[dict[str, Any]] = [
            {
                "lr": lr,
                "betas": betas,
                "eps": eps,
                # torch.optim.Adam's other settings, as its state_dict holds them
                "weight_decay": 0,
                "amsgrad": False,
                "maximize": False,
                "foreach": True,
                "capturable": False,
                "differentiable": False,
                "fused": None,
                "decoupled_weight_decay": False,
                "params": self.params,
            }
        ]
        self.state: dict[torch.Tensor, dict[str, torch.Tensor]] = {}

    def zero_grad(self) -> None:
        """Drop the gradients (as ``set_to_none=True``)."""
        for p in self.params:
            p.grad = None

    @torch.no_grad()
    def step(self) -> None:
        """One Adam step for every parameter with a gradient."""
        group = self.param_groups[0]
        lr, (beta1, beta2), eps = float(group["lr"]), group["betas"], float(group["eps"])
        params: list[torch.Tensor] = []
        grads: list[torch.Tensor] = []
        avgs: list[torch.Tensor] = []
        sqs: list[torch.Tensor] = []
        steps: list[torch.Tensor] = []
        for p in self.params:
            if p.grad is None:
                continue
            st = self.state.get(p)
            if st is None:
                st = self.state[p] = {
                    "step": torch.tensor(0.0),
                    "exp_avg": torch.zeros_like(p, memory_format=torch.preserve_format),
                    "exp_avg_sq": torch.zeros_like(p, memory_format=torch.preserve_format),
                }
            params.append(p)
            grads.append(p.grad)
            avgs.append(st["exp_avg"])
            sqs.append(st["exp_avg_sq"])
            steps.append(st["step"])
        if not params:
            return
        # the kernels and order of torch.optim.adam._multi_tensor_adam
        torch._foreach_add_(steps, torch.tensor(1.0), alpha=1.0)
        torch._foreach_lerp_(avgs, grads, 1 - beta1)
        torch._foreach_mul_(sqs, beta2)
        torch._foreach_addcmul_(sqs, grads, grads, 1 - beta2)
        counts = [s.item() for s in steps]
        step_size = [(lr / (1 - beta1**t)) * -1 for t in counts]
        bias2_sqrt = [(1 - beta2**t) ** 0.5 for t in counts]
        denom = torch._foreach_sqrt(sqs)
        torch._foreach_div_(denom, bias2_sqrt)
        torch._foreach_add_(denom, eps)
        torch._foreach_addcdiv_(params, avgs, denom, step_size)

    def state_dict(self) -> dict[str, Any]:
        """``torch.optim.Adam.state_dict``'s layout: state by parameter index."""
        index = {id(p): i for i, p in enumerate(self.params)}
        group = {k: v for k, v in self.param_groups[0].items() if k != "params"}
        return {
            "state": {index[id(p)]: dict(st) for p, st in self.state.items()},
            "param_groups": [{**group, "params": list(range(len(self.params)))}],
        }

    def load_state_dict(self, state_dict: dict[str, Any]) -> None:
        """Restore a state written by :meth:`state_dict` or by ``torch.optim.Adam``."""
        (saved,) = state_dict["param_groups"]
        if len(saved["params"]) != len(self.params):
            raise ValueError(
                f"optimizer state for {len(saved['params'])} parameters, this one has "
                f"{len(self.params)}"
            )
        by_index = dict(zip(saved["params"], self.params, strict=True))
        for key in ("lr", "betas", "eps"):
            self.param_groups[0][key] = tuple(saved[key]) if key == "betas" else saved[key]
        self.state = {}
        for i, st in state_dict["state"].items():
            p = by_index[int(i)]
            self.state[p] = {
                "step": torch.as_tensor(st["step"], dtype=torch.float32).clone(),
                "exp_avg": st["exp_avg"].to(dtype=p.dtype, device=p.device).clone(),
                "exp_avg_sq": st["exp_avg_sq"].to(dtype=p.dtype, device=p.device).clone(),
            }
