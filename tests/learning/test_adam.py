"""Our Adam is torch.optim.Adam(foreach=True) to the bit, state dicts included, and
training imports no torch._dynamo."""

from __future__ import annotations

import copy
import subprocess
import sys

import torch
from torch import nn

from modrobot.learning.mlsh.adam import Adam


def _net() -> nn.Module:
    torch.manual_seed(0)
    return nn.Sequential(nn.Linear(7, 32), nn.Tanh(), nn.Linear(32, 3))


def _train(net: nn.Module, opt: object, steps: int, seed: int = 1) -> None:
    gen = torch.Generator().manual_seed(seed)
    for i in range(steps):
        x = torch.randn(64, 7, generator=gen)
        y = torch.randn(64, 3, generator=gen)
        opt.param_groups[0]["lr"] = 3e-3 * (1 - i / (2 * steps))  # type: ignore[attr-defined]
        opt.zero_grad()  # type: ignore[attr-defined]
        ((net(x) - y) ** 2).mean().backward()
        nn.utils.clip_grad_norm_(net.parameters(), 0.5, foreach=True)
        opt.step()  # type: ignore[attr-defined]


def test_same_weights_and_moments_as_torch_adam_bit_for_bit() -> None:
    ref, ours = _net(), _net()
    ref_opt = torch.optim.Adam(ref.parameters(), lr=3e-3, eps=1e-5, foreach=True)
    our_opt = Adam(ours.parameters(), lr=3e-3, eps=1e-5)
    _train(ref, ref_opt, 200)
    _train(ours, our_opt, 200)
    for p, q in zip(ref.parameters(), ours.parameters(), strict=True):
        assert torch.equal(p, q)
        assert torch.equal(ref_opt.state[p]["exp_avg"], our_opt.state[q]["exp_avg"])
        assert torch.equal(ref_opt.state[p]["exp_avg_sq"], our_opt.state[q]["exp_avg_sq"])
        assert our_opt.state[q]["step"].dtype == ref_opt.state[p]["step"].dtype
        assert float(our_opt.state[q]["step"]) == 200.0


def test_state_dicts_interchange_with_torch_adam() -> None:
    """A torch checkpoint resumes in ours and ours in torch's: the same weights after."""
    ref, ours = _net(), _net()
    ref_opt = torch.optim.Adam(ref.parameters(), lr=3e-3, eps=1e-5, foreach=True)
    _train(ref, ref_opt, 20)
    ours.load_state_dict(ref.state_dict())
    our_opt = Adam(ours.parameters(), lr=1.0, eps=1e-5)
    our_opt.load_state_dict(copy.deepcopy(ref_opt.state_dict()))
    saved = our_opt.state_dict()
    assert saved["param_groups"] == ref_opt.state_dict()["param_groups"]
    back, back_net = None, _net()
    back_net.load_state_dict(ours.state_dict())
    back = torch.optim.Adam(back_net.parameters(), lr=1.0, eps=1e-5, foreach=True)
    back.load_state_dict(copy.deepcopy(saved))
    _train(ref, ref_opt, 20, seed=2)
    _train(ours, our_opt, 20, seed=2)
    _train(back_net, back, 20, seed=2)
    for p, q, r in zip(ref.parameters(), ours.parameters(), back_net.parameters(), strict=True):
        assert torch.equal(p, q)
        assert torch.equal(p, r)


def test_parameters_without_gradient_are_left_alone() -> None:
    a, b = nn.Linear(3, 2), nn.Linear(3, 2)
    opt = Adam([*a.parameters(), *b.parameters()], lr=0.1)
    before = [p.detach().clone() for p in b.parameters()]
    opt.zero_grad()
    a(torch.ones(3)).sum().backward()
    opt.step()
    assert all(torch.equal(p, q) for p, q in zip(b.parameters(), before, strict=True))
    assert len(opt.state) == 2


