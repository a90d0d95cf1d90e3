"""The joint-by-joint update's compiled parts: NumPy's ``sgemm`` called at its address
gives ``np.matmul``'s products, the parts of a minibatch add up to autograd's gradients,
and the update that runs them is the autograd update on 1 thread and on 2."""

from __future__ import annotations

import copy
import itertools
from pathlib import Path

import numpy as np
import pytest
import torch

from modrobot.learning.mlsh import _part_kernel as jk
from modrobot.learning.mlsh import sub_update
from modrobot.learning.mlsh.gradients import joint_features
from modrobot.learning.mlsh.networks import Critic, SubPolicies
from modrobot.learning.mlsh.ppo import MAX_LOG_RATIO, clipped_surrogate
from modrobot.learning.mlsh.sub_update import UpdateSettings, update_subpolicies
from modrobot.learning.rollout import _native
from tests.learning.autograd_update import autograd_update
from tests.learning.test_gradients import N, _close, _data, _joint, _mask, _perturbed
from tests.learning.test_sub_update import KINDS, _batch


def _blas() -> _native.Blas:
    found = _native.blas()
    assert found is not None, "NumPy's sgemm not found: the update would run on torch"
    return found


def test_numpys_sgemm_gives_matmuls_products() -> None:
    """Every pair of transposes, offsets into the arrays, and ``beta`` = 1 adding the
    product to what the output held."""
    found = _blas()
    assert _native.products_match(found)
    rng = np.random.default_rng(1)
    a, b = (rng.normal(size=s).astype(np.float32) for s in ((5, 3), (3, 4)))
    c = rng.normal(size=(5, 4)).astype(np.float32)
    out = c.reshape(-1).copy()
    jk.gemm(np.uint64(found.sgemm), *jk.gemm_work(), False, False, 5, 4, 3,
            a.reshape(-1), 0, 3, b.reshape(-1), 0, 4, 1.0, out, 0)  # fmt: skip
    np.testing.assert_allclose(out.reshape(5, 4), a @ b + c, rtol=1e-6, atol=1e-6)
    empty = np.full(20, 7.0, dtype=np.float32)  # a product over nothing is zero
    jk.gemm(np.uint64(found.sgemm), *jk.gemm_work(), True, False, 5, 4, 0,
            a.reshape(-1), 0, 5, b.reshape(-1), 0, 4, 0.0, empty, 0)  # fmt: skip
    assert not empty.any()


@pytest.mark.parametrize("ent", [0.0, 0.01])
@pytest.mark.parametrize("cuts", [(0, N), (0, 37, N), (0, 1, 50, N)])
def test_a_minibatchs_parts_add_up_to_autograds_gradients(
    ent: float, cuts: tuple[int, ...]
) -> None:
    """The sub-policies' and the critic's losses and gradients on a minibatch in 1, 2 or
    3 parts, its samples in a shuffled order, on 3 and 4 DoF arms of a 4 slot set:
    autograd's, to float32 rounding, and the clipped samples counted as torch's
    surrogate does."""
    subs, obs_dim = _joint(torch.float32)
    mask = _mask(subs.joint_index.shape[0])
    d = _data(obs_dim, mask.shape[1], subs.k, mask, 5)
    which, action = d["which"], d["action"]
    with torch.no_grad():
        logp0, _ = subs.log_prob(d["x"], which, action, mask)
    old = logp0 + 0.4 * d["noise"]
    logp, entropy = subs.log_prob(d["x"], which, action, mask)
    pg, frac = clipped_surrogate(logp, old, d["adv"], 0.2)
    ref = pg - ent * entropy.mean()
    ref.backward()
    critic = Critic(obs_dim, int(subs.w1.shape[-1]))
    _perturbed(critic, 3)
    target = d["noise"].flip(0)
    ref_v = 0.5 * ((critic(d["x"]) - target) ** 2).mean()
    ref_v.backward()

    names = [name for name, _ in subs.named_parameters()]
    params = dict(subs.named_parameters())
    sizes = [params[name].numel() for name in names]
    at = np.cumsum([0, *sizes])
    p_at = np.array([at[names.index(name)] for name in jk.POLICY] + [at[-1]], dtype=np.int64)
    policy = torch.cat([params[name].detach().reshape(-1) for name in names]).numpy()
    c_flat = torch.cat([p.detach().reshape(-1) for p in critic.parameters()]).numpy()
    feats = joint_features(
        d["x"], subs.joint_index, subs.global_index, subs.sign, subs.scaled, subs.error_inputs
    ).contiguous()
    order = torch.randperm(N, generator=torch.Generator().manual_seed(4)).numpy()
    hid = int(subs.w1.shape[-1])
    work = jk.work_space(2 * N * mask.shape[1], N, feats.shape[-1], obs_dim, hid)
    p_sum, c_sum = np.zeros_like(policy), np.zeros_like(c_flat)
    loss = vloss = 0.0
    clipped = 0
    for lo, hi in itertools.pairwise(cuts):
        p_grad, c_grad = np.full_like(policy, np.nan), np.full_like(c_flat, np.nan)
        part = jk.part(
            np.uint64(_blas().sgemm), lo, hi, N, order, feats.numpy(), d["x"].numpy(),
            target.numpy(), which.numpy(), action.numpy(), mask.numpy(), old.detach().numpy(),
            d["adv"].numpy()[order], policy, p_at, subs.k, c_flat, hid, 0.2, ent,
            MAX_LOG_RATIO, p_grad, c_grad, work,
        )  # fmt: skip
        assert not np.isnan(p_grad).any() and not np.isnan(c_grad).any()  # all written
        p_sum += p_grad
        c_sum += c_grad
        loss, vloss, clipped = loss + part[0], vloss + part[1], clipped + part[2]
    _close(torch.tensor(loss), ref.detach(), torch.float32)
    _close(torch.tensor(vloss), ref_v.detach(), torch.float32)
    assert clipped == round(float(frac) * N)
    total = float(
        torch.linalg.vector_norm(torch.cat([p.grad.reshape(-1) for p in subs.parameters()]))
    )
    for name, start, size in zip(names, at[:-1], sizes, strict=True):
        grad = params[name].grad
        assert grad is not None
        _close(
            torch.from_numpy(p_sum[start : start + size]).view_as(grad),
            grad,
            torch.float32,
            1e-3 * total,
        )
    start = 0
    for p in critic.parameters():
        assert p.grad is not None
        _close(
            torch.from_numpy(c_sum[start : start + p.numel()]).view_as(p.grad),
            p.grad,
            torch.float32,
        )
        start += p.numel()


