"""The joint-by-joint sub-policies' forward pass, written once for torch and NumPy.

:func:`joint_mean` is the one definition. It runs on weights of either kind through an
array namespace (:data:`TORCH` or :data:`NUMPY`, the few operations whose spelling
differs):

- :class:`~modrobot.learning.mlsh.networks.JointSubPolicies` calls it on its parameters
  with :data:`TORCH` (training: autograd flows through it);
- :class:`~modrobot.learning.rollout.numpy_actor.NumpyActor` calls it on a NumPy snapshot
  of those parameters with :data:`NUMPY` (rollouts: several times faster than torch for a
  few observations);
- :mod:`~modrobot.learning.results.export` traces the torch module's ``mean`` into the
  TorchScript file.

Each namespace keeps the kernel its side had before this module existed (NumPy's
``einsum``, torch's batched ``matmul``), so both give the numbers they gave then.

The module imports torch only when :data:`TORCH` is first used: evaluating a run in
NumPy (``modrobot evaluate``) never loads it.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

if TYPE_CHECKING:
    import torch

ERROR_SATURATION = 3.0
"""Length of the normalized end-effector error beyond which :func:`joint_mean` scales the
error inputs down (3 root-mean-squares of the errors seen in training)."""


class JointWeights(Protocol):
    """What :func:`joint_mean` reads: where a joint slot's inputs are, and the weights
    (all torch tensors or all NumPy arrays)."""

    joint_index: Any
    """Observation indices of each slot's own features, (act_dim, F)."""
    global_index: Any
    """Observation indices of the features every joint sees, (G,)."""
    sign: Any
    """-1 for the F + G inputs the action is odd in, +1 for the others."""
    scaled: Any
    """1 for the inputs proportional to the end-effector error, 0 for the others."""
    error_inputs: Any
    """Which inputs are the end-effector error."""
    w1: Any
    b1: Any
    w2: Any
    b2: Any

    def heads(self) -> tuple[Any, Any]:
        """Output layers of the K sub-policies: weights (k, h, 1), biases (k, 1)."""
        ...


