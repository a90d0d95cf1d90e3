"""The PPO losses of every network and their gradients, written out by hand.

The networks are small (two hidden layers of 64 or 32, tanh), so torch's autograd costs
more than the arithmetic: recording a graph, then a backward pass of many tiny kernels.
Here each loss and its gradient are a few matrix products per minibatch, with no graph
(``torch.no_grad``), on the parameters as :class:`~modrobot.learning.mlsh.flat.FlatParams`
holds them. The losses are those of the autograd versions, term by term:

- the critic's and the masters' value loss ``0.5 * mean((v - target) ** 2)``;
- the Gaussian sub-policies' clipped surrogate
  (:func:`~modrobot.learning.mlsh.ppo.clipped_surrogate`) with
  :meth:`~modrobot.learning.mlsh.networks.SubPolicies.log_prob` and its entropy bonus,
  for every sharing (``none``, ``trunk``, ``residual``) and for
  :class:`~modrobot.learning.mlsh.networks.JointSubPolicies` (per-joint network, the
  masked mean over the real joints as context, the odd pair of branches);
- the categorical masters' clipped surrogate, entropy bonus and value loss.

Where torch's backward rules pick a side (``minimum`` on a tie, ``clamp`` at its bounds)
the gradient is theirs. tests/learning/test_gradients.py checks every gradient against
autograd on the same parameters and minibatch.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

from .forward import ERROR_SATURATION
from .ppo import MAX_LOG_RATIO


def _tanh_layer(x: torch.Tensor, w: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """``tanh(x @ w + b)``; ``x`` (n, in) and ``w`` (in, out), or both batched."""
    if x.dim() == 2 and w.dim() == 2:
        return _tanh_(torch.addmm(b, x, w))
    return _tanh_(torch.baddbmm(b.unsqueeze(-2), x, w))


def _tanh_(x: torch.Tensor) -> torch.Tensor:
    """``tanh`` in place: on a contiguous float32 tensor the compiled kernel of
    :mod:`~modrobot.learning.mlsh._update_kernel` (a rational function within 3e-7 of
    ``tanh``, one pass: about 1.8 times as fast as ``2 sigmoid(2 z) - 1`` in torch and
    8-11 times as fast as ``torch.tanh`` on this project's CPU), in float64 torch's (the
    gradient tests' exact type)."""
    if x.dtype == torch.float32 and x.is_contiguous() and not x.requires_grad:
        _update_kernel().tanh32_(x.numpy().reshape(-1))
        return x
    return x.tanh_()


def _t(x: torch.Tensor) -> torch.Tensor:
    return x.transpose(-1, -2)


def _array(x: torch.Tensor) -> np.ndarray:
    """A tensor's values as a C-ordered array (its own memory when it is contiguous)."""
    return np.ascontiguousarray(x.numpy())


def _update_kernel() -> Any:
    """The compiled update kernels' module (importing numba: the first update loads
    it)."""
    from . import _update_kernel as module

    return module


# ---------------------------------------------------------------------- value MLPs
def value_grads(
    p: Sequence[torch.Tensor], x: torch.Tensor, target: torch.Tensor
) -> tuple[torch.Tensor, list[torch.Tensor]]:
    """Value loss ``0.5 * mean((v(x) - target) ** 2)`` of :func:`networks.mlp`'s
    ``(w1, b1, w2, b2, w3, b3)`` (``nn.Linear`` layout, optional leading owner axis as on
    ``x`` (owners, n, in) and ``target`` (owners, n)) and its gradients: the products
    torch's, the output layer and the ``tanh`` back passes compiled
    (:func:`~modrobot.learning.mlsh._update_kernel.value_head`)."""
    one = x.dim() == 2
    if one:  # one network: an owner axis of 1
        p = [q.unsqueeze(0) for q in p]
        x, target = x.unsqueeze(0), target.unsqueeze(0)
    w1, b1, w2, b2, w3, b3 = p
    h1 = _tanh_layer(x, _t(w1), b1)
    h2 = _tanh_layer(h1, _t(w2), b2)
    kern = _update_kernel()
    dz2 = torch.empty_like(h2)
    loss, dw3, db3, db2 = kern.value_head(
        h2.numpy(), _array(w3), _array(b3), _array(target), dz2.numpy()
    )
    grads = _hidden_back(x, h1, w2, dz2, db2, torch.from_numpy(dw3), torch.from_numpy(db3))
    if one:
        return torch.from_numpy(loss)[0], [q[0] for q in grads]
    return torch.from_numpy(loss), grads


def _hidden_back(
    x: torch.Tensor,
    h1: torch.Tensor,
    w2: torch.Tensor,
    dz2: torch.Tensor,
    db2: np.ndarray,
    dw3: torch.Tensor,
    db3: torch.Tensor,
) -> list[torch.Tensor]:
    """The gradients of stacked 2-hidden-layer ``tanh`` MLPs (``nn.Linear`` layout,
    owners first) from d loss / d their second layers' pre-activations ``dz2`` (owners,
    n, h) and their biases' ``db2``, and their output layers' ``dw3``, ``db3``."""
    dz1 = torch.bmm(dz2, w2)
    db1 = _update_kernel().tanh_back(dz1.numpy(), h1.numpy())
    return [
        torch.bmm(_t(dz1), x),
        torch.from_numpy(db1),
        torch.bmm(_t(dz2), h1),
        torch.from_numpy(db2),
        dw3,
        db3,
    ]


# ---------------------------------------------------------------------- Gaussian policies
@dataclass(frozen=True)
class PolicyLoss:
    """A sub-policy minibatch's surrogate loss, clipped fraction and gradients (the
    entropy bonus included)."""

    loss: torch.Tensor
    fraction: torch.Tensor
    grads: dict[str, torch.Tensor]


def _gaussian(
    mu: torch.Tensor,
    log_std: torch.Tensor,
    which: torch.Tensor,
    action: torch.Tensor,
    mask: torch.Tensor,
    old_logp: torch.Tensor,
    advantages: torch.Tensor,
    clip: float,
    ent_coef: float,
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
    """The surrogate of ``N(mu, exp(log_std[which]))`` over the unmasked dimensions
    (log-probability as :meth:`networks._Gaussian.log_prob`), its clipped fraction,
    d loss / d mu and d loss / d log_std (k, a), the entropy bonus included: one
    compiled call (:func:`~modrobot.learning.mlsh._update_kernel.gaussian_surrogate`;
    as torch operations about 30 calls on tensors of a few thousand numbers)."""
    loss, fraction, dmu, dlog_std = _update_kernel().gaussian_surrogate(
        *(_array(t) for t in (mu, log_std, which, action, mask, old_logp, advantages)),
        clip, ent_coef, MAX_LOG_RATIO,
    )  # fmt: skip
    return (
        torch.tensor(loss, dtype=mu.dtype),
        torch.tensor(fraction, dtype=torch.float32),  # as torch's mean of a mask
        torch.from_numpy(dmu),
        torch.from_numpy(dlog_std),
    )


def subpolicy_grads(
    p: dict[str, torch.Tensor],
    critic: Sequence[torch.Tensor],
    sharing: str,
    x: torch.Tensor,
    returns: torch.Tensor,
    which: torch.Tensor,
    onehot: torch.Tensor,
    action: torch.Tensor,
    mask: torch.Tensor,
    old_logp: torch.Tensor,
    advantages: torch.Tensor,
    clip: float,
    ent_coef: float,
) -> tuple[torch.Tensor, list[torch.Tensor], PolicyLoss]:
    """:class:`~modrobot.learning.mlsh.networks.SubPolicies`' PPO loss and gradients, and
    the critic's value loss and gradients: the critic's hidden layers run as one more
    trunk beside the sub-policies' (one batched product per layer).

    Args:
        p: The sub-policies' parameters by name (``w1`` (T, obs, h) ... ``log_std`` (k, a)).
        critic: The critic's ``(w1, b1, w2, b2, w3, b3)`` (``nn.Linear`` layout, hidden
            layers as wide as the sub-policies').
        sharing: ``"none"`` (T = k trunks), ``"trunk"`` or ``"residual"`` (T = 1).
        x: Normalized observations, (n, obs); ``returns`` the critic's targets, (n,).
        which: Sub-policy of each sample, (n,); ``onehot`` the same, (n, k) float.
        action, mask: Actions and action masks, (n, a).
        old_logp, advantages: Log-probabilities when acting, normalized advantages, (n,).

    Returns:
        The critic's loss and gradients (:func:`value_grads`), the sub-policies'.
    """
    cw1, cb1, cw2, cb2, cw3, cb3 = critic
    w3, b3 = p["w3"], p["b3"]
    k, h, a = w3.shape
    n = x.shape[0]
    trunks = p["w1"].shape[0]  # the critic's is the last
    w1 = torch.cat((p["w1"], _t(cw1).unsqueeze(0)))
    b1 = torch.cat((p["b1"], cb1.unsqueeze(0)))
    w2 = torch.cat((p["w2"], _t(cw2).unsqueeze(0)))
    b2 = torch.cat((p["b2"], cb2.unsqueeze(0)))
    h1 = _tanh_layer(x.expand(trunks + 1, *x.shape), w1, b1)
    h2 = _tanh_layer(h1, w2, b2)  # (T + 1, n, h)
    hc = h2[trunks]
    err = torch.addmm(cb3, hc, _t(cw3))[:, 0] - returns
    vloss = 0.5 * (err * err).mean()
    dv = (err / n).unsqueeze(1)  # (n, 1)
    if sharing == "none":  # each sub-policy on its own trunk, kept where it acted
        out = torch.baddbmm(b3.unsqueeze(1), h2[:trunks], w3)  # (k, n, a)
        mu = out.gather(0, which.view(1, n, 1).expand(1, n, a))[0]
    else:
        heads_w = w3 + p["w3_base"] if sharing == "residual" else w3
        heads_b = b3 + p["b3_base"] if sharing == "residual" else b3
        flat_w = heads_w.permute(1, 0, 2).reshape(h, k * a)
        out = torch.addmm(heads_b.reshape(k * a), h2[0], flat_w).view(n, k, a)
        mu = out[:, 0] if k == 1 else out.gather(1, which.view(n, 1, 1).expand(n, 1, a))[:, 0]
    loss, fraction, dmu, dlog_std = _gaussian(
        mu, p["log_std"], which, action, mask, old_logp, advantages, clip, ent_coef
    )
    grads: dict[str, torch.Tensor] = {"log_std": dlog_std}
    dh2 = torch.empty_like(h2)
    torch.mul(dv, cw3, out=dh2[trunks])  # an outer product
    if sharing == "none":
        dout = _t(onehot).unsqueeze(2) * dmu  # (k, n, a)
        grads["w3"] = torch.bmm(_t(h2[:trunks]), dout)
        grads["b3"] = dout.sum(1)
        torch.bmm(dout, _t(w3), out=dh2[:trunks])
    else:
        dout = dmu if k == 1 else (onehot.unsqueeze(2) * dmu.unsqueeze(1)).view(n, k * a)
        dw = torch.mm(_t(h2[0]), dout).view(h, k, a).permute(1, 0, 2)
        db = dout.sum(0).view(k, a)
        grads["w3"], grads["b3"] = dw, db
        if sharing == "residual":
            grads["w3_base"] = dw.sum(0, keepdim=True)
            grads["b3_base"] = db.sum(0, keepdim=True)
        torch.mm(dout, _t(flat_w), out=dh2[0])
    kern = _update_kernel()
    db2 = torch.from_numpy(kern.tanh_back(dh2.numpy(), h2.numpy()))  # dh2 becomes dz2
    dz2 = dh2
    dz1 = torch.bmm(dz2, _t(w2))
    db1 = torch.from_numpy(kern.tanh_back(dz1.numpy(), h1.numpy()))
    dw1 = torch.matmul(_t(x), dz1)  # (T + 1, obs, h)
    dw2 = torch.bmm(_t(h1), dz2)
    grads["w1"], grads["b1"] = dw1[:trunks], db1[:trunks]
    grads["w2"], grads["b2"] = dw2[:trunks], db2[:trunks]
    critic_grads = [
        _t(dw1[trunks]),
        db1[trunks],
        _t(dw2[trunks]),
        db2[trunks],
        torch.mm(_t(dv), hc),
        dv.sum(0),
    ]
    return vloss, critic_grads, PolicyLoss(loss, fraction, grads)


# ---------------------------------------------------------------------- joint by joint
def joint_features(
    x: torch.Tensor,
    joint_index: torch.Tensor,
    global_index: torch.Tensor,
    sign: torch.Tensor,
    scaled: torch.Tensor,
    error_inputs: torch.Tensor,
) -> torch.Tensor:
    """The two branches' inputs of every joint slot, (2, n, a, F + G): as
    :func:`~modrobot.learning.mlsh.forward.joint_inputs`, then with the odd inputs' signs
    flipped. They hold no parameter: computed once per update."""
    own = x[:, joint_index]
    shared = x[:, global_index]
    z = torch.cat((own, shared.unsqueeze(1).expand(*own.shape[:2], shared.shape[1])), -1)
    length = torch.linalg.vector_norm(z[:, 0, error_inputs], dim=-1)
    factor = ERROR_SATURATION / torch.clamp(length, min=ERROR_SATURATION)
    z = z * (1.0 + scaled * (factor[:, None, None] - 1.0))
    return torch.stack((z, z * sign))


def joint_rows(z: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """:func:`joint_features` of a minibatch, (2, n, a, F), as :func:`joint_grads` takes
    them: each branch's rows of the real slots (``mask`` not 0), packed, (2 R, F)."""
    n = mask.shape[0]
    return pack_minibatches(z, torch.arange(n), mask, max(n, 1))[0]


def pack_minibatches(
    feats: torch.Tensor,
    order: torch.Tensor,
    mask: torch.Tensor,
    size: int,
    out: torch.Tensor | None = None,
) -> tuple[torch.Tensor, list[int]]:
    """:func:`joint_features` (2, n, a, F) of the minibatches of ``size`` samples taken in
    ``order``, each packed as :func:`joint_grads` takes them, one after the other in one
    compiled pass (:func:`~modrobot.learning.mlsh._update_kernel.pack_epoch`), into
    ``out`` (an earlier call's, for the same mask) or a new tensor; and where each
    minibatch's rows start and end."""
    m = _array(mask)
    rows = 2 * int(np.count_nonzero(m))
    if out is None:
        out = torch.empty(rows, feats.shape[-1], dtype=feats.dtype)
    elif out.shape[0] != rows:  # the kernel checks no bounds
        raise ValueError(f"{rows} packed rows for a buffer of {out.shape[0]}")
    offsets = _update_kernel().pack_epoch(_array(feats), _array(order), m, size, out.numpy())
    return out, offsets.tolist()


def joint_grads(
    p: dict[str, torch.Tensor],
    z: torch.Tensor,
    which: torch.Tensor,
    action: torch.Tensor,
    mask: torch.Tensor,
    old_logp: torch.Tensor,
    advantages: torch.Tensor,
    clip: float,
    ent_coef: float,
) -> PolicyLoss:
    """:class:`~modrobot.learning.mlsh.networks.JointSubPolicies`' PPO loss and gradients.

    Only the real slots run (the padded ones add nothing to the context, and their
    actions count for nothing): each layer is one product over their rows, packed; the
    second layer's product with the context is taken once per sample, not once per
    slot. The matrix products are torch's; the passes between them are the compiled
    kernels of :mod:`~modrobot.learning.mlsh._update_kernel` (``tanh`` in float32 by a
    rational function within 3e-7 of it; ``torch.tanh`` in float64).

    Args:
        p: Its parameters by name.
        z: The minibatch's joint features, packed by :func:`joint_rows` (2 R, F), or as
            :func:`joint_features` gives them, (2, n, a, F).
        which: Sub-policy of each sample, (n,).
        action, mask: Actions and real-joint masks, (n, a).
        old_logp, advantages: Log-probabilities when acting, normalized advantages, (n,).
    """
    kern = _update_kernel()
    if z.dim() == 4:
        z = joint_rows(z, mask)
    elif z.shape[0] != 2 * int(torch.count_nonzero(mask)):  # the kernels check no bounds
        raise ValueError(
            f"packed joint features: {z.shape[0]} rows for a mask of "
            f"{int(torch.count_nonzero(mask))} real slots (2 branches each)"
        )
    w1, b1, w2, b2 = p["w1"][0], p["b1"][0], p["w2"][0], p["b2"][0]
    hid = w1.shape[1]
    w2_own, w2_ctx = w2[:hid], w2[hid:]
    n = mask.shape[0]
    m = _array(mask)
    fast = z.dtype == torch.float32
    h = _tanh_(torch.addmm(b1, z, w1))  # (2 R, h)
    context = torch.empty(2, n, hid, dtype=z.dtype)
    inv_count = np.empty(n, dtype=h.numpy().dtype)  # the layers' type, whatever the mask's
    kern.masked_mean(h.numpy(), m, context.numpy(), inv_count)
    g = torch.mm(h, w2_own)
    own = torch.addmm(b2, context.view(2 * n, hid), w2_ctx)
    kern.add_context(g.numpy(), own.view(2, n, hid).numpy(), m, fast)
    if not fast:
        g.tanh_()
    # each row's head, the branches' difference, the Gaussian and the surrogate, and
    # their gradients back to the second layer: one compiled pass over the rows
    dz2, dz2_ctx = torch.empty_like(g), torch.empty_like(context)
    loss, fraction, dlog_std, dheads_w, dheads_b = kern.joint_head(
        g.numpy(), *(_array(p[name]) for name in ("w3", "b3", "w3_base", "b3_base")),
        *(_array(t) for t in (which, action)), m,
        *(_array(t) for t in (old_logp, advantages, p["log_std"])),
        clip, ent_coef, MAX_LOG_RATIO, dz2.numpy(), dz2_ctx.numpy(),
    )  # fmt: skip
    dz2_ctx_rows = dz2_ctx.view(2 * n, hid)
    dh = torch.mm(dz2, _t(w2_own))
    ctx_back = torch.mm(dz2_ctx_rows, _t(w2_ctx)).view(2, n, hid)
    dw2 = torch.empty_like(w2)
    torch.mm(_t(h), dz2, out=dw2[:hid])
    torch.mm(_t(context.view(2 * n, hid)), dz2_ctx_rows, out=dw2[hid:])
    db1 = kern.first_back(dh.numpy(), h.numpy(), ctx_back.numpy(), m, inv_count)
    dheads_w, dheads_b = torch.from_numpy(dheads_w), torch.from_numpy(dheads_b)
    grads = {
        "w1": torch.mm(_t(z), dh).unsqueeze(0),
        "b1": torch.from_numpy(db1).unsqueeze(0),
        "w2": dw2.unsqueeze(0),
        "b2": dz2_ctx_rows.sum(0, keepdim=True),
        "w3": dheads_w.unsqueeze(-1),
        "b3": dheads_b.unsqueeze(-1),
        "w3_base": dheads_w.sum(0, keepdim=True).unsqueeze(-1),
        "b3_base": dheads_b.sum().view(1, 1),
        "log_std": torch.from_numpy(dlog_std),
    }
    fraction_t = torch.tensor(fraction, dtype=torch.float32)  # as torch's mean of a mask
    return PolicyLoss(torch.tensor(loss, dtype=z.dtype), fraction_t, grads)


# ---------------------------------------------------------------------- masters
def master_grads(
    p: Sequence[torch.Tensor],
    x: torch.Tensor,
    choices: torch.Tensor,
    old_logp: torch.Tensor,
    advantages: torch.Tensor,
    returns: torch.Tensor,
    clip: float,
    ent_coef: float,
) -> tuple[torch.Tensor, list[torch.Tensor]]:
    """The masters' PPO loss (surrogate + value loss - entropy bonus, per owner) and its
    gradients, on stacked weights.

    Args:
        p: Their 12 parameters (``pi``'s then ``v``'s weights and biases, ``nn.Linear``
            layout), each (W, *shape).
        x: Observations of the decisions, (W, n, obs).
        choices: The sub-policies chosen, (W, n).
        old_logp, advantages, returns: (W, n).
    """
    pi = p[:6]
    kern = _update_kernel()
    h1 = _tanh_layer(x, _t(pi[0]), pi[1])
    h2 = _tanh_layer(h1, _t(pi[2]), pi[3])
    logits = torch.baddbmm(pi[5].unsqueeze(1), h2, _t(pi[4]))  # (W, n, k)
    ploss, dlogits_np, db3 = kern.categorical_head(
        logits.numpy(), *(_array(t) for t in (choices, old_logp, advantages)),
        clip, ent_coef, MAX_LOG_RATIO,
    )  # fmt: skip
    dlogits = torch.from_numpy(dlogits_np)
    vloss, vgrads = value_grads(p[6:], x, returns)
    dz2 = torch.bmm(dlogits, pi[4])
    db2 = kern.tanh_back(dz2.numpy(), h2.numpy())
    grads = _hidden_back(x, h1, pi[2], dz2, db2, torch.bmm(_t(dlogits), h2), torch.from_numpy(db3))
    return torch.from_numpy(ploss) + vloss, grads + vgrads
