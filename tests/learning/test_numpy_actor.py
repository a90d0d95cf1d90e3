"""The rollout's NumPy shortcuts give the numbers of the plain computations, to the bit."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
import torch

from modrobot.learning.mlsh import forward
from modrobot.learning.mlsh.policy import Hierarchy
from modrobot.learning.mlsh.train_config import TrainConfig
from modrobot.learning.rollout.collectors import make_taskset_factory
from modrobot.learning.rollout.numpy_actor import NumpyActor
from tests.conftest import EXAMPLES


class _TwoCalls(forward._Numpy):
    """NumPy's namespace with the two branches of the odd part computed one by one."""

    @staticmethod
    def odd(f: Any, x: Any, flipped: Any, *rows: Any) -> Any:
        return f(x, *rows) - f(flipped, *rows)


@pytest.fixture(scope="module")
def joint_policy() -> tuple[TrainConfig, Hierarchy, Any]:
    cfg = TrainConfig.from_yaml(EXAMPLES / "mlsh_scara_joint.yaml")
    ts = make_taskset_factory(cfg)()
    torch.manual_seed(0)
    policy = Hierarchy.for_config(cfg, int(ts.layout.size), ts.max_dof, ts.layout)
    with torch.no_grad():  # weights away from their initialisation
        for p in policy.subs.parameters():
            p.add_(0.3 * torch.randn_like(p))
    return cfg, policy, ts


@pytest.mark.parametrize("batch", [1, 2, 7, 8, 16, 80, 333])
def test_the_stacked_branches_give_two_calls_numbers(joint_policy: Any, batch: int) -> None:
    """NumPy's joint-by-joint mean with both branches stacked into one call equals the
    two calls it replaces, to the bit, for any batch size, with and without a mask."""
    cfg, policy, ts = joint_policy
    weights = NumpyActor(policy.subs, policy.critic).joint
    rng = np.random.default_rng(batch)
    obs = rng.normal(0.0, 2.0, (batch, int(ts.layout.size))).astype(np.float32)
    which = rng.integers(0, cfg.k, batch)
    mask = (rng.random((batch, ts.max_dof)) < 0.8).astype(np.float32)
    for m in (mask, None):
        got = forward.joint_mean(forward.NUMPY, weights, obs, which, m)
        want = forward.joint_mean(_TwoCalls(), weights, obs, which, m)
        assert got.dtype == want.dtype and np.array_equal(got, want)


def test_a_frozen_normalizer_normalizes_as_the_normalizer(joint_policy: Any) -> None:
    """The rollout's frozen normalizer (standard deviations computed once, the floor
    included) gives the normalizer's own numbers to the bit, and keeps the statistics of
    when it was frozen."""
    _cfg, policy, ts = joint_policy
    norm = policy.normalizer
    rng = np.random.default_rng(0)
    size = int(ts.layout.size)
    mask = (rng.random((64, size)) < 0.9).astype(np.float32)
    norm.update(rng.normal(0.0, 3.0, (500, size)), np.ones((500, size)))
    obs = rng.normal(0.0, 5.0, (64, size))
    frozen = norm.frozen()
    assert np.array_equal(frozen(obs, mask), norm(obs, mask))
    before = norm(obs, mask)
    norm.update(rng.normal(1.0, 0.5, (500, size)), np.ones((500, size)))
    assert np.array_equal(frozen(obs, mask), before)
    assert not np.array_equal(norm(obs, mask), before)
