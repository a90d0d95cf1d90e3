"""The local collector's environment slices stepped side by side on threads: the arrays of
one slice to the bit, for the example configs (standard, joint-by-joint, flat PPO) and
uneven slices, and the threads released when it closes."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest
import torch

from modrobot.learning.mlsh.policy import Hierarchy
from modrobot.learning.mlsh.train_config import TrainConfig
from modrobot.learning.rollout import collectors
from modrobot.learning.rollout.collectors import LocalCollector, local_slices
from modrobot.learning.rollout.numpy_actor import NumpyActor, NumpyMaster
from tests.conftest import EXAMPLES

CASES = {
    "mlsh": ("mlsh_scara.yaml", {}),
    "joint": ("mlsh_scara_joint.yaml", {}),
    "ppo": ("mlsh_scara.yaml", {"algorithm": "ppo"}),
}


def _config(name: str, changes: dict[str, object], num_envs: int) -> TrainConfig:
    base = TrainConfig.from_yaml(EXAMPLES / name)
    data = {**base.to_dict(), "env": {**base.env, "max_steps": 30}, **changes}
    return TrainConfig.from_dict({**data, "num_envs": num_envs, "envs_per_task": 1})


@pytest.mark.parametrize("case", list(CASES))
@pytest.mark.parametrize(
    ("slices", "compiled", "acting"),
    [(2, False, "numpy"), (3, False, "numpy"), (2, True, "numpy"), (3, True, "compiled")],
)
def test_slices_collect_one_slices_arrays_to_the_bit(
    case: str, slices: int, compiled: bool, acting: str
) -> None:
    """Every array of a collection in ``slices`` slices (5 environments: uneven slices,
    episodes that end and restart within the horizon; stepped in NumPy or, as training
    steps them, compiled) equals one slice's in NumPy, two iterations, with a normalizer
    that is not the identity and masters that differ; with the compiled policy acting
    (``compiled_policy``: the critic's values are the slices' own), one slice's of it."""
    name, changes = CASES[case]
    cfg = _config(name, changes, num_envs=5)
    one = LocalCollector(cfg, 40)
    many = LocalCollector(cfg, 40, slices=slices, compiled=compiled)
    try:
        assert [len(s) for s in many.slices] == ([3, 2] if slices == 2 else [2, 2, 1])
        torch.manual_seed(1)
        policy = Hierarchy.for_config(
            cfg, one.envs.obs_dim, one.envs.act_dim, one.envs.sets[0].layout
        )
        obs = np.random.default_rng(0).normal(size=(50, one.envs.obs_dim))
        policy.normalizer.update(obs, np.ones_like(obs))
        fast = acting == "compiled"
        actor = NumpyActor(policy.subs, policy.critic, compiled=fast)
        masters: list[NumpyMaster | None] = (
            [None] * 5
            if cfg.algorithm == "ppo"
            else [NumpyMaster(policy.new_master(), compiled=fast) for _ in range(5)]
        )
        tasks = [0, 3, 1, 2, 3]
        for iteration in (0, 7):
            want = one.collect(tasks, actor, masters, policy.normalizer, iteration)
            got = many.collect(tasks, actor, masters, policy.normalizer, iteration)
            assert got.keys() == want.keys()
            assert want["done"].any()  # 40 steps of episodes of 30: restarts inside
            for key in want:
                assert got[key].dtype == want[key].dtype, key
                assert np.array_equal(got[key], want[key]), key
    finally:
        one.close()
        many.close()


def test_closing_stops_the_slices_threads() -> None:
    cfg = _config("mlsh_scara.yaml", {"algorithm": "ppo"}, num_envs=2)
    before = set(threading.enumerate())
    collector = LocalCollector(cfg, 5, slices=2)
    envs = collector.envs
    policy = Hierarchy.for_config(cfg, envs.obs_dim, envs.act_dim, envs.sets[0].layout)
    actor = NumpyActor(policy.subs, policy.critic)
    collector.collect([0, 1], actor, [None, None], policy.normalizer, 0)
    assert any(t.name.startswith("modrobot-slice") for t in threading.enumerate())
    collector.close()
    assert set(threading.enumerate()) <= before