@pytest.mark.parametrize("cuts", [(0, N), (0, 41, N)])
@pytest.mark.parametrize(("sharing", "k"), [("residual", 4), ("trunk", 3), ("residual", 1)])
def test_a_shared_trunks_parts_add_up_to_autograds_gradients(
    sharing: str, k: int, cuts: tuple[int, ...]
) -> None:
    """:func:`part_mlp` for sub-policies of one trunk (k = 1: flat PPO), masked action
    dimensions, entropy on, in 1 or 2 parts: autograd's losses and gradients, to
    float32 rounding."""
    torch.manual_seed(0)
    subs = SubPolicies(11, 4, k, 16, sharing=sharing)
    _perturbed(subs, 1)
    mask = _mask(4)
    d = _data(11, 4, k, mask, 5)
    which, action = d["which"], d["action"]
    with torch.no_grad():
        logp0, _ = subs.log_prob(d["x"], which, action, mask)
    old = logp0 + 0.4 * d["noise"]
    logp, entropy = subs.log_prob(d["x"], which, action, mask)
    pg, frac = clipped_surrogate(logp, old, d["adv"], 0.2)
    ref = pg - 0.01 * entropy.mean()
    ref.backward()
    critic = Critic(11, 16)
    _perturbed(critic, 3)
    target = d["noise"].flip(0)
    ref_v = 0.5 * ((critic(d["x"]) - target) ** 2).mean()
    ref_v.backward()
    names = [name for name, _ in subs.named_parameters()]
    params = dict(subs.named_parameters())
    sizes = [params[name].numel() for name in names]
    at = np.cumsum([0, *sizes])
    p_at = np.array(
        [at[names.index(name)] if name in names else -1 for name in jk.POLICY] + [at[-1]],
        dtype=np.int64,
    )
    policy = torch.cat([params[name].detach().reshape(-1) for name in names]).numpy()
    c_flat = torch.cat([p.detach().reshape(-1) for p in critic.parameters()]).numpy()
    order = torch.randperm(N, generator=torch.Generator().manual_seed(4)).numpy()
    work = jk.mlp_work_space(N, 11, 16, 4)
    p_sum, c_sum = np.zeros_like(policy), np.zeros_like(c_flat)
    loss = vloss = 0.0
    clipped = 0
    for lo, hi in itertools.pairwise(cuts):
        p_grad, c_grad = np.full_like(policy, np.nan), np.full_like(c_flat, np.nan)
        part = jk.part_mlp(
            np.uint64(_blas().sgemm), lo, hi, N, order, d["x"].numpy(), target.numpy(),
            which.numpy(), action.numpy(), mask.numpy(), old.detach().numpy(),
            d["adv"].numpy()[order], policy, p_at, k, c_flat, 16, 0.2, 0.01, MAX_LOG_RATIO,
            p_grad, c_grad, work,
        )  # fmt: skip
        assert not np.isnan(p_grad).any() and not np.isnan(c_grad).any()  # all written
        p_sum += p_grad
        c_sum += c_grad
        loss, vloss, clipped = loss + part[0], vloss + part[1], clipped + part[2]
    _close(torch.tensor(loss), ref.detach(), torch.float32)
    _close(torch.tensor(vloss), ref_v.detach(), torch.float32)
    assert clipped == round(float(frac) * N)
    grads = torch.cat([p.grad.reshape(-1) for p in subs.parameters() if p.grad is not None])
    total = float(torch.linalg.vector_norm(grads))
    for name, start, size in zip(names, at[:-1], sizes, strict=True):
        grad = params[name].grad
        assert grad is not None
        ours = torch.from_numpy(p_sum[start : start + size]).view_as(grad)
        _close(ours, grad, torch.float32, 1e-3 * total)
    start = 0
    for p in critic.parameters():
        assert p.grad is not None
        ours = torch.from_numpy(c_sum[start : start + p.numel()]).view_as(p.grad)
        _close(ours, p.grad, torch.float32)
        start += p.numel()


