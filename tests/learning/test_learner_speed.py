"""The learner's fast paths compute what the plain ones do: the joint-by-joint pass on the
real joints only, the masters' batched update."""

from __future__ import annotations

import copy

import numpy as np
import pytest
import torch
from torch import nn

from modrobot.learning.mlsh.adam import Adam
from modrobot.learning.mlsh.forward import TORCH, joint_mean, joint_mean_real
from modrobot.learning.mlsh.masters import update_masters
from modrobot.learning.mlsh.networks import JointSubPolicies, Master
from modrobot.learning.mlsh.policy import Hierarchy
from modrobot.learning.mlsh.ppo import clipped_surrogate, normalize
from modrobot.learning.mlsh.train_config import TrainConfig
from modrobot.learning.mlsh.trainer import make_taskset
from tests.conftest import EXAMPLES


def _joint_subs() -> tuple[JointSubPolicies, int, int]:
    cfg = TrainConfig.from_yaml(EXAMPLES / "mlsh_scara_joint.yaml")
    ts = make_taskset(cfg)
    torch.manual_seed(3)
    pol = Hierarchy.for_config(cfg, int(ts.layout.size), int(ts.max_dof), ts.layout)
    with torch.no_grad():  # away from the initialization (zero residual heads)
        for p in pol.subs.parameters():
            p.add_(0.2 * torch.randn_like(p))
    assert isinstance(pol.subs, JointSubPolicies)
    return pol.subs, int(ts.layout.size), int(ts.max_dof)


def _dense(
    subs: JointSubPolicies, x: torch.Tensor, which: torch.Tensor, mask: torch.Tensor
) -> torch.Tensor:
    return joint_mean(TORCH, subs, x, which, mask)


def test_joint_pass_on_real_joints_is_the_dense_pass() -> None:
    """Where the mask is 1, the compact pass gives the dense pass's means and the same
    gradients of the log-probability (to float32 rounding); padded slots get 0."""
    subs, obs_dim, slots = _joint_subs()
    gen = torch.Generator().manual_seed(0)
    n = 64
    x = 3 * torch.randn(n, obs_dim, generator=gen)
    which = torch.randint(0, 4, (n,), generator=gen)
    mask = torch.zeros(n, slots)
    mask[:, :3] = 1
    mask[::2, 3] = 1  # 3 and 4 DoF arms in a 6-slot task set
    mask[5, :] = 1  # and one with every slot real
    dense = joint_mean(TORCH, subs, x, which, mask)
    compact = joint_mean_real(subs, x, which, mask)
    torch.testing.assert_close(compact * mask, dense * mask, rtol=1e-5, atol=1e-6)
    assert torch.all(compact[mask == 0] == 0)
    action = torch.randn(n, slots, generator=gen) * mask
    grads = []
    for real in (False, True):
        subs.zero_grad()
        mu = (joint_mean_real if real else _dense)(subs, x, which, mask)
        log_std = subs.log_std[which]
        z = (action - mu) * torch.exp(-log_std)
        ((-0.5 * z * z - log_std) * mask).sum().backward()
        grads.append([p.grad.clone() for p in subs.parameters()])
    for a, b in zip(*grads, strict=True):
        torch.testing.assert_close(a, b, rtol=1e-4, atol=1e-5)


def _loop_update(masters, opts, x, c, old, adv, ret) -> None:  # the update before batching
    data = [(masters[i], opts[i], x[i], c[i], old[i], adv[i], ret[i]) for i in range(len(masters))]
    for _ in range(3):
        total = torch.zeros(())
        for master, opt, xx, kk, oo, aa, rr in data:
            dist = torch.distributions.Categorical(logits=master.logits(xx))
            pg, _ = clipped_surrogate(dist.log_prob(kk), oo, aa, 0.2)
            vloss = 0.5 * ((master.value(xx) - rr) ** 2).mean()
            total = total + pg + vloss - 0.01 * dist.entropy().mean()
            opt.zero_grad()
        total.backward()
        for master, opt, *_ in data:
            nn.utils.clip_grad_norm_(master.parameters(), 0.5)
            opt.step()


@pytest.mark.parametrize("parts", [1, 2])
def test_batched_master_update_is_the_loop_over_masters(
    parts: int, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Stacked weights, one pass (compiled: every master in one part, or 3 masters in
    parts of 2 and 1 side by side): each master ends as its own PPO update with autograd
    would leave it (weights and Adam moments to float rounding), twice in a row (moments
    carried)."""
    from modrobot.learning.mlsh import masters as masters_module

    ran: list[int] = []
    inner = masters_module._compiled_epochs
    monkeypatch.setattr(masters_module, "_compiled_epochs", lambda *a: ran.append(1) or inner(*a))
    torch.manual_seed(0)
    w, n, obs, k = 3, 40, 11, 4
    masters = [Master(obs, k, 8) for _ in range(w)]
    twins = copy.deepcopy(masters)
    opts = [torch.optim.Adam(m.parameters(), lr=1e-2, eps=1e-5) for m in masters]
    twin_opts = [Adam(m.parameters(), lr=1e-2, eps=1e-5) for m in twins]  # ours, as training
    rng = np.random.default_rng(1)
    for _ in range(2):
        x = torch.as_tensor(rng.normal(size=(w, n, obs)), dtype=torch.float32)
        c = torch.as_tensor(rng.integers(k, size=(w, n)))
        old = torch.as_tensor(rng.normal(-1.4, 0.3, (w, n)), dtype=torch.float32)
        adv = torch.stack([normalize(a) for a in torch.randn(w, n)])
        ret = torch.randn(w, n)
        _loop_update(masters, opts, x, c, old, adv, ret)
        update_masters(
            twins,
            twin_opts,
            x,
            c,
            old,
            adv,
            ret,
            epochs=3,
            clip=0.2,
            ent_coef=0.01,
            max_grad_norm=0.5,
            parts=parts,
        )
    assert ran == [1, 1]
    for m, t, o, to in zip(masters, twins, opts, twin_opts, strict=True):
        for p, q in zip(m.parameters(), t.parameters(), strict=True):
            torch.testing.assert_close(q, p, rtol=1e-5, atol=1e-6)
            torch.testing.assert_close(to.state[q]["exp_avg"], o.state[p]["exp_avg"])
            torch.testing.assert_close(to.state[q]["exp_avg_sq"], o.state[p]["exp_avg_sq"])
            assert float(o.state[p]["step"]) == float(to.state[q]["step"]) == 6.0
