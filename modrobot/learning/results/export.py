"""Export of a trained hierarchy to TorchScript, for deployment without modrobot.

The exported module holds the observation normalization, the sub-policies and one master
per task, and acts deterministically::

    policy = torch.jit.load("policy.ts")
    action, current = policy(obs, obs_mask, action_mask, task, step, current)

``step`` is the control step within the episode (the master chooses when
``step % macro == 0``) and ``current`` the sub-policy in use (feed back what it returns).
Task names, in index order, and the observation layout are stored in the file's extra
file ``modrobot.json``.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import torch
from torch import nn

from ..._files import write_atomic
from ..mlsh.networks import ERROR_SATURATION, JointSubPolicies
from ..mlsh.policy import Hierarchy


class ExportedPolicy(nn.Module):
    """TorchScript-friendly copy of a :class:`Hierarchy` (all weights as buffers)."""

    if TYPE_CHECKING:  # buffers, for type checkers (TorchScript must not see these)
        mean: torch.Tensor
        std: torch.Tensor
        clip: torch.Tensor
        w1: torch.Tensor
        b1: torch.Tensor
        w2: torch.Tensor
        b2: torch.Tensor
        w3: torch.Tensor
        b3: torch.Tensor
        mw1: torch.Tensor
        mb1: torch.Tensor
        mw2: torch.Tensor
        mb2: torch.Tensor
        mw3: torch.Tensor
        mb3: torch.Tensor
        has_master: torch.Tensor
        joint_index: torch.Tensor
        global_index: torch.Tensor
        sign: torch.Tensor
        scaled: torch.Tensor
        error_inputs: torch.Tensor

    def __init__(self, policy: Hierarchy, task_names: list[str]) -> None:
        super().__init__()
        subs = policy.subs
        norm = policy.normalizer
        self.macro = int(policy.macro)
        self.k = int(policy.k)
        self.shared = bool(subs.shared_trunk)
        self.register_buffer("mean", torch.as_tensor(norm.mean, dtype=torch.float32))
        self.register_buffer(
            "std", torch.sqrt(torch.as_tensor(norm.var + 1e-8, dtype=torch.float32))
        )
        self.register_buffer("clip", torch.as_tensor(norm.clip, dtype=torch.float32))
        self.joint = isinstance(subs, JointSubPolicies)
        joint_index = torch.zeros((1, 0), dtype=torch.long)
        global_index = torch.zeros(0, dtype=torch.long)
        sign, scaled = torch.zeros(0), torch.zeros(0)
        error_inputs = torch.zeros(0, dtype=torch.long)
        if isinstance(subs, JointSubPolicies):
            joint_index, global_index = subs.joint_index.clone(), subs.global_index.clone()
            sign, scaled = subs.sign.clone(), subs.scaled.clone()
            error_inputs = subs.error_inputs.clone()
        self.register_buffer("joint_index", joint_index)
        self.register_buffer("global_index", global_index)
        self.register_buffer("sign", sign)
        self.register_buffer("scaled", scaled)
        self.register_buffer("error_inputs", error_inputs)
        self.saturation = float(ERROR_SATURATION)
        for name in ("w1", "b1", "w2", "b2"):
            self.register_buffer(name, getattr(subs, name).detach().clone())
        w3, b3 = subs.heads()
        self.register_buffer("w3", w3.detach().clone())
        self.register_buffer("b3", b3.detach().clone())
        masters = [policy.masters.get(t) for t in task_names]
        template = policy.new_master()
        stacks: dict[str, list[torch.Tensor]] = {
            n: [] for n in ("mw1", "mb1", "mw2", "mb2", "mw3", "mb3")
        }
        for stored in masters:
            m = stored if stored is not None else template
            layers: list[Any] = [m.pi[0], m.pi[2], m.pi[4]]
            for i, layer in enumerate(layers):
                stacks[f"mw{i + 1}"].append(layer.weight.detach().T.clone())
                stacks[f"mb{i + 1}"].append(layer.bias.detach().clone())
        for name, tensors in stacks.items():
            self.register_buffer(name, torch.stack(tensors))
        # a task never trained has no master: it runs sub-policy 0, as in evaluation
        self.register_buffer("has_master", torch.tensor([m is not None for m in masters]))

    def forward(
        self,
        obs: torch.Tensor,
        obs_mask: torch.Tensor,
        action_mask: torch.Tensor,
        task: int,
        step: int,
        current: int,
    ) -> tuple[torch.Tensor, int]:
        """The deterministic action at one control step, and the sub-policy in use."""
        x = torch.minimum(torch.maximum((obs - self.mean) / self.std, -self.clip), self.clip)
        x = x * obs_mask
        if self.k > 1 and step % self.macro == 0 and not bool(self.has_master[task]):
            current = 0
        elif self.k > 1 and step % self.macro == 0:
            h = torch.tanh(x @ self.mw1[task] + self.mb1[task])
            h = torch.tanh(h @ self.mw2[task] + self.mb2[task])
            current = int(torch.argmax(h @ self.mw3[task] + self.mb3[task]))
        if self.joint:
            own = x[self.joint_index]
            shared = x[self.global_index][None, :].expand(own.shape[0], -1)
            inputs = torch.cat((own, shared), -1)
            length = torch.linalg.vector_norm(inputs[0, self.error_inputs])
            factor = self.saturation / torch.clamp(length, min=self.saturation)
            inputs = inputs * (1.0 + self.scaled * (factor - 1.0))
            odd = self._joint_branch(inputs, action_mask, current) - self._joint_branch(
                inputs * self.sign, action_mask, current
            )
            return 0.5 * odd * action_mask, current
        t = 0 if self.shared else current
        h = torch.tanh(x @ self.w1[t] + self.b1[t])
        h = torch.tanh(h @ self.w2[t] + self.b2[t])
        return (h @ self.w3[current] + self.b3[current]) * action_mask, current

    def _joint_branch(self, inputs: torch.Tensor, mask: torch.Tensor, k: int) -> torch.Tensor:
        h = torch.tanh(inputs @ self.w1[0] + self.b1[0])
        context = (h * mask[:, None]).sum(0) / torch.clamp(mask.sum(), min=1.0)
        both = torch.cat((h, context[None, :].expand(h.shape[0], -1)), -1)
        g = torch.tanh(both @ self.w2[0] + self.b2[0])
        return (g @ self.w3[k])[:, 0] + self.b3[k]


def export_policy(
    policy: Hierarchy,
    task_names: list[str],
    path: str | Path,
    metadata: Mapping[str, object] | None = None,
) -> Path:
    """Script ``policy`` and save it (atomically) to ``path``.

    TorchScript is deprecated in torch 2.13 in favour of ``torch.export``, which cannot
    yet express the master's every-N-steps decision; the warning is silenced here.
    """
    import io
    import warnings

    buf = io.BytesIO()
    extra = {
        "modrobot.json": json.dumps(
            {
                "tasks": task_names,
                "macro": policy.macro,
                "subpolicies": policy.k,
                **(metadata or {}),
            }
        )
    }
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", category=DeprecationWarning, message=".*torch.jit")
        module = torch.jit.script(ExportedPolicy(policy, task_names))
        torch.jit.save(module, buf, _extra_files=extra)
    write_atomic(Path(path), buf.getvalue())
    return Path(path)


def export_run(run_dir: str | Path, out: str | Path, checkpoint: str = "best") -> Path:
    """Export the policy of a training run."""
    from .report import load_run, taskset_of

    cfg, policy, _ = load_run(run_dir, checkpoint)
    taskset = taskset_of(cfg)
    meta = {"observation": list(taskset.layout.labels), "algorithm": cfg.algorithm}
    return export_policy(policy, taskset.task_names, out, meta)
