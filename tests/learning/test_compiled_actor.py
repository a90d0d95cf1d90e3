"""The rollouts' compiled policy (``compiled=True``) gives NumPy's numbers to rounding, and
each row's numbers do not depend on the batch it is computed in."""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
import pytest
import torch

from modrobot.learning.mlsh import forward
from modrobot.learning.mlsh.normalizer import ObsNormalizer
from modrobot.learning.mlsh.numpy_policy import JointWeights
from modrobot.learning.mlsh.policy import Hierarchy
from modrobot.learning.mlsh.train_config import TrainConfig
from modrobot.learning.rollout.collectors import make_taskset_factory
from modrobot.learning.rollout.numpy_actor import NumpyActor, NumpyMaster
from tests.conftest import EXAMPLES

RUNS = {
    "mlsh": ("mlsh_scara.yaml", {}),
    "ppo": ("mlsh_scara.yaml", {"algorithm": "ppo"}),
    "joint": ("mlsh_scara_joint.yaml", {}),
}


@pytest.fixture(scope="module", params=list(RUNS))
def run(request: pytest.FixtureRequest) -> tuple[str, TrainConfig, Hierarchy, Any]:
    """A hierarchy of each kind, its weights moved away from their initialisation."""
    name, changes = RUNS[request.param]
    base = TrainConfig.from_yaml(EXAMPLES / name)
    cfg = TrainConfig.from_dict({**base.to_dict(), **changes})
    ts = make_taskset_factory(cfg)()
    torch.manual_seed(0)
    policy = Hierarchy.for_config(cfg, int(ts.layout.size), ts.max_dof, ts.layout)
    with torch.no_grad():
        for p in (*policy.subs.parameters(), *policy.critic.parameters()):
            p.add_(0.1 * torch.randn_like(p))
    return request.param, cfg, policy, ts