def test_trainer_setup_imports_no_dynamo() -> None:
    code = (
        "import sys, torch\n"
        "from torch import nn\n"
        "from modrobot.learning.mlsh.trainer import make_adam\n"
        "m = nn.Linear(3, 3)\n"
        "opt = make_adam(m.parameters(), 1e-3)\n"
        "m(torch.ones(3)).sum().backward()\n"
        "nn.utils.clip_grad_norm_(m.parameters(), 0.5, foreach=True)\n"
        "opt.step()\n"
        "print('torch._dynamo' in sys.modules)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_flat_params_keep_each_owners_moments_and_step() -> None:
    """Owners at different steps (one trained 3 steps, one never): one flat step gives
    each what its own Adam step gives (the trained one's moments are not reset by the
    fresh one, and each has its own bias correction)."""
    from modrobot.learning.mlsh.flat import FlatParams

    trained, fresh = _net(), _net()
    opts = [Adam(n.parameters(), lr=3e-3, eps=1e-5) for n in (trained, fresh)]
    _train(trained, opts[0], 3)
    opts[0].param_groups[0]["lr"] = 3e-3  # one setting for all owners, as in training
    refs = [copy.deepcopy(n) for n in (trained, fresh)]
    ref_opts = [Adam(r.parameters(), lr=3e-3, eps=1e-5) for r in refs]
    ref_opts[0].load_state_dict(copy.deepcopy(opts[0].state_dict()))
    gen = torch.Generator().manual_seed(5)
    grads = [[0.01 * torch.randn(p.shape, generator=gen) for p in n.parameters()] for n in refs]
    for ref, opt, gs in zip(refs, ref_opts, grads, strict=True):
        for p, g in zip(ref.parameters(), gs, strict=True):
            p.grad = g.clone()
        opt.step()
    flat = FlatParams([list(n.parameters()) for n in (trained, fresh)], opts)
    assert flat.steps == [3.0, 0.0]
    grad = torch.stack([torch.cat([g.reshape(-1) for g in gs]) for gs in grads])
    flat.clip_and_step(grad, max_norm=1e9)  # no clipping
    flat.scatter()
    for net, ref in zip((trained, fresh), refs, strict=True):
        for p, q in zip(net.parameters(), ref.parameters(), strict=True):
            torch.testing.assert_close(p, q, rtol=0, atol=1e-7)
    assert float(opts[0].state[next(trained.parameters())]["step"]) == 4.0
    assert float(opts[1].state[next(fresh.parameters())]["step"]) == 1.0


def test_flat_params_clip_each_owner_as_clip_grad_norm() -> None:
    """Each owner's gradient is clipped by its own norm as ``clip_grad_norm_`` does,
    then stepped as torch's Adam steps: one owner over the bound, one under it, and a
    third whose gradient holds a NaN, which makes all of that owner's parameters NaN
    (``clip_grad_norm_``'s scale is NaN) and leaves the others' alone."""
    from modrobot.learning.mlsh.flat import FlatParams

    nets = [_net() for _ in range(3)]
    refs = [copy.deepcopy(n) for n in nets]
    opts = [Adam(n.parameters(), lr=1e-2) for n in nets]
    gen = torch.Generator().manual_seed(7)
    scales = (10.0, 1e-3, 1.0)
    grads = [
        [s * torch.randn(p.shape, generator=gen) for p in n.parameters()]
        for s, n in zip(scales, nets, strict=True)
    ]
    grads[2][1][0] = float("nan")
    for ref, gs in zip(refs, grads, strict=True):
        opt = torch.optim.Adam(ref.parameters(), lr=1e-2)
        for p, g in zip(ref.parameters(), gs, strict=True):
            p.grad = g.clone()
        torch.nn.utils.clip_grad_norm_(ref.parameters(), 0.5)
        opt.step()
    flat = FlatParams([list(n.parameters()) for n in nets], opts)
    flat.clip_and_step(torch.stack([torch.cat([g.reshape(-1) for g in gs]) for gs in grads]), 0.5)
    flat.scatter()
    for net, ref in zip(nets[:2], refs[:2], strict=True):
        for p, q in zip(net.parameters(), ref.parameters(), strict=True):
            torch.testing.assert_close(p, q, rtol=0, atol=1e-6)
    assert all(bool(torch.isnan(p).all()) for p in nets[2].parameters())
    assert all(bool(torch.isnan(p).all()) for p in refs[2].parameters())
