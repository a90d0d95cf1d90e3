"""Export of a trained hierarchy to TorchScript, for deployment without modrobot.

The exported module holds the observation normalization, the sub-policies and one master
per task, and acts deterministically::

    policy = torch.jit.load("policy.ts")
    action, current = policy(obs, obs_mask, action_mask, task, step, current)

``step`` is the control step within the episode (the master chooses when
``step % macro == 0``) and ``current`` the sub-policy in use (feed back what it returns).
Task names, in index order, the observation layout and ``env``, the settings that say
what the observation means and what an action does (``action_mode``, ``max_delta``,
``observe_targets``, the control period, ...), are stored in the file's extra file
``modrobot.json``, with ``unseen``: how a task without a trained master acts
(``"first"``: sub-policy 0 throughout, evaluation's default rule; the other rules,
``ik`` and ``screened``, are not exported) and ``without_master``, those tasks.
"""

from __future__ import annotations

import copy
import json
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import torch
from torch import nn

from ..._files import write_atomic
from ..mlsh.networks import JointSubPolicies
from ..mlsh.policy import Hierarchy


def _traced_joint_mean(subs: JointSubPolicies, obs_dim: int) -> torch.jit.ScriptModule:
    """``subs.mean`` traced for one observation: the joint-by-joint forward pass of
    training (:func:`~modrobot.learning.mlsh.forward.joint_mean`), not a copy of it.

    Tracing is exact here: the pass has no data-dependent branch, and the export acts on
    one observation at a time (the shapes traced).
    """
    frozen = copy.deepcopy(subs).requires_grad_(False)
    slots = subs.joint_index.shape[0]
    example = (torch.zeros(1, obs_dim), torch.zeros(1, dtype=torch.long), torch.ones(1, slots))
    return torch.jit.trace_module(frozen, {"mean": example})


class ExportedPolicy(nn.Module):
    """TorchScript-friendly copy of a :class:`Hierarchy` (the weights as buffers; the
    joint-by-joint sub-policies as their own ``mean``, traced)."""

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

    def __init__(self, policy: Hierarchy, task_names: list[str]) -> None:
        super().__init__()
        subs = policy.subs
        norm = policy.normalizer
        self.macro = int(policy.macro)
        self.k = int(policy.k)
        self.shared = bool(subs.shared_trunk)
        self.register_buffer("mean", torch.as_tensor(norm.mean, dtype=torch.float32))
        self.register_buffer(
            "std",
            torch.sqrt(torch.as_tensor(norm.var + 1e-8, dtype=torch.float32))
            if norm.std_floor <= 0  # as before the floor: the same float32 rounding
            else torch.as_tensor(norm.std(), dtype=torch.float32),
        )
        self.register_buffer("clip", torch.as_tensor(norm.clip, dtype=torch.float32))
        if isinstance(subs, JointSubPolicies):  # forward() tests for this attribute
            self.joint_mean = _traced_joint_mean(subs, int(policy.obs_dim))
        else:
            for name in ("w1", "b1", "w2", "b2"):
                self.register_buffer(name, getattr(subs, name).detach().clone())
            w3, b3 = subs.heads()
            self.register_buffer("w3", w3.detach().clone())
            self.register_buffer("b3", b3.detach().clone())
        masters = [policy.master_of(t) for t in task_names]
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
        # a task without a master runs sub-policy 0: the unseen rule first, evaluation's
        # default (NumpyPolicy.unseen); the rules ik and screened are not exported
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
        if hasattr(self, "joint_mean"):  # decided when scripting: one branch is compiled
            which = torch.full((1,), current, dtype=torch.long)
            mean = self.joint_mean.mean(x[None], which, action_mask[None])[0]
            return mean * action_mask, current
        t = 0 if self.shared else current
        h = torch.tanh(x @ self.w1[t] + self.b1[t])
        h = torch.tanh(h @ self.w2[t] + self.b2[t])
        return (h @ self.w3[current] + self.b3[current]) * action_mask, current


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
                "unseen": "first",
                "without_master": [
                    t for t in task_names if policy.k > 1 and policy.master_of(t) is None
                ],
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
    from .transfer import run_observation

    cfg, policy, _ = load_run(run_dir, checkpoint)
    taskset = taskset_of(cfg)
    first = taskset.tasks[0]
    meta = {
        "observation": list(taskset.layout.labels),
        "algorithm": cfg.algorithm,
        # what the observation means and what an action does, as the run trained
        "env": {
            **run_observation(cfg, policy.act_dim).env,
            "control_period_s": first.config.substeps * float(first.model.opt.timestep),
        },
    }
    return export_policy(policy, taskset.task_names, out, meta)