KINDS_TOO = {**KINDS, "trunk": {"sharing": "trunk"}}
"""The update's kinds: those of ``test_sub_update``, and sub-policies of one trunk without
the residual base."""


@pytest.mark.parametrize("ent", [0.0, 0.01])
@pytest.mark.parametrize("threads", [1, 2])
@pytest.mark.parametrize("kind", ["joint", "joint, even", "ppo", "residual", "trunk", "none"])
def test_the_compiled_update_is_the_autograd_update(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, kind: str, threads: int, ent: float
) -> None:
    """In 1 part (each minibatch whole) and in 2 (its halves side by side, the second on
    the worker thread): the weights and losses of autograd's update to float32 rounding,
    and NumPy's BLAS back on its own thread count after it. Sub-policies without a
    shared trunk (``sharing: none``) update on torch. With an entropy bonus, the policy
    loss is not compared (autograd's leaves the bonus out, ours keeps it in)."""
    trainer, data = _batch(tmp_path, **KINDS_TOO[kind], ent_coef=ent)
    cfg = trainer.cfg
    settings = UpdateSettings(
        cfg.epochs, cfg.minibatch_size, cfg.clip, cfg.ent_coef, cfg.max_grad_norm, threads
    )
    pol = trainer.policy
    nets = (pol.subs, pol.critic, trainer.sub_opt, trainer.critic_opt)
    twins = copy.deepcopy(nets)
    ran: list[int] = []
    inner = sub_update._part_epochs
    monkeypatch.setattr(sub_update, "_part_epochs", lambda *a: ran.append(1) or inner(*a))
    pool = sub_update.worker()
    beside: list[int] = []
    monkeypatch.setattr(pool, "submit", lambda *a: beside.append(1) or type(pool).submit(pool, *a))
    before = _blas().get_threads()
    ours = update_subpolicies(*nets, *data, settings, torch.Generator().manual_seed(1), True)
    assert _blas().get_threads() == before
    assert ran == ([] if kind == "none" else [1])
    minibatches = cfg.epochs * -(-data[0].shape[0] // cfg.minibatch_size)
    assert len(beside) == (minibatches if threads == 2 and ran else 0)
    ref = autograd_update(*twins, *data, settings, torch.Generator().manual_seed(1), True)
    for key, value in ref.items():
        if key != "policy_loss" or ent == 0.0:
            assert ours[key] == pytest.approx(value, rel=1e-4, abs=1e-7), key
    for net, twin in ((nets[0], twins[0]), (nets[1], twins[1])):
        for (name, p), q in zip(net.named_parameters(), twin.parameters(), strict=True):
            torch.testing.assert_close(p, q, rtol=1e-4, atol=1e-6, msg=name)


def test_what_the_parts_do_not_take_updates_on_torch() -> None:
    """float64 networks, a critic of another width than the sub-policies', float64
    masters: no compiled parts (the torch path)."""
    from modrobot.learning.mlsh import masters as masters_module
    from modrobot.learning.mlsh.networks import Master

    subs, obs_dim = _joint(torch.float32)
    obs = torch.zeros(4, obs_dim)
    assert sub_update._compiled_parts(subs, Critic(obs_dim, int(subs.w1.shape[-1])), obs)
    assert sub_update._compiled_parts(subs, Critic(obs_dim, 32), obs) is None
    trunk = SubPolicies(11, 4, 3, 16, sharing="residual")
    assert sub_update._compiled_parts(trunk, Critic(11, 16), torch.zeros(4, 11))
    assert (
        sub_update._compiled_parts(
            trunk.double(), Critic(11, 16).double(), torch.zeros(4, 11, dtype=torch.float64)
        )
        is None
    )
    none = SubPolicies(11, 4, 3, 16, sharing="none")
    assert sub_update._compiled_parts(none, Critic(11, 16), torch.zeros(4, 11)) is None
    masters = [Master(11, 3, 8) for _ in range(2)]
    assert masters_module._compiled(masters, torch.zeros(2, 5, 11))
    doubles = [m.double() for m in masters]
    assert masters_module._compiled(doubles, torch.zeros(2, 5, 11, dtype=torch.float64)) is None