class _Torch:
    """The operations of :func:`joint_mean` in torch (made on first use of :data:`TORCH`)."""

    def __init__(self) -> None:
        import torch

        self.torch = torch
        self.tanh = torch.tanh

    def cat(self, a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
        return self.torch.cat((a, b), -1)

    @staticmethod
    def expand(x: torch.Tensor, shape: tuple[int, ...]) -> torch.Tensor:
        return x.expand(shape)

    def norm(self, x: torch.Tensor) -> torch.Tensor:
        return self.torch.linalg.vector_norm(x, dim=-1)

    def at_least(self, x: torch.Tensor, low: float) -> torch.Tensor:
        return self.torch.clamp(x, min=low)

    @staticmethod
    def total(x: torch.Tensor, axis: int, keepdims: bool = False) -> torch.Tensor:
        return x.sum(axis, keepdim=keepdims)

    def mask(self, mask: torch.Tensor | None, shape: tuple[int, ...]) -> torch.Tensor:
        return self.torch.ones(shape) if mask is None else mask

    @staticmethod
    def dot_last(g: torch.Tensor, w: torch.Tensor) -> torch.Tensor:
        """``g`` (b, a, h) times each sample's column ``w`` (b, h, 1): (b, a)."""
        return (g @ w)[..., 0]

    @staticmethod
    def odd(f: Callable[..., Any], x: Any, flipped: Any, *rows: Any) -> Any:
        """``f(x, *rows) - f(flipped, *rows)``, two calls (torch folds a batch into one
        product, whose rows may round otherwise for another batch size)."""
        return f(x, *rows) - f(flipped, *rows)


class _Numpy:
    """The operations of :func:`joint_mean` in NumPy."""

    tanh = staticmethod(np.tanh)

    @staticmethod
    def cat(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        return np.concatenate((a, b), -1)

    @staticmethod
    def expand(x: np.ndarray, shape: tuple[int, ...]) -> np.ndarray:
        return np.broadcast_to(x, shape)

    @staticmethod
    def norm(x: np.ndarray) -> np.ndarray:
        return np.linalg.norm(x, axis=-1)

    @staticmethod
    def at_least(x: np.ndarray, low: float) -> np.ndarray:
        return np.maximum(x, low)

    @staticmethod
    def total(x: np.ndarray, axis: int, keepdims: bool = False) -> np.ndarray:
        return x.sum(axis, keepdims=keepdims)

    @staticmethod
    def mask(mask: np.ndarray | None, shape: tuple[int, ...]) -> np.ndarray:
        return np.ones(shape, dtype=np.float32) if mask is None else mask.astype(np.float32)

    @staticmethod
    def dot_last(g: np.ndarray, w: np.ndarray) -> np.ndarray:
        """``g`` (b, a, h) times each sample's column ``w`` (b, h, 1): (b, a)."""
        out: np.ndarray = np.einsum("bah,bh->ba", g, w[..., 0])
        return out

    @staticmethod
    def odd(f: Callable[..., Any], x: Any, flipped: Any, *rows: Any) -> Any:
        """``f(x, *rows) - f(flipped, *rows)`` in one call on both stacked (NumPy's
        products and sums run sample by sample: the numbers of two calls, with half the
        Python)."""
        b = x.shape[0]
        out = f(np.concatenate((x, flipped)), *(np.concatenate((r, r)) for r in rows))
        return out[:b] - out[b:]


NUMPY = _Numpy()
""":func:`joint_mean` on NumPy arrays."""


@functools.cache
def _torch_ops() -> _Torch:
    return _Torch()


def __getattr__(name: str) -> Any:
    """:data:`TORCH` (:func:`joint_mean` on torch tensors), made on first use."""
    if name == "TORCH":
        return _torch_ops()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def joint_inputs(xp: Any, p: JointWeights, obs: Any) -> Any:
    """Every joint slot's inputs, (batch, act_dim, F + G), the error inputs scaled down
    together where the (normalized) error is longer than :data:`ERROR_SATURATION`."""
    own = obs[:, p.joint_index]  # (b, a, f)
    shared = obs[:, p.global_index]  # (b, g)
    x = xp.cat(own, xp.expand(shared[:, None, :], (*own.shape[:2], shared.shape[1])))
    length = xp.norm(x[:, 0, p.error_inputs])
    factor = ERROR_SATURATION / xp.at_least(length, ERROR_SATURATION)  # (b,)
    return x * (1.0 + p.scaled * (factor[:, None, None] - 1.0))


def joint_mean(xp: Any, p: JointWeights, obs: Any, which: Any, mask: Any | None = None) -> Any:
    """Mean action of sub-policy ``which[i]`` at ``obs[i]``, shape (batch, act_dim);
    ``mask`` marks the real joints (the context averages over them; ``None``: all).

    One network computes each joint's action from that joint's inputs and, as context, its
    first-layer features averaged over the real joints. The action is odd in the errors
    and velocities (``f(x) - f(x')`` over 2, ``x'`` with their signs flipped): zero where
    the arm rests on the target, on any arm.

    Args:
        xp: :data:`TORCH` or :data:`NUMPY`, as ``p`` holds tensors or arrays.
        p: The weights.
        obs: Normalized observations, (batch, obs_dim).
        which: Sub-policy of each observation, (batch,).
        mask: 1 for the real joints, (batch, act_dim).
    """
    x = joint_inputs(xp, p, obs)
    m = xp.mask(mask, x.shape[:2])

    def branch(z: Any, m: Any, which: Any) -> Any:
        h = xp.tanh(z @ p.w1[0] + p.b1[0])  # (b, a, h)
        context = xp.total(h * m[..., None], 1) / xp.at_least(xp.total(m, 1, True), 1.0)
        both = xp.cat(h, xp.expand(context[:, None, :], h.shape))
        g = xp.tanh(both @ p.w2[0] + p.b2[0])
        w3, b3 = p.heads()
        return xp.dot_last(g, w3[which]) + b3[which]

    return 0.5 * xp.odd(branch, x, x * p.sign, m, which)


def joint_mean_real(
    p: JointWeights, obs: torch.Tensor, which: torch.Tensor, mask: torch.Tensor
) -> torch.Tensor:
    """:func:`joint_mean` in torch, computed on the real joints only (training).

    The same function as :func:`joint_mean` wherever ``mask`` is 1 (a padded slot adds
    nothing to the context there, and its action is masked out of every log-probability);
    padded slots get 0. Skipping them saves the work of every padded slot (a 6-slot task
    set trained on 3 and 4 DoF arms computes 7 slots of 12), and both branches (``x`` and
    ``x`` with the odd inputs' signs flipped) run as one batch; the K output layers are
    one product, from which each sample takes its sub-policy's column.
    """
    import torch

    x = joint_inputs(_torch_ops(), p, obs)  # (b, a, n)
    b, a = x.shape[:2]
    real = mask > 0
    sample = torch.arange(b).unsqueeze(1).expand(b, a)[real]  # (r,): the sample of each row
    rows = x[real]  # (r, n)
    r = rows.shape[0]
    both = torch.cat((rows, rows * p.sign), 0)  # (2r, n): the two branches
    h = torch.tanh(both @ p.w1[0] + p.b1[0])  # (2r, h)
    count = torch.clamp(mask.sum(1), min=1.0)  # (b,)
    key = torch.cat((sample, sample + b))  # the sample and branch of each row
    context = torch.zeros(2 * b, h.shape[1]).index_add_(0, key, h)
    context = context / torch.cat((count, count)).unsqueeze(1)
    g = torch.tanh(torch.cat((h, context[key]), 1) @ p.w2[0] + p.b2[0])  # (2r, h)
    w3, b3 = p.heads()  # (k, h, 1), (k, 1)
    pick = torch.cat((which[sample], which[sample])).unsqueeze(1)  # (2r, 1)
    out = (g @ w3[..., 0].T + b3[:, 0]).gather(1, pick)[:, 0]  # (2r,)
    mean = torch.zeros(b, a, dtype=out.dtype)
    mean[real] = 0.5 * (out[:r] - out[r:])
    return mean
