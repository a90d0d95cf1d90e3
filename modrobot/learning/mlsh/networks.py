"""Networks of the hierarchy: K Gaussian sub-policies evaluated as one batched MLP, the
categorical master, critics, and running normalizers.

Padded action dimensions are masked: they add nothing to log-probabilities or entropies,
so a sub-policy shared by a 3 DoF and a 4 DoF arm is not pushed around by the unused
fourth output.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np
import torch
from torch import nn

from ...errors import LearningError
from .forward import (
    ERROR_SATURATION,  # noqa: F401 (a name of this module too)
    TORCH,
    joint_inputs,
    joint_mean,
    joint_mean_real,
)
from .normalizer import ObsNormalizer, RunningMeanStd
from .train_config import SHARING

__all__ = ["Critic", "JointSubPolicies", "Master", "ObsNormalizer", "RunningMeanStd", "SubPolicies"]

LOG_2PI = math.log(2 * math.pi)


def _orthogonal(layer: nn.Linear, gain: float) -> nn.Linear:
    nn.init.orthogonal_(layer.weight, gain)
    nn.init.zeros_(layer.bias)
    return layer


def mlp(inputs: int, hidden: int, outputs: int, out_gain: float = 1.0) -> nn.Sequential:
    """A 2-hidden-layer tanh MLP with orthogonal initialization."""
    return nn.Sequential(
        _orthogonal(nn.Linear(inputs, hidden), math.sqrt(2)),
        nn.Tanh(),
        _orthogonal(nn.Linear(hidden, hidden), math.sqrt(2)),
        nn.Tanh(),
        _orthogonal(nn.Linear(hidden, outputs), out_gain),
    )


JOINT_FIELDS = ("qdot", "servo_error", "jacobian", "error_gradient", "ik_step")
"""Each joint's own inputs of :class:`JointSubPolicies` (absolute joint positions are left
out: they do not carry over from one configuration to another)."""
GLOBAL_FIELDS = ("ee_error", "ee_velocity")
"""The inputs every joint sees."""
ERROR_FIELDS = ("ee_error", "error_gradient", "ik_step")
"""Inputs proportional to the end-effector error: far from the target,
:class:`JointSubPolicies` scales them down together, so that only the direction counts."""
NORMALIZER_CLIP = 10.0
EVEN_FIELDS = ("jacobian",)
"""Inputs that describe the arm's geometry; the others are errors and velocities, whose
sign the policy is odd in."""
FRAME_FIELDS = ("frame_error", "frame_velocity")
"""With ``env.joint_frames``: each joint's own end-effector error and velocity in its
frame, read by :class:`JointSubPolicies` instead of the world-frame :data:`GLOBAL_FIELDS`
(``frame_error`` is then the error its saturation measures)."""


JOINT_INPUTS = ("joint_index", "global_index", "sign", "scaled", "error_inputs")
"""The arguments of :class:`JointSubPolicies` that say where its inputs are (its buffers)."""


class _Gaussian(nn.Module):
    """K Gaussian policies with means from :meth:`mean` and standard deviations
    ``exp(log_std[k])``; padded (masked) action dimensions count for nothing."""

    log_std: nn.Parameter

    def mean(
        self, obs: torch.Tensor, which: torch.Tensor, mask: torch.Tensor | None = None
    ) -> torch.Tensor:
        raise NotImplementedError

    def training_mean(
        self, obs: torch.Tensor, which: torch.Tensor, mask: torch.Tensor
    ) -> torch.Tensor:
        """:meth:`mean` where ``mask`` is 1, as the updates compute it (anything where it
        is 0: those dimensions count for nothing)."""
        return self.mean(obs, which, mask)

    def log_prob(
        self, obs: torch.Tensor, which: torch.Tensor, action: torch.Tensor, mask: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Log-probability of ``action`` and entropy, both over unmasked dimensions only."""
        mu = self.training_mean(obs, which, mask)
        log_std = self.log_std[which]
        z = (action - mu) * torch.exp(-log_std)
        per_dim = -0.5 * z * z - log_std - 0.5 * LOG_2PI
        entropy = (log_std + 0.5 * (1.0 + LOG_2PI)) * mask
        return (per_dim * mask).sum(-1), entropy.sum(-1)

    def sample(
        self,
        obs: torch.Tensor,
        which: torch.Tensor,
        mask: torch.Tensor,
        generator: torch.Generator | None = None,
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Sampled actions (padded dimensions zero) and their log-probabilities."""
        mu = self.mean(obs, which, mask)
        log_std = self.log_std[which]
        noise = torch.randn(mu.shape, generator=generator)
        action = (mu + torch.exp(log_std) * noise) * mask
        logp = ((-0.5 * noise * noise - log_std - 0.5 * LOG_2PI) * mask).sum(-1)
        return action, logp


class SubPolicies(_Gaussian):
    """K Gaussian policies ``N(mu_k(s), diag(exp(log_std_k)))``.

    Each sub-policy is a 2-hidden-layer tanh MLP. ``sharing`` chooses what they share:

    - ``"none"``: nothing, each has its own network (the original MLSH);
    - ``"trunk"``: the hidden layers; each has its own output layer;
    - ``"residual"``: the hidden layers and a base output layer; each adds its own
      residual output layer (initialized at zero).

    Every sample trains what is shared, so sharing makes the hierarchy as sample
    efficient as a flat policy; the per-sub-policy parts and standard deviations are
    trained only by the samples that sub-policy produced.

    Args:
        obs_dim: Observation size.
        act_dim: Action size (padded).
        k: Number of sub-policies.
        hidden: Width of the two hidden layers.
        log_std: Initial log standard deviation.
        sharing: ``"none"``, ``"trunk"`` or ``"residual"``.
    """

    def __init__(
        self,
        obs_dim: int,
        act_dim: int,
        k: int,
        hidden: int = 64,
        log_std: float = -0.5,
        sharing: str = "none",
    ) -> None:
        super().__init__()
        if sharing not in SHARING or sharing == "joint":
            raise ValueError(
                f"sharing: expected 'none', 'trunk' or 'residual' (JointSubPolicies: 'joint'), "
                f"got {sharing!r}"
            )
        self.k = k
        self.sharing = sharing
        self.shared_trunk = sharing != "none"
        trunks = 1 if self.shared_trunk else k
        nets = [mlp(obs_dim, hidden, act_dim, out_gain=0.01) for _ in range(k)]

        def stack(layer: int, attr: str, count: int) -> nn.Parameter:
            tensors = [getattr(n[layer], attr) for n in nets[:count]]
            if attr == "weight":
                tensors = [t.T for t in tensors]
            return nn.Parameter(torch.stack(tensors).detach().clone())

        self.w1, self.b1 = stack(0, "weight", trunks), stack(0, "bias", trunks)
        self.w2, self.b2 = stack(2, "weight", trunks), stack(2, "bias", trunks)
        self.w3, self.b3 = stack(4, "weight", k), stack(4, "bias", k)
        if sharing == "residual":
            self.w3_base = nn.Parameter(self.w3.detach()[:1].clone())
            self.b3_base = nn.Parameter(self.b3.detach()[:1].clone())
            with torch.no_grad():
                self.w3.zero_()
                self.b3.zero_()
        self.log_std = nn.Parameter(torch.full((k, act_dim), float(log_std)))

    def heads(self) -> tuple[torch.Tensor, torch.Tensor]:
        """Effective output layers of the K sub-policies: weights (k, h, a), biases (k, a)."""
        if self.sharing == "residual":
            return self.w3 + self.w3_base, self.b3 + self.b3_base
        return self.w3, self.b3

    def _trunk(self, obs: torch.Tensor, t: int) -> torch.Tensor:
        h = torch.tanh(obs @ self.w1[t] + self.b1[t])
        return torch.tanh(h @ self.w2[t] + self.b2[t])

    def mean(
        self, obs: torch.Tensor, which: torch.Tensor, mask: torch.Tensor | None = None
    ) -> torch.Tensor:
        """Mean action of sub-policy ``which[i]`` at ``obs[i]``, shape (batch, act_dim).

        Each sub-policy runs only on its own samples. (``mask``: unused, as in
        :meth:`JointSubPolicies.mean`.)
        """
        out = torch.zeros(obs.shape[0], self.w3.shape[2])
        shared = self._trunk(obs, 0) if self.shared_trunk else None
        w3, b3 = self.heads()
        for k in range(self.k):
            idx = torch.nonzero(which == k).squeeze(-1)
            if idx.numel() == 0:
                continue
            h = shared[idx] if shared is not None else self._trunk(obs[idx], k)
            out = out.index_put((idx,), h @ w3[k] + b3[k])
        return out


class JointSubPolicies(_Gaussian):
    """K Gaussian policies that act joint by joint (``sharing: joint``).

    One network computes every joint's action from that joint's own features
    (:data:`JOINT_FIELDS`: velocity, servo error, Jacobian column, error gradient,
    damped least-squares step) and the end effector's (:data:`GLOBAL_FIELDS`: error,
    velocity), with the joints' first-layer features averaged over the arm's real joints
    as context (a Deep Sets layer). The same weights serve every joint slot, so a policy
    trained on 3 and 4 DoF arms acts on a 5 DoF one with weights it has learned; the
    action is odd in the errors and velocities, so that it vanishes at rest on the target
    whatever the arm. The sub-policies share the network and a base output layer, each
    adding its own residual output layer (initialized at zero) and standard deviation.

    Args:
        obs_dim: Observation size.
        act_dim: Action size (padded): the number of joint slots.
        k: Number of sub-policies.
        joint_index: Observation indices of each slot's own features, (act_dim, F).
        global_index: Observation indices of the features every joint sees, (G,).
        sign: -1 for the F + G inputs the action is odd in, +1 for the others.
        scaled: 1 for the inputs proportional to the end-effector error, 0 for the others.
        error_inputs: Which inputs are the end-effector error (its length sets the
            saturation).
        hidden: Width of the two hidden layers.
        log_std: Initial log standard deviation.
    """

    sharing = "joint"
    shared_trunk = True

    if TYPE_CHECKING:  # buffers
        joint_index: torch.Tensor
        global_index: torch.Tensor
        sign: torch.Tensor
        scaled: torch.Tensor
        error_inputs: torch.Tensor

    def __init__(
        self,
        obs_dim: int,
        act_dim: int,
        k: int,
        joint_index: np.ndarray,
        global_index: np.ndarray,
        sign: np.ndarray,
        scaled: np.ndarray,
        error_inputs: np.ndarray,
        hidden: int = 64,
        log_std: float = -0.5,
    ) -> None:
        super().__init__()
        ji = torch.as_tensor(np.asarray(joint_index), dtype=torch.long)
        gi = torch.as_tensor(np.asarray(global_index), dtype=torch.long)
        self.register_buffer("sign", torch.as_tensor(np.asarray(sign), dtype=torch.float32))
        self.register_buffer("scaled", torch.as_tensor(np.asarray(scaled), dtype=torch.float32))
        self.register_buffer("error_inputs", torch.as_tensor(error_inputs, dtype=torch.long))
        n = ji.shape[1] + gi.shape[0]
        if self.sign.shape != (n,) or self.scaled.shape != (n,):
            raise ValueError("sign, scaled: one entry per input of a joint")
        top = max(int(ji.max()), int(gi.max()) if gi.numel() else 0)
        if ji.shape[0] != act_dim or top >= obs_dim:
            raise ValueError("joint_index: one row per joint slot, indices within obs_dim")
        self.register_buffer("joint_index", ji)
        self.register_buffer("global_index", gi)
        self.k = k
        first = _orthogonal(nn.Linear(n, hidden), math.sqrt(2))
        second = _orthogonal(nn.Linear(2 * hidden, hidden), math.sqrt(2))
        out = _orthogonal(nn.Linear(hidden, 1), 0.01)
        self.w1 = nn.Parameter(first.weight.detach().T.clone()[None])
        self.b1 = nn.Parameter(first.bias.detach().clone()[None])
        self.w2 = nn.Parameter(second.weight.detach().T.clone()[None])
        self.b2 = nn.Parameter(second.bias.detach().clone()[None])
        self.w3_base = nn.Parameter(out.weight.detach().T.clone()[None])
        self.b3_base = nn.Parameter(out.bias.detach().clone()[None])
        self.w3 = nn.Parameter(torch.zeros(k, hidden, 1))
        self.b3 = nn.Parameter(torch.zeros(k, 1))
        self.log_std = nn.Parameter(torch.full((k, 1), float(log_std)))

    def heads(self) -> tuple[torch.Tensor, torch.Tensor]:
        """Effective output layers of the K sub-policies: weights (k, h, 1), biases (k, 1)."""
        return self.w3 + self.w3_base, self.b3 + self.b3_base

    def inputs(self, obs: torch.Tensor) -> torch.Tensor:
        """Every joint slot's inputs, (batch, act_dim, F + G), the error inputs scaled down
        together where the (normalized) error is longer than :data:`ERROR_SATURATION`."""
        return joint_inputs(TORCH, self, obs)

    def mean(
        self, obs: torch.Tensor, which: torch.Tensor, mask: torch.Tensor | None = None
    ) -> torch.Tensor:
        """Mean action of sub-policy ``which[i]`` at ``obs[i]``, shape (batch, act_dim);
        ``mask`` marks the real joints (the context averages over them).

        The action is odd in the errors and velocities (``f(x) - f(x')`` over 2, ``x'``
        with their signs flipped): zero where the arm rests on the target, on any arm.
        (:func:`~modrobot.learning.mlsh.forward.joint_mean`, the one definition that
        rollouts and the export run too.)
        """
        return joint_mean(TORCH, self, obs, which, mask)

    def training_mean(
        self, obs: torch.Tensor, which: torch.Tensor, mask: torch.Tensor
    ) -> torch.Tensor:
        """:meth:`mean` on the real joints only (the padded slots' work skipped; 0 there):
        :func:`~modrobot.learning.mlsh.forward.joint_mean_real`."""
        return joint_mean_real(self, obs, which, mask)


def joint_indices(layout: Any, slots: int) -> dict[str, np.ndarray]:
    """Where :class:`JointSubPolicies` finds its inputs in a padded observation layout.

    Returns:
        ``joint_index``: each slot's own features (slots, F); ``global_index``: the end
        effector's (G,); ``sign``: -1 for the F + G inputs the policy is odd in, +1 for
        the others; for :class:`ObsNormalizer`, ``groups`` (a group per observation entry,
        tying a feature's statistics across joint slots), ``center`` (False for the
        odd inputs: scaled, not shifted, so that their sign survives normalization) and
        ``clip`` (none for the error inputs, which the policy saturates as a vector);
        ``scaled`` marks the inputs proportional to the error and ``error_inputs`` the
        end-effector error among them.
    """
    missing = [n for n in (*JOINT_FIELDS, *GLOBAL_FIELDS) if n not in layout]
    if missing:
        raise LearningError(
            f"sharing: joint: the observation lacks {missing} (needs env.joint_features: true)"
        )
    framed = all(n in layout for n in FRAME_FIELDS)  # env.joint_frames
    joint_fields = (*JOINT_FIELDS, *FRAME_FIELDS) if framed else JOINT_FIELDS
    global_fields = () if framed else GLOBAL_FIELDS
    error_fields = (*ERROR_FIELDS, "frame_error") if framed else ERROR_FIELDS
    rows: list[list[int]] = [[] for _ in range(slots)]
    sign: list[float] = []
    groups = np.arange(layout.size)
    center = np.ones(layout.size, dtype=bool)
    for name in joint_fields:
        f = layout[name]
        per = f.size // slots
        for i in range(slots):
            rows[i] += list(range(f.start + i * per, f.start + (i + 1) * per))
        for j in range(per):  # entry j of every slot: one group, named by the first
            groups[f.start + j : f.start + f.size : per] = f.start + j
        sign += [1.0 if name in EVEN_FIELDS else -1.0] * per
    glob: list[int] = []
    for name in global_fields:
        glob += list(range(layout[name].start, layout[name].slice.stop))
        sign += [1.0 if name in EVEN_FIELDS else -1.0] * layout[name].size
    joint_index = np.array(rows, dtype=np.int64)
    global_index = np.array(glob, dtype=np.int64)
    inputs = np.concatenate((joint_index[0], global_index))
    for index in inputs[np.array(sign) < 0]:
        center[groups == groups[index]] = False
    error_slices = [layout[n].slice for n in error_fields]
    scaled = np.array([any(i in range(f.start, f.stop) for f in error_slices) for i in inputs])
    error = layout["frame_error" if framed else "ee_error"].slice
    clip = np.full(layout.size, NORMALIZER_CLIP)
    for f in error_slices:  # bounded by the policy's saturation instead, direction kept
        clip[f] = np.inf
    return {
        "joint_index": joint_index,
        "global_index": global_index,
        "sign": np.array(sign, dtype=np.float32),
        "scaled": scaled.astype(np.float32),
        "error_inputs": np.flatnonzero((inputs >= error.start) & (inputs < error.stop)),
        "groups": groups,
        "center": center,
        "clip": clip,
    }


class Master(nn.Module):
    """The master: a categorical policy over the K sub-policies, with its own critic."""

    def __init__(self, obs_dim: int, k: int, hidden: int = 32) -> None:
        super().__init__()
        self.pi = mlp(obs_dim, hidden, k, out_gain=0.01)
        self.v = mlp(obs_dim, hidden, 1, out_gain=1.0)

    def logits(self, obs: torch.Tensor) -> torch.Tensor:
        """Unnormalized log-probabilities of each sub-policy."""
        return self.pi(obs)

    def value(self, obs: torch.Tensor) -> torch.Tensor:
        """State value at macro-step granularity."""
        return self.v(obs).squeeze(-1)


class Critic(nn.Module):
    """State value of the low level (shared by the sub-policies)."""

    def __init__(self, obs_dim: int, hidden: int = 64) -> None:
        super().__init__()
        self.v = mlp(obs_dim, hidden, 1, out_gain=1.0)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        """Value of each observation, shape (batch,)."""
        return self.v(obs).squeeze(-1)