def inputs(
    cfg: TrainConfig, ts: Any, n: int, seed: int = 0
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Observations (float32, as normalized), sub-policies, masks (a padded slot in some
    rows), noise."""
    rng = np.random.default_rng(seed)
    x = rng.normal(0.0, 1.0, (n, int(ts.layout.size))).astype(np.float32)
    which = rng.integers(0, cfg.k, n)
    mask = np.ones((n, ts.max_dof), dtype=np.float32)
    mask[rng.random(n) < 0.3, -1] = 0.0
    return x, which, mask, rng.standard_normal((n, ts.max_dof))


def ulps(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance between float32 arrays in units in the last place (+0 and -0 equal)."""
    ia = (a + np.float32(0.0)).view(np.int32).astype(np.int64)
    ib = (b + np.float32(0.0)).view(np.int32).astype(np.int64)
    ia = np.where(ia < 0, np.int64(-(2**31)) - ia, ia)
    ib = np.where(ib < 0, np.int64(-(2**31)) - ib, ib)
    return np.abs(ia - ib)


def test_actions_log_probabilities_and_values_are_numpys(run: Any) -> None:
    """Actions within 1 float32 ulp of NumPy's, nearly all identical (standard
    sub-policies), or within a few ulps of the mean's size (joint by joint: float32 sums
    in another order, a correctly rounded tanh); log-probabilities and values to 1e-12."""
    kind, cfg, policy, ts = run
    plain = NumpyActor(policy.subs, policy.critic)
    fast = NumpyActor(policy.subs, policy.critic, compiled=True)
    x, which, mask, noise = inputs(cfg, ts, 2000)
    want, want_logp = plain.act_with_noise(x, which, mask, noise)
    got, logp = fast.act_with_noise(x, which, mask, noise)
    assert got.dtype == np.float32 and got.shape == want.shape
    real = mask > 0
    assert np.all(got[~real] == 0.0)
    if kind == "joint":  # as close to the exact means as NumPy's float32 ones are
        assert plain.joint is not None
        exact = forward.joint_mean(forward.NUMPY, _float64(plain.joint), x, which, mask)
        err = np.abs(fast.mean(x, which, mask) - exact)[real].max()
        assert err <= 2.0 * np.abs(plain.mean(x, which, mask) - exact)[real].max()
        assert np.abs(got - want).max() <= 2.0 * err
    else:
        assert ulps(got, want).max() <= 1
        assert (got == want).mean() > 0.999
    np.testing.assert_allclose(logp, want_logp, rtol=1e-12)
    value = plain.value(x)
    np.testing.assert_allclose(fast.value(x), value, rtol=0, atol=1e-12 * np.abs(value).max())


def _float64(p: JointWeights) -> JointWeights:
    """Joint-by-joint weights in float64 (the float32 values)."""
    names = ("sign", "scaled", "w1", "b1", "w2", "b2", "w3", "b3")
    return dataclasses.replace(p, **{n: getattr(p, n).astype(np.float64) for n in names})


def test_a_row_is_the_same_alone_or_in_a_batch(run: Any) -> None:
    """Each row's action, log-probability, mean and value, computed alone, equal the
    row's in a batch of 8, to the bit."""
    _kind, cfg, policy, ts = run
    fast = NumpyActor(policy.subs, policy.critic, compiled=True)
    x, which, mask, noise = inputs(cfg, ts, 8, seed=1)
    act, logp = fast.act_with_noise(x, which, mask, noise)
    mean, value = fast.mean(x, which, mask), fast.value(x)
    for i in range(8):
        row = slice(i, i + 1)
        a, lp = fast.act_with_noise(x[row], which[row], mask[row], noise[row])
        assert np.array_equal(a[0], act[i]) and lp[0] == logp[i]
        assert np.array_equal(fast.mean(x[row], which[row], mask[row])[0], mean[i])
        assert fast.value(x[row])[0] == value[i]


def test_the_means_are_the_torch_networks(run: Any) -> None:
    """The compiled means are the torch sub-policies' (float32) to their precision."""
    kind, cfg, policy, ts = run
    fast = NumpyActor(policy.subs, policy.critic, compiled=True)
    x, which, mask, _noise = inputs(cfg, ts, 64, seed=2)
    with torch.no_grad():
        want = policy.subs.mean(
            torch.from_numpy(x), torch.from_numpy(which), torch.from_numpy(mask)
        )
    got = fast.mean(x, which, mask)
    if kind == "joint":  # padded slots: 0 (as the training's joint_mean_real)
        assert np.all(got[mask == 0] == 0.0)
        got = np.where(mask > 0, got, want.numpy())
    np.testing.assert_allclose(got, want.numpy(), rtol=1e-4, atol=1e-5)


def test_a_compiled_numpy_policy_acts_as_the_compiled_rollouts(run: Any) -> None:
    """The evaluation's policy with ``compiled`` (a run trained with compiled_policy):
    the means of the compiled rollouts' actor to the bit, NumPy's float64 ones to
    rounding, each row's the same alone or in a batch; its fingerprint differs (an
    evaluation by the one is not reused for the other)."""
    from modrobot.learning.mlsh.numpy_policy import NumpyPolicy

    _kind, cfg, policy, ts = run
    fast = NumpyActor(policy.subs, policy.critic, compiled=True)
    plain = NumpyPolicy.from_hierarchy(policy)
    compiled = dataclasses.replace(plain, compiled=True)
    x, which, mask, _noise = inputs(cfg, ts, 500, seed=3)
    got = compiled.mean(x, which, mask)
    want = fast.mean(x, which, mask)
    real = mask > 0
    assert np.array_equal(got[real], want[real]) and got.dtype == np.float64
    reference = plain.mean(x, which, mask)
    scale = np.abs(reference[real]).max()
    assert np.abs(got - reference)[real].max() <= 1e-5 * scale
    for i in (0, 7):
        row = slice(i, i + 1)
        assert np.array_equal(compiled.mean(x[row], which[row], mask[row])[0], got[i])
    assert compiled.fingerprint() != plain.fingerprint()
    assert not plain.compiled and plain._kernel_args is None  # NumPy's never compiled


def test_masters_choose_as_numpy(run: Any) -> None:
    """A compiled master makes NumPy's choices from the same draws (20,000 rows), its
    log-probabilities and values to 1e-12."""
    _, cfg, policy, ts = run  # flat PPO's hierarchy too: a master of its inputs
    master = policy.new_master()
    with torch.no_grad():
        for p in master.parameters():
            p.add_(0.5 * torch.randn_like(p))
    plain, fast = NumpyMaster(master), NumpyMaster(master, compiled=True)
    x = inputs(cfg, ts, 20_000, seed=3)[0]
    want_k, want_logp = plain.choose(x, np.random.default_rng(4))
    got_k, logp = fast.choose(x, np.random.default_rng(4))
    assert np.array_equal(got_k, want_k)
    assert len(np.unique(got_k)) == cfg.k
    np.testing.assert_allclose(logp, want_logp, rtol=1e-12)
    value = plain.value(x)
    np.testing.assert_allclose(fast.value(x), value, rtol=0, atol=1e-12 * np.abs(value).max())
    rows = [fast.choose(x[i : i + 1], np.random.default_rng(i)) for i in range(8)]
    g = [np.random.default_rng(i).random(1)[0] for i in range(8)]
    batch_k, batch_logp = NumpyMaster.choose(fast, x[:8], _Draws(np.array(g)))
    for i, (k, lp) in enumerate(rows):
        assert k[0] == batch_k[i] and np.array_equal(lp[0], batch_logp[i])


KERNELS = ("mlp", "mlp_gaussian", "joint_mean", "joint_gaussian", "choose", "normalize")


def test_the_kernels_read_c_ordered_arrays(run: Any, monkeypatch: pytest.MonkeyPatch) -> None:
    """Every array the compiled actor, master and normalizer pass their kernels is
    C-ordered, as :func:`_forward_kernel.warm` compiles them: a strided one (torch's
    transposed weights) compiles a kernel of its own during the run, whose loops over a
    layer's outputs do not vectorize."""
    from modrobot.learning.mlsh import _forward_kernel

    _kind, cfg, policy, ts = run
    seen: list[tuple[str, int, tuple[int, ...]]] = []

    def spy(name: str) -> Any:
        inner = getattr(_forward_kernel, name)

        def call(*args: Any) -> Any:
            for i, a in enumerate(args):
                if isinstance(a, np.ndarray) and not a.flags.c_contiguous:
                    seen.append((name, i, a.strides))
            return inner(*args)

        return call

    for name in KERNELS:
        monkeypatch.setattr(_forward_kernel, name, spy(name))
    fast = NumpyActor(policy.subs, policy.critic, compiled=True)
    master = NumpyMaster(policy.new_master(), compiled=True)
    norm = ObsNormalizer(int(ts.layout.size)).frozen(compiled=True)
    x, which, mask, noise = inputs(cfg, ts, 8)
    fast.act_with_noise(norm(x, np.ones_like(x)), which, mask, noise)
    fast.mean(x, which, mask)
    fast.value(x)
    master.choose(x, np.random.default_rng(0))
    master.value(x)
    assert seen == []


class _Draws:
    """A generator whose ``random(n)`` returns given draws."""

    def __init__(self, u: np.ndarray) -> None:
        self.u = u

    def random(self, n: int) -> np.ndarray:
        return self.u[:n]


@pytest.mark.parametrize("clip", [10.0, "per entry"])
def test_the_compiled_normalizer_is_numpys_to_the_bit(clip: Any) -> None:
    """The compiled frozen normalizer gives the NumPy one's numbers to the bit (float32
    and float64 observations, a per-entry clip with unbounded entries, the floor)."""
    rng = np.random.default_rng(0)
    size = 12
    bound = np.where(np.arange(size) % 3 == 0, np.inf, 2.0) if clip == "per entry" else clip
    groups = np.where(np.arange(size) < 6, 0, -1)
    norm = ObsNormalizer(size, clip=bound, std_floor=0.1, floor_groups=groups)
    norm.update(rng.normal(0.0, 3.0, (500, size)), np.ones((500, size)))
    mask = (rng.random((64, size)) < 0.9).astype(np.float32)
    obs = rng.normal(0.0, 20.0, (64, size))
    fast = norm.frozen(compiled=True)
    for o in (obs, obs.astype(np.float32)):
        got, want = fast(o, mask), norm.frozen()(o, mask)
        assert got.dtype == np.float32 and np.array_equal(got, want)
        assert np.array_equal(got.view(np.int32), want.view(np.int32))


def test_the_float32_tanh_is_the_rounded_exact_one() -> None:
    """The joint-by-joint kernels' float32 ``tanh`` is float64 ``tanh`` rounded to float32
    (sign of zero and infinities included), on 200,000 values across its range."""
    import numba

    from modrobot.learning.mlsh import _forward_kernel

    tanh32 = _forward_kernel._tanh32

    @numba.njit
    def each(v: np.ndarray, out: np.ndarray) -> None:  # pragma: no cover
        for i in range(v.shape[0]):
            out[i] = tanh32(v[i])

    rng = np.random.default_rng(0)
    special = [0.0, -0.0, 1e-4, -1e-4, 1e-30, 20.0, -20.0, 1e30, np.inf, -np.inf]
    parts = [rng.normal(0.0, s, 50_000) for s in (1e-3, 1.0, 3.0)] + [special]
    v = np.concatenate([*parts, rng.uniform(-12.0, 12.0, 50_000)]).astype(np.float32)
    got = np.empty_like(v)
    each(v, got)
    want = np.tanh(v.astype(np.float64)).astype(np.float32)
    assert np.array_equal(got.view(np.int32), want.view(np.int32))
