"""The joint-by-joint update's compiled parts: NumPy's ``sgemm`` called at its address
gives ``np.matmul``'s products, the parts of a minibatch add up to autograd's gradients,
and the update that runs them is the autograd update on 1 thread and on 2."""

from __future__ import annotations

import copy
import itertools
from pathlib import Path
from typing import Any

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


class _Reference:
    """A minibatch for sub-policies ``subs``: its data, autograd's losses and gradients
    (the sub-policies' with an entropy bonus of ``ent``, a critic's of the same width),
    and the flat layouts the parts take."""

    def __init__(self, subs: torch.nn.Module, obs_dim: int, mask: torch.Tensor, ent: float):
        d = _data(obs_dim, mask.shape[1], subs.k, mask, 5)
        self.d, self.mask, self.subs = d, mask, subs
        with torch.no_grad():
            logp0, _ = subs.log_prob(d["x"], d["which"], d["action"], mask)
        self.old = (logp0 + 0.4 * d["noise"]).detach()
        logp, entropy = subs.log_prob(d["x"], d["which"], d["action"], mask)
        pg, self.frac = clipped_surrogate(logp, self.old, d["adv"], 0.2)
        self.loss = pg - ent * entropy.mean()
        self.loss.backward()
        self.hid = int(subs.w1.shape[-1])
        self.critic = Critic(obs_dim, self.hid)
        _perturbed(self.critic, 3)
        self.target = d["noise"].flip(0)
        self.v_loss = 0.5 * ((self.critic(d["x"]) - self.target) ** 2).mean()
        self.v_loss.backward()
        self.names = [name for name, _ in subs.named_parameters()]
        self.params = dict(subs.named_parameters())
        self.sizes = [self.params[name].numel() for name in self.names]
        self.at = np.cumsum([0, *self.sizes])
        starts = [self.at[self.names.index(n)] if n in self.names else -1 for n in jk.POLICY]
        end = self.at[self.names.index("log_std") + 1]
        self.p_at = np.array([*starts, end], dtype=np.int64)
        self.policy = torch.cat([self.params[n].detach().reshape(-1) for n in self.names]).numpy()
        self.c_flat = torch.cat([q.detach().reshape(-1) for q in self.critic.parameters()]).numpy()
        self.order = torch.randperm(N, generator=torch.Generator().manual_seed(4)).numpy()

    def rows(self) -> tuple[np.ndarray, ...]:
        """The data as the parts take it, from the critic's targets to the advantages (by
        the epoch's position)."""
        d = self.d
        return (
            self.target.numpy(), d["which"].numpy(), d["action"].numpy(), self.mask.numpy(),
            self.old.numpy(), d["adv"].numpy()[self.order],
        )  # fmt: skip

    def check(self, cuts: tuple[int, ...], run: Any) -> None:
        """``run(lo, hi, p_grad, c_grad)`` for each part between ``cuts``: the parts'
        sums are autograd's losses and gradients, every element written, and the clipped
        samples counted as torch's surrogate does."""
        p_sum, c_sum = np.zeros_like(self.policy), np.zeros_like(self.c_flat)
        loss = vloss = 0.0
        clipped = 0
        for lo, hi in itertools.pairwise(cuts):
            p_grad, c_grad = np.full_like(self.policy, np.nan), np.full_like(self.c_flat, np.nan)
            part = run(lo, hi, p_grad, c_grad)
            assert not np.isnan(p_grad).any() and not np.isnan(c_grad).any()
            p_sum += p_grad
            c_sum += c_grad
            loss, vloss, clipped = loss + part[0], vloss + part[1], clipped + part[2]
        _close(torch.tensor(loss), self.loss.detach(), torch.float32)
        _close(torch.tensor(vloss), self.v_loss.detach(), torch.float32)
        assert clipped == round(float(self.frac) * N)
        grads = [q.grad.reshape(-1) for q in self.subs.parameters() if q.grad is not None]
        total = float(torch.linalg.vector_norm(torch.cat(grads)))
        for name, start, size in zip(self.names, self.at[:-1], self.sizes, strict=True):
            grad = self.params[name].grad
            assert grad is not None
            ours = torch.from_numpy(p_sum[start : start + size]).view_as(grad)
            _close(ours, grad, torch.float32, 1e-3 * total)
        start = 0
        for q in self.critic.parameters():
            assert q.grad is not None
            ours = torch.from_numpy(c_sum[start : start + q.numel()]).view_as(q.grad)
            _close(ours, q.grad, torch.float32)
            start += q.numel()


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
    ref = _Reference(subs, obs_dim, _mask(subs.joint_index.shape[0]), ent)
    x = ref.d["x"]
    feats = joint_features(
        x, subs.joint_index, subs.global_index, subs.sign, subs.scaled, subs.error_inputs
    ).contiguous()
    work = jk.work_space(2 * N * ref.mask.shape[1], N, feats.shape[-1], obs_dim, ref.hid)

    def run(lo: int, hi: int, p_grad: np.ndarray, c_grad: np.ndarray) -> Any:
        return jk.part(
            np.uint64(_blas().sgemm), lo, hi, N, ref.order, feats.numpy(), x.numpy(),
            *ref.rows(), ref.policy, ref.p_at, subs.k, ref.c_flat, ref.hid, 0.2, ent,
            MAX_LOG_RATIO, p_grad, c_grad, work,
        )  # fmt: skip

    ref.check(cuts, run)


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
    ref = _Reference(subs, 11, _mask(4), 0.01)
    work = jk.mlp_work_space(N, 11, 16, 4)

    def run(lo: int, hi: int, p_grad: np.ndarray, c_grad: np.ndarray) -> Any:
        return jk.part_mlp(
            np.uint64(_blas().sgemm), lo, hi, N, ref.order, ref.d["x"].numpy(), *ref.rows(),
            ref.policy, ref.p_at, k, ref.c_flat, 16, 0.2, 0.01, MAX_LOG_RATIO, p_grad,
            c_grad, work,
        )  # fmt: skip

    ref.check(cuts, run)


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


def test_warming_loads_the_parts_a_training_calls(tmp_path: Path) -> None:
    """``warm_kernels(update=True, joint=True)`` (before a run's first iteration) loads
    the one specialization of each part a run calls: trainings of the joint config and
    of the standard one (both on 2 threads) compile no other."""
    import subprocess
    import sys

    from tests.conftest import EXAMPLES

    code = f"""
from pathlib import Path
from modrobot.learning.mlsh import _part_kernel as pk
from modrobot.learning.mlsh.train_config import TrainConfig
from modrobot.learning.mlsh.trainer import Trainer
from modrobot.learning.rollout.collectors import warm_kernels
warm_kernels(update=True, joint=True)
kernels = (pk.part, pk.part_mlp, pk.master_part)
assert [len(k.signatures) for k in kernels] == [1, 1, 1]
for name in ("mlsh_scara_joint.yaml", "mlsh_scara.yaml"):
    base = TrainConfig.from_yaml(Path({str(EXAMPLES)!r}) / name)
    cfg = TrainConfig.from_dict({{**base.to_dict(), "total_steps": 3200, "warmup": 0}})
    Trainer(cfg, Path({str(tmp_path)!r}) / name, progress=False).train()
print(*[len(k.signatures) for k in kernels])
"""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["1", "1", "1"]
