"""Networks of the hierarchy: K Gaussian sub-policies evaluated as one batched MLP, the
categorical master, critics, and running normalizers.

Padded action dimensions are masked: they add nothing to log-probabilities or entropies,
so a sub-policy shared by a 3 DoF and a 4 DoF arm is not pushed around by the unused
fourth output.
"""

from __future__ import annotations

import math

import numpy as np
import torch
from torch import nn

LOG_2PI = math.log(2 * math.pi)
SHARING = ("none", "trunk", "residual")
"""What the sub-policies share (see :class:`SubPolicies`)."""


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


class SubPolicies(nn.Module):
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
        if sharing not in SHARING:
            raise ValueError(f"sharing: expected one of {SHARING}, got {sharing!r}")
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

    def mean(self, obs: torch.Tensor, which: torch.Tensor) -> torch.Tensor:
        """Mean action of sub-policy ``which[i]`` at ``obs[i]``, shape (batch, act_dim).

        Each sub-policy runs only on its own samples.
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

    def log_prob(
        self, obs: torch.Tensor, which: torch.Tensor, action: torch.Tensor, mask: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Log-probability of ``action`` and entropy, both over unmasked dimensions only."""
        mu = self.mean(obs, which)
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
        mu = self.mean(obs, which)
        log_std = self.log_std[which]
        noise = torch.randn(mu.shape, generator=generator)
        action = (mu + torch.exp(log_std) * noise) * mask
        logp = ((-0.5 * noise * noise - log_std - 0.5 * LOG_2PI) * mask).sum(-1)
        return action, logp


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


class RunningMeanStd:
    """Running mean and variance (parallel algorithm of Chan et al.), in float64."""

    def __init__(self, shape: tuple[int, ...] = ()) -> None:
        self.mean = np.zeros(shape)
        self.var = np.ones(shape)
        self.count = 1e-4

    def update(self, batch: np.ndarray) -> None:
        """Fold a batch (first axis = samples) into the statistics."""
        batch = np.asarray(batch, dtype=np.float64)
        b_mean, b_var, n = batch.mean(0), batch.var(0), batch.shape[0]
        delta = b_mean - self.mean
        total = self.count + n
        self.mean = self.mean + delta * n / total
        m2 = self.var * self.count + b_var * n + delta**2 * self.count * n / total
        self.var = m2 / total
        self.count = total

    def state(self) -> dict[str, object]:
        """The statistics, for checkpoints."""
        return {"mean": self.mean.copy(), "var": self.var.copy(), "count": self.count}

    def load(self, state: dict[str, object]) -> None:
        """Restore statistics saved by :meth:`state`."""
        self.mean = np.asarray(state["mean"], dtype=np.float64)
        self.var = np.asarray(state["var"], dtype=np.float64)
        self.count = float(state["count"])  # type: ignore[arg-type]


class ObsNormalizer:
    """Observation normalization: ``clip((obs - mean) / std)``, padded entries kept at 0.

    Statistics of each entry are computed only over the samples where it is real (a
    padded joint slot of a 3 DoF arm does not drag the 4 DoF arm's statistics to zero).

    Args:
        size: Observation size.
        clip: Bound of the normalized values.
    """

    def __init__(self, size: int, clip: float = 10.0) -> None:
        self.mean = np.zeros(size)
        self.var = np.ones(size)
        self.count = np.full(size, 1e-4)
        self.clip = clip

    def update(self, obs: np.ndarray, mask: np.ndarray) -> None:
        """Fold the real (unmasked) entries of a batch ``obs`` (samples x size) in."""
        obs = np.asarray(obs, dtype=np.float64)
        w = np.asarray(mask, dtype=np.float64)
        n = w.sum(0)
        safe = np.maximum(n, 1.0)
        b_mean = (obs * w).sum(0) / safe
        b_var = (((obs - b_mean) * w) ** 2).sum(0) / safe
        total = self.count + n
        delta = b_mean - self.mean
        self.mean = self.mean + delta * n / total
        m2 = self.var * self.count + b_var * n + delta**2 * self.count * n / total
        self.var = m2 / total
        self.count = total

    def __call__(self, obs: np.ndarray, mask: np.ndarray) -> np.ndarray:
        """Normalized observations (float32), zero where masked."""
        out = (np.asarray(obs, dtype=np.float64) - self.mean) / np.sqrt(self.var + 1e-8)
        return (np.clip(out, -self.clip, self.clip) * mask).astype(np.float32)

    def state(self) -> dict[str, object]:
        """The statistics as plain lists, for checkpoints."""
        return {"mean": self.mean.tolist(), "var": self.var.tolist(), "count": self.count.tolist()}

    def load(self, state: dict[str, object]) -> None:
        """Restore statistics saved by :meth:`state`."""
        self.mean = np.asarray(state["mean"], dtype=np.float64)
        self.var = np.asarray(state["var"], dtype=np.float64)
        self.count = np.asarray(state["count"], dtype=np.float64)
