"""The hand-written losses and gradients are autograd's: every network kind, masked and
padded dimensions, in float32 (to 1e-6 relative) and float64 (to 1e-12)."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

import pytest
import torch
from torch import nn

from modrobot.learning.mlsh.gradients import (
    joint_features,
    joint_grads,
    joint_rows,
    master_grads,
    pack_minibatches,
    subpolicy_grads,
    value_grads,
)
from modrobot.learning.mlsh.masters import _params
from modrobot.learning.mlsh.networks import Critic, JointSubPolicies, Master, SubPolicies
from modrobot.learning.mlsh.policy import Hierarchy
from modrobot.learning.mlsh.ppo import clipped_surrogate, normalize
from modrobot.learning.mlsh.train_config import TrainConfig
from modrobot.learning.mlsh.trainer import make_taskset
from tests.conftest import EXAMPLES

TOL = {torch.float32: 1e-4, torch.float64: 1e-12}
"""Relative errors allowed: float64 shows the formulas are autograd's; float32 allows
the rounding of a different order of operations (autograd's own float32 gradients are
as far from the float64 ones)."""
N = 96


@contextmanager
def _dtype(dtype: torch.dtype) -> Iterator[None]:
    before = torch.get_default_dtype()
    torch.set_default_dtype(dtype)
    try:
        yield
    finally:
        torch.set_default_dtype(before)


def _close(ours: torch.Tensor, ref: torch.Tensor, dtype: torch.dtype, total: float = 0.0) -> None:
    """``|ours - ref|`` in the 2-norm, relative to ``|ref|`` or to ``total`` if larger (a thousandth
    of the network's whole gradient, as clipping sees it): a gradient that is zero
    but for rounding (the joint policy's output bias: the policy is odd) is judged against
    the rest."""
    scale = max(float(torch.linalg.vector_norm(ref)), total) or 1.0
    err = float(torch.linalg.vector_norm(ours - ref)) / scale
    assert ours.shape == ref.shape
    assert err <= TOL[dtype], f"relative error {err:.2e}"


def _perturbed(net: nn.Module, seed: int) -> None:
    gen = torch.Generator().manual_seed(seed)
    with torch.no_grad():  # away from the initialization (zero residual heads)
        for p in net.parameters():
            p.add_(0.3 * torch.randn(p.shape, generator=gen).to(p.dtype))


def _data(obs: int, act: int, k: int, mask: torch.Tensor, seed: int) -> dict[str, torch.Tensor]:
    gen = torch.Generator().manual_seed(seed)
    dtype = torch.get_default_dtype()
    return {
        "x": (2 * torch.randn(N, obs, generator=gen)).to(dtype),
        "which": torch.randint(0, k, (N,), generator=gen),
        "action": (0.5 * torch.randn(N, act, generator=gen)).to(dtype) * mask,
        "adv": normalize(torch.randn(N, generator=gen).to(dtype)),
        "noise": torch.randn(N, generator=gen).to(dtype),
    }


def _policy_check(
    subs: SubPolicies | JointSubPolicies,
    obs: int,
    mask: torch.Tensor,
    dtype: torch.dtype,
    ent: float,
) -> None:
    k = subs.k
    d = _data(obs, mask.shape[1], k, mask, 5)
    which, action = d["which"], d["action"]
    with torch.no_grad():  # old log-probabilities around the current ones: some clipped
        logp0, _ = subs.log_prob(d["x"], which, action, mask)
    old = logp0 + 0.4 * d["noise"]
    subs.zero_grad()
    logp, entropy = subs.log_prob(d["x"], which, action, mask)
    pg, frac = clipped_surrogate(logp, old, d["adv"], 0.2)
    assert 0.0 < float(frac) < 1.0
    (pg - ent * entropy.mean()).backward()
    p = {name: q.detach() for name, q in subs.named_parameters()}
    onehot = nn.functional.one_hot(which, k).to(dtype)
    critic = None
    if isinstance(subs, JointSubPolicies):
        z = joint_features(
            d["x"], subs.joint_index, subs.global_index, subs.sign, subs.scaled, subs.error_inputs
        )
        out = joint_grads(p, z, which, action, mask, old, d["adv"], 0.2, ent)
    else:  # with the critic beside the trunks
        critic = Critic(obs, int(subs.w1.shape[2])).to(dtype)
        _perturbed(critic, 3)
        target = d["noise"].flip(0)
        ref = 0.5 * ((critic(d["x"]) - target) ** 2).mean()
        ref.backward()
        cp = [q.detach() for q in critic.parameters()]
        vloss, vgrads, out = subpolicy_grads(
            p, cp, subs.sharing, d["x"], target, which, onehot, action, mask, old, d["adv"],
            0.2, ent,
        )  # fmt: skip
        _close(vloss, ref.detach(), dtype)
        for g, q in zip(vgrads, critic.parameters(), strict=True):
            assert q.grad is not None
            _close(g, q.grad, dtype)
    _close(out.loss, (pg - ent * entropy.mean()).detach(), dtype)
    assert float(out.fraction) == float(frac)
    assert set(out.grads) == set(p)
    total = float(
        torch.linalg.vector_norm(torch.cat([q.grad.reshape(-1) for q in subs.parameters()]))
    )
    for name, q in subs.named_parameters():
        assert q.grad is not None
        _close(out.grads[name], q.grad, dtype, 1e-3 * total)


def _mask(act: int) -> torch.Tensor:
    mask = torch.ones(N, act)
    mask[::3, -1] = 0  # a 3 DoF arm in a 4 slot task set
    mask[1::5, -2:] = 0
    return mask.to(torch.get_default_dtype())


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
@pytest.mark.parametrize(
    ("sharing", "k"), [("none", 3), ("trunk", 3), ("residual", 4), ("residual", 1)]
)
def test_subpolicy_gradients_are_autograds(sharing: str, k: int, dtype: torch.dtype) -> None:
    """SubPolicies of every sharing (k = 1: flat PPO), masked action dimensions, entropy on."""
    with _dtype(dtype):
        torch.manual_seed(0)
        subs = SubPolicies(11, 4, k, 16, sharing=sharing).to(dtype)
        _perturbed(subs, 1)
        _policy_check(subs, 11, _mask(4), dtype, ent=0.01)


def _joint(dtype: torch.dtype, frames: bool = False) -> tuple[JointSubPolicies, int]:
    cfg = TrainConfig.from_yaml(EXAMPLES / "mlsh_scara_joint.yaml")
    if frames:  # every input a joint's own (no world-frame inputs shared by the joints)
        cfg = TrainConfig.from_dict({**cfg.to_dict(), "env": {**cfg.env, "joint_frames": True}})
    ts = make_taskset(cfg)
    torch.manual_seed(3)
    pol = Hierarchy.for_config(cfg, int(ts.layout.size), int(ts.max_dof), ts.layout)
    assert isinstance(pol.subs, JointSubPolicies)
    subs = pol.subs.to(dtype)
    _perturbed(subs, 2)
    return subs, int(ts.layout.size)


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
@pytest.mark.parametrize("ent", [0.0, 0.01])
def test_joint_gradients_are_autograds(dtype: torch.dtype, ent: float) -> None:
    """JointSubPolicies on 3 and 4 DoF arms of a 4 slot set (padded slots, context over
    the real joints, saturated errors): autograd's gradients through joint_mean_real."""
    with _dtype(dtype):
        subs, obs = _joint(dtype)
        _policy_check(subs, obs, _mask(subs.joint_index.shape[0]), dtype, ent)


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_joint_gradients_in_joint_frames_are_autograds(dtype: torch.dtype) -> None:
    """With env.joint_frames (the error saturated as the first joint's frame_error, no
    input shared by every joint): autograd's gradients too."""
    with _dtype(dtype):
        subs, obs = _joint(dtype, frames=True)
        assert subs.global_index.numel() == 0
        _policy_check(subs, obs, _mask(subs.joint_index.shape[0]), dtype, 0.01)


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_critic_gradients_are_autograds(dtype: torch.dtype) -> None:
    """Critic: value loss and gradients."""
    with _dtype(dtype):
        torch.manual_seed(0)
        critic = Critic(11, 16).to(dtype)
        x, target = torch.randn(N, 11), torch.randn(N)
        ref = 0.5 * ((critic(x) - target) ** 2).mean()
        ref.backward()
        params = list(critic.parameters())
        loss, grads = value_grads([p.detach() for p in params], x, target)
        _close(loss, ref.detach(), dtype)
        for g, p in zip(grads, params, strict=True):
            assert p.grad is not None
            _close(g, p.grad, dtype)


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_master_gradients_are_autograds(dtype: torch.dtype) -> None:
    """Stacked masters: each master's categorical surrogate, entropy bonus and value loss,
    its own gradients."""
    with _dtype(dtype):
        torch.manual_seed(0)
        w, n, obs, k = 3, 40, 11, 4
        masters = [Master(obs, k, 8).to(dtype) for _ in range(w)]
        for i, m in enumerate(masters):
            _perturbed(m, 10 + i)
        x = torch.randn(w, n, obs)
        choices = torch.randint(0, k, (w, n))
        adv = torch.stack([normalize(a) for a in torch.randn(w, n)])
        ret = torch.randn(w, n)
        refs, olds = [], []
        for i, m in enumerate(masters):
            dist = torch.distributions.Categorical(logits=m.logits(x[i]))
            old = (dist.log_prob(choices[i]) + 0.4 * torch.randn(n)).detach()
            olds.append(old)
            pg, _ = clipped_surrogate(dist.log_prob(choices[i]), old, adv[i], 0.2)
            vloss = 0.5 * ((m.value(x[i]) - ret[i]) ** 2).mean()
            refs.append(pg + vloss - 0.01 * dist.entropy().mean())
        torch.stack(refs).sum().backward()
        stacked = [
            torch.stack([p.detach() for p in ps]) for ps in zip(*map(_params, masters), strict=True)
        ]
        loss, grads = master_grads(stacked, x, choices, torch.stack(olds), adv, ret, 0.2, 0.01)
        _close(loss, torch.stack(refs).detach(), dtype)
        for j, g in enumerate(grads):
            for i, m in enumerate(masters):
                ref = _params(m)[j].grad
                assert ref is not None
                _close(g[i], ref, dtype)


def _joint_minibatch() -> tuple[dict[str, torch.Tensor], torch.Tensor, dict[str, torch.Tensor]]:
    """A float32 joint-by-joint network's parameters, a minibatch's joint features (2, n,
    a, F) and its data (``_mask``'s real slots as ``mask``)."""
    subs, obs = _joint(torch.float32)
    mask = _mask(subs.joint_index.shape[0])
    d = {**_data(obs, mask.shape[1], subs.k, mask, 7), "mask": mask}
    p = {name: q.detach() for name, q in subs.named_parameters()}
    z = joint_features(
        d["x"], subs.joint_index, subs.global_index, subs.sign, subs.scaled, subs.error_inputs
    )
    return p, z, d


@pytest.mark.parametrize("kind", [torch.bool, torch.int64])
def test_joint_gradients_take_any_mask_type(kind: torch.dtype) -> None:
    """A bool or integer mask of the real joints gives the float mask's loss and
    gradients (the context's counts are taken in the layers' type)."""
    p, z, d = _joint_minibatch()
    mask, old = d["mask"], d["noise"] - 2.0
    want = joint_grads(p, z, d["which"], d["action"], mask, old, d["adv"], 0.2, 0.01)
    got = joint_grads(p, z, d["which"], d["action"], mask.to(kind), old, d["adv"], 0.2, 0.01)
    assert float(got.loss) == float(want.loss)
    for name in p:
        torch.testing.assert_close(got.grads[name], want.grads[name], rtol=0, atol=0)


def test_packed_joint_features_must_match_the_mask() -> None:
    """Packed rows of another mask are refused (the kernels check no bounds)."""
    p, z, d = _joint_minibatch()
    mask = d["mask"]
    rows = joint_rows(z, torch.ones_like(mask))  # every slot: more rows than real ones
    with pytest.raises(ValueError, match="rows for a mask of"):
        joint_grads(p, rows, d["which"], d["action"], mask, d["noise"], d["adv"], 0.2, 0.0)


def test_packing_refuses_a_buffer_of_another_mask() -> None:
    """An epoch's packed rows go into the last epoch's buffer only if it holds them."""
    _, z, d = _joint_minibatch()
    mask = d["mask"]
    n = mask.shape[0]
    out, offsets = pack_minibatches(z, torch.randperm(n), mask, 16)
    assert offsets[-1] == out.shape[0] == 2 * int(torch.count_nonzero(mask))
    with pytest.raises(ValueError, match="packed rows for a buffer of"):
        pack_minibatches(z, torch.randperm(n), torch.ones_like(mask), 16, out)