def test_a_failing_slice_raises_after_every_slice_ended(monkeypatch: pytest.MonkeyPatch) -> None:
    """The calling thread's slice raising: the error comes out once the other slices have
    ended (none left stepping its environments)."""
    from modrobot.learning.rollout import collectors

    cfg = _config("mlsh_scara.yaml", {"algorithm": "ppo"}, num_envs=2)
    collector = LocalCollector(cfg, 5, slices=2)
    envs = collector.envs
    policy = Hierarchy.for_config(cfg, envs.obs_dim, envs.act_dim, envs.sets[0].layout)
    actor = NumpyActor(policy.subs, policy.critic)
    real, ended = collectors.collect_slice, threading.Event()

    def flaky(vector: object, env_ids: range, *args: object, **kw: object) -> object:
        if env_ids.start == 0:
            raise RuntimeError("slice 0 failed")
        time.sleep(0.3)  # still stepping when slice 0 fails
        out = real(vector, env_ids, *args, **kw)  # type: ignore[arg-type]
        ended.set()
        return out

    monkeypatch.setattr(collectors, "collect_slice", flaky)
    try:
        with pytest.raises(RuntimeError, match="slice 0 failed"):
            collector.collect([0, 1], actor, [None, None], policy.normalizer, 0)
        assert ended.is_set()
    finally:
        collector.close()


def test_training_steps_in_two_slices_unless_joint_by_joint_in_numpy(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """``collect_slices: 0`` gives 2 slices on 2 CPUs or more to every config but those
    whose joint-by-joint sub-policies (MLSH or flat PPO) act in NumPy, 1 otherwise; a
    number given is taken."""
    ppo = _config("mlsh_scara.yaml", {"algorithm": "ppo"}, num_envs=4)
    mlsh = _config("mlsh_scara.yaml", {}, num_envs=4)
    numpy = {"compiled_policy": False}
    joint = _config("mlsh_scara_joint.yaml", numpy, num_envs=4)
    joint_ppo = _config("mlsh_scara_joint.yaml", {**numpy, "algorithm": "ppo"}, num_envs=4)
    compiled = _config("mlsh_scara_joint.yaml", {}, num_envs=4)  # the example's setting
    assert compiled.compiled_policy
    monkeypatch.setattr(collectors, "physics_threads", lambda: 2)
    configs = (ppo, mlsh, joint, joint_ppo, compiled)
    assert [local_slices(c) for c in configs] == [2, 2, 1, 1, 2]
    monkeypatch.setattr(collectors, "physics_threads", lambda: 1)
    assert [local_slices(c) for c in (ppo, mlsh, compiled)] == [1, 1, 1]
    given = _config("mlsh_scara.yaml", {"collect_slices": 3}, num_envs=4)
    assert local_slices(given) == 3


@pytest.mark.parametrize("macro", [5, 7])
def test_each_environments_noise_is_its_generators_draws_in_step_order(macro: int) -> None:
    """Flat PPO's actions (no master draws between them) are the mean plus the standard
    deviation times the environment's own generator's standard normals, step after step
    (drawn a macro period at a time; 7 does not divide the 40 steps)."""
    from modrobot.learning.rollout.numpy_actor import env_generators

    cfg = _config("mlsh_scara.yaml", {"algorithm": "ppo", "macro_duration": macro}, num_envs=3)
    collector = LocalCollector(cfg, 40)
    try:
        policy = Hierarchy.for_config(
            cfg, collector.envs.obs_dim, collector.envs.act_dim, collector.envs.sets[0].layout
        )
        actor = NumpyActor(policy.subs, policy.critic)
        out = collector.collect([0, 1, 2], actor, [None] * 3, policy.normalizer, 4)
        gens = env_generators(cfg.seed, 4, range(3))
        want = np.stack([np.stack([g.standard_normal(actor.w3.shape[2]) for g in gens])
                         for _ in range(40)])  # fmt: skip
        zero = np.zeros((40, 3), dtype=np.int64)
        mu = np.stack([actor.mean(out["x"][t], zero[t]) for t in range(40)])
        std = np.exp(actor.log_std[0])
        real = out["amask"][None] > 0
        got = (out["act"] - mu) / std
        assert np.abs(np.where(real, got - want, 0.0)).max() < 1e-4
    finally:
        collector.close()
