"""Whole episodes in one compiled call per robot (rollout/episodes.py): the arrays of the
period-by-period loop and of each environment stepping itself, to the bit."""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import torch

from modrobot.learning.envs.reach_batch import available
from modrobot.learning.mlsh.policy import Hierarchy
from modrobot.learning.mlsh.train_config import TrainConfig
from modrobot.learning.mlsh.trainer import Trainer
from modrobot.learning.rollout import _native, episodes
from modrobot.learning.rollout._episode_kernel import inverse3
from modrobot.learning.rollout.collectors import make_taskset_factory
from modrobot.learning.rollout.numpy_actor import NumpyActor, NumpyMaster, TaskVector, collect
from tests.conftest import EXAMPLES
from tests.learning.test_reach_batch import MAX_STEPS, assert_bitwise, run_config

pytestmark = pytest.mark.skipif(not available(), reason="needs mujoco.batch (MuJoCo 4.1)")

TRAIN_CONFIGS = [*sorted(EXAMPLES.glob("mlsh_*.yaml")), EXAMPLES / "ppo_hebi.yaml"]
# MAX_STEPS (12) is the episode length and the horizon here: a last master period of 2
# steps (macro 5)


class Spy:
    """Counts the calls of :func:`episodes.run_episodes`."""

    def __init__(self, monkeypatch: pytest.MonkeyPatch) -> None:
        self.calls = 0
        inner = episodes.run_episodes

        def counted(*args: Any, **kw: Any) -> None:
            self.calls += 1
            inner(*args, **kw)

        monkeypatch.setattr(episodes, "run_episodes", counted)


def rollouts(
    cfg: TrainConfig, whole: bool = True, masters: str = "each", **vector: Any
) -> list[dict[str, np.ndarray]]:
    """Three iterations of ``collect`` with the compiled policy (the tasks shifted
    between them, so that the batches regroup), on a TaskVector built with ``vector``;
    ``masters``: one each, none (flat PPO), or every other environment's."""
    envs = TaskVector(make_taskset_factory(cfg), cfg.num_envs, **vector)
    torch.manual_seed(0)
    first = envs.sets[0]
    policy = Hierarchy.for_config(cfg, envs.obs_dim, envs.act_dim, first.layout)
    # statistics that are not the identity, as after some iterations
    rng = np.random.default_rng(1)
    policy.normalizer.mean = rng.normal(0.0, 0.1, envs.obs_dim)
    policy.normalizer.var = rng.uniform(0.5, 2.0, envs.obs_dim)
    actor = NumpyActor(policy.subs, policy.critic, compiled=True)
    made = [NumpyMaster(policy.new_master(), compiled=True) for _ in range(cfg.num_envs)]
    chosen: list[NumpyMaster | None] = {  # type: ignore[assignment]
        "each": list(made),
        "none": [None] * cfg.num_envs,
        "some": [m if i % 2 else None for i, m in enumerate(made)],
    }[masters]
    out = []
    for iteration in range(3):
        tasks = [(i + 3 * iteration) % len(first.tasks) for i in range(cfg.num_envs)]
        out.append(
            collect(
                envs, tasks, range(cfg.num_envs), actor, chosen, policy.normalizer,
                seed=cfg.seed, iteration=iteration, horizon=MAX_STEPS,
                macro=cfg.macro_duration, k=cfg.k, random_subpolicy=0.3,
                whole_episodes=whole,
            )
        )  # fmt: skip
    envs.close()
    return out


@pytest.mark.parametrize("path", TRAIN_CONFIGS, ids=lambda p: p.stem)
def test_whole_episodes_are_the_loops_and_each_environments(
    path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Every example training config, MLSH and flat PPO (with the joint features and the
    damped least-squares step where it asks for them): observations, actions, log-probabilities,
    values, rewards, episode ends, master decisions (with random sub-policies), the
    bootstrap arrays and the final distances of whole episodes equal those of the loop
    over the batches and of each environment stepping itself, to the bit; the sets end
    as the loop leaves them (the next iterations equal too)."""
    cfg = run_config(path)
    per_env = rollouts(cfg, batched=False)
    loop = rollouts(cfg, whole=False, threads=2, compiled=True)
    spy = Spy(monkeypatch)
    whole = rollouts(cfg, threads=1, compiled=True)
    assert spy.calls == 3
    assert_bitwise(whole, loop)
    assert_bitwise(whole, per_env)
    assert np.all(whole[0]["done"][-1]) and not np.any(whole[0]["done"][:-1])
    if cfg.k > 1:  # masters chose, some at random
        assert len(np.unique(whole[0]["m_k"])) > 1


@pytest.mark.parametrize("masters", ["none", "some"])
def test_whole_episodes_without_masters(masters: str, monkeypatch: pytest.MonkeyPatch) -> None:
    """Flat PPO (no master: sub-policy 0 acts) and environments of which only some have a
    master: the loop's arrays."""
    cfg = run_config(EXAMPLES / "mlsh_scara_joint.yaml")
    loop = rollouts(cfg, whole=False, masters=masters, threads=1, compiled=True)
    spy = Spy(monkeypatch)
    whole = rollouts(cfg, masters=masters, threads=1, compiled=True)
    assert spy.calls == 3
    assert_bitwise(whole, loop)
    if masters == "none":
        assert not np.any(whole[0]["which"]) and not np.any(whole[0]["last_mvalue"])


def test_joint_frames_whole_episodes() -> None:
    """The joint features in joint frames: the loop's arrays."""
    cfg = run_config(EXAMPLES / "mlsh_scara_joint.yaml")
    cfg = TrainConfig.from_dict({**cfg.to_dict(), "env": {**cfg.env, "joint_frames": True}})
    assert_bitwise(rollouts(cfg, threads=1, compiled=True), rollouts(cfg, batched=False))


def test_perturbed_robots_without_noise_run_whole_episodes(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The perturbation model without observation noise (each environment's own gains,
    damping and masses, redrawn at every reset, and a step of latency): whole episodes
    on each environment's own model give each environment's own stepping, to the bit."""
    import yaml

    source = EXAMPLES / "tasks" / "scara_paper_robust.yaml"
    data = yaml.safe_load(source.read_text())
    data["perturbation"] = {"obs_noise": 0.0}
    for task in data["tasks"]:
        task["robot"] = str((source.parent / task["robot"]).resolve())
    tasks = tmp_path / "robust_quiet.yaml"
    tasks.write_text(yaml.safe_dump(data))
    cfg = run_config(EXAMPLES / "mlsh_scara_joint.yaml", tasks=str(tasks))
    spy = Spy(monkeypatch)
    whole = rollouts(cfg, threads=1, compiled=True)
    assert spy.calls == 3
    assert_bitwise(whole, rollouts(cfg, batched=False))


@pytest.mark.parametrize(
    "change",
    [
        {"tasks": str(EXAMPLES / "tasks" / "scara_paper_robust.yaml")},  # observation noise
        {"env": {"terminate_on_success": True}},  # episodes that end before the horizon
        {"env": {"observe_targets": True}},
        {"threads": 2},  # a batch of 2 MuJoCo threads: the kernel would step it on one
    ],
    ids=["noise", "termination", "observe_targets", "threads"],
)
def test_what_needs_python_steps_period_by_period(
    change: dict[str, Any], monkeypatch: pytest.MonkeyPatch
) -> None:
    """Noise drawn by the tasks' own generators, episodes that may end early, the
    observation at the servo targets and batches of several MuJoCo threads are not run
    whole: the loop runs them (and gives each environment's arrays)."""
    cfg = run_config(EXAMPLES / "mlsh_scara_joint.yaml")
    env = {**cfg.env, **change.get("env", {})}
    top = {k: v for k, v in change.items() if k not in ("env", "threads")}
    cfg = TrainConfig.from_dict({**cfg.to_dict(), **top, "env": env})
    spy = Spy(monkeypatch)
    got = rollouts(cfg, threads=change.get("threads", 1), compiled=True)
    assert spy.calls == 0
    assert_bitwise(got, rollouts(cfg, batched=False))


def test_the_kernels_inverse_is_numpys() -> None:
    """LAPACK's ``dgesv`` as the kernel calls it gives ``np.linalg.inv``'s numbers on
    damped Gram matrices, ill-conditioned ones included, and reports a singular one."""
    found = _native.functions()
    assert found is not None  # this machine's MuJoCo and NumPy wheels
    rng = np.random.default_rng(7)
    columns = rng.normal(size=(500, 3, 3)) * 10.0 ** rng.uniform(-4, 1, (500, 1, 1))
    columns[::3, 2] = 0.0
    damping = np.eye(3) * 10.0 ** rng.uniform(-8, -2, (500, 1, 1))
    gram = columns @ columns.transpose(0, 2, 1) + damping
    got = np.empty_like(gram)
    work: tuple[np.ndarray, ...] = (np.empty(9), np.empty(9), np.empty(3, found.lapack_int))
    sizes: np.ndarray = np.zeros(5, dtype=found.lapack_int)
    for i in range(len(gram)):
        assert inverse3(found.addresses[-1], gram[i], got[i], work[0], work[1], work[2], sizes) == 0
    assert np.array_equal(got, np.linalg.inv(gram))
    assert (
        inverse3(found.addresses[-1], np.zeros((3, 3)), got[0], work[0], work[1], work[2], sizes)
        > 0
    )


def test_training_is_the_same_with_whole_episodes(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """``modrobot train examples/mlsh_scara_joint.yaml`` (its compiled policy, in 2
    slices), 4 iterations with an evaluation every 2: the same metrics rows, weights and
    optimizer moments with the whole episodes as period by period."""
    base = TrainConfig.from_yaml(EXAMPLES / "mlsh_scara_joint.yaml")
    cfg = TrainConfig.from_dict(
        {**base.to_dict(), "total_steps": 4 * 1600, "eval_every": 2, "max_minutes": 0.0}
    )
    runs = []
    for whole in (False, True):
        if not whole:
            monkeypatch.setattr(episodes, "supported", lambda *args: False)
            monkeypatch.setattr(episodes, "evaluation_supported", lambda *args: False)
        else:
            monkeypatch.undo()
        spy = Spy(monkeypatch)
        Trainer(cfg, tmp_path / str(whole), progress=False).train()
        assert (spy.calls > 0) == whole
        with (tmp_path / str(whole) / "metrics.csv").open() as f:
            rows = [
                {k: v for k, v in r.items() if k not in ("wall_s", "steps_per_s")}
                for r in csv.DictReader(f)
            ]
        state = torch.load(tmp_path / str(whole) / "checkpoint.pt", weights_only=False)
        runs.append((rows, state))
    (rows_a, state_a), (rows_b, state_b) = runs
    assert rows_a == rows_b and len(rows_a) == 4
    assert_tree_equal(state_a["policy"], state_b["policy"])
    assert_tree_equal(state_a["sub_opt"], state_b["sub_opt"])


def assert_tree_equal(a: Any, b: Any) -> None:
    if isinstance(a, dict):
        assert a.keys() == b.keys()
        for k in a:
            assert_tree_equal(a[k], b[k])
    elif isinstance(a, (list, tuple)):
        assert len(a) == len(b)
        for x, y in zip(a, b, strict=True):
            assert_tree_equal(x, y)
    elif isinstance(a, torch.Tensor):
        assert torch.equal(a, b)
    elif isinstance(a, np.ndarray):
        assert np.array_equal(a, b)
    else:
        assert a == b


def test_warming_loads_the_kernel_a_training_calls(tmp_path: Path) -> None:
    """``warm_kernels(policy=True)`` (before a compiled run's first iteration, and in every
    Ray worker) loads the one specialization of each whole-episode kernel a run calls: a
    training's collection and evaluation after it compile no other."""
    import subprocess
    import sys

    code = f"""
from pathlib import Path
from modrobot.learning.mlsh.train_config import TrainConfig
from modrobot.learning.mlsh.trainer import Trainer
from modrobot.learning.rollout import _episode_kernel
from modrobot.learning.rollout.collectors import warm_kernels
warm_kernels(policy=True)
kernels = (_episode_kernel.episodes, _episode_kernel.deterministic)
assert [len(k.signatures) for k in kernels] == [1, 1]
base = TrainConfig.from_yaml({str(EXAMPLES / "mlsh_scara_joint.yaml")!r})
cfg = TrainConfig.from_dict({{**base.to_dict(), "total_steps": 1600, "eval_every": 1}})
Trainer(cfg, Path({str(tmp_path / "run")!r}), progress=False).train()
print(*[len(k.signatures) for k in kernels])
"""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["1", "1"]


def evaluations(
    policy: Any,
    ts: Any,
    episodes_per_task: int,
    whole: bool,
    monkeypatch: pytest.MonkeyPatch,
    **kw: Any,
) -> tuple[Any, int]:
    """An evaluation of ``policy`` (compiled means) on ``ts`` at two seeds, with the
    whole periods or period by period, and how often the whole periods ran."""
    from modrobot.learning.results.evaluate import Evaluator

    calls = [0]
    inner = episodes.run_evaluation

    def counted(*args: Any, **kwargs: Any) -> None:
        calls[0] += 1
        inner(*args, **kwargs)

    with monkeypatch.context() as m:
        m.setattr(episodes, "run_evaluation", counted)
        if not whole:
            m.setattr(episodes, "evaluation_supported", lambda *args: False)
        # one MuJoCo thread a slice (a batch of more steps period by period)
        threads = 2 if kw.get("slices", 1) == 2 else 1
        ev = Evaluator(ts, episodes_per_task, compiled=True, threads=threads, **kw)
        results = [ev.run(policy, seed=seed) for seed in (3, 8)]
        ev.close()
    return results, calls[0]


def assert_same_episodes(got: Any, want: Any) -> None:
    for a, b in zip(got, want, strict=True):
        assert a.episodes.keys() == b.episodes.keys()
        for name in a.episodes:
            for x, y in zip(a.episodes[name], b.episodes[name], strict=True):
                assert np.array_equal(x.ee, y.ee) and np.array_equal(x.subpolicies, y.subpolicies)
                assert x.final_distance == y.final_distance


@pytest.mark.parametrize("config", ["pretrained", "mlsh_scara_joint.yaml", "ppo"])
@pytest.mark.parametrize("slices", [1, 2])
def test_evaluations_run_whole_periods_as_the_loop(
    config: str, slices: int, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Training's evaluations (the compiled means, the masters choosing in NumPy at each
    macro step, the periods between in one compiled call per batch): every episode's end
    effector positions, sub-policies and final distance are the loop's and each
    environment's own stepping's, to the bit, for the pretrained run (standard MLSH), a
    joint-by-joint policy and flat PPO, in one slice and in two."""
    from dataclasses import replace

    from modrobot.learning.envs import reach_batch
    from modrobot.learning.mlsh.numpy_policy import NumpyPolicy
    from modrobot.learning.results.report import load_run_numpy, taskset_of

    if config == "pretrained":
        cfg, policy, _ = load_run_numpy(EXAMPLES / "pretrained")
    else:
        name = "mlsh_scara.yaml" if config == "ppo" else config
        cfg = TrainConfig.from_yaml(EXAMPLES / name)
        if config == "ppo":
            cfg = TrainConfig.from_dict({**cfg.to_dict(), "algorithm": "ppo"})
        ts = taskset_of(cfg)
        torch.manual_seed(1)
        hierarchy = Hierarchy.for_config(cfg, ts.layout.size, ts.max_dof, ts.layout)
        masters = (
            {t: hierarchy.new_master() for t in ts.task_names} if cfg.algorithm == "mlsh" else {}
        )
        policy = NumpyPolicy.from_hierarchy(hierarchy, masters)
    policy = replace(policy, compiled=True)
    ts = taskset_of(cfg)
    whole, calls = evaluations(policy, ts, 3, True, monkeypatch, slices=slices)
    assert calls == 2 * slices
    loop, none = evaluations(policy, ts, 3, False, monkeypatch, slices=slices)
    assert none == 0
    assert_same_episodes(whole, loop)
    with monkeypatch.context() as m:  # every environment stepping itself
        m.setattr(reach_batch, "available", lambda: False)
        alone, _ = evaluations(policy, ts, 3, True, monkeypatch)
    assert_same_episodes(whole, alone)
    if cfg.algorithm == "mlsh":
        assert (
            len(
                {
                    int(k)
                    for r in whole
                    for e in r.episodes.values()
                    for x in e
                    for k in x.subpolicies
                }
            )
            > 1
        )


def test_an_unseen_rule_evaluates_period_by_period(monkeypatch: pytest.MonkeyPatch) -> None:
    """Tasks no master acts on: under the rule ``ik`` (which reads the observation and
    the joints' step sizes at each macro step, in NumPy) the loop evaluates them; under
    ``first`` (sub-policy 0 throughout) the whole periods do."""
    from dataclasses import replace

    from modrobot.learning.mlsh.numpy_policy import NumpyPolicy
    from modrobot.learning.results.report import taskset_of

    cfg = TrainConfig.from_yaml(EXAMPLES / "mlsh_scara_joint.yaml")
    ts = taskset_of(cfg)
    torch.manual_seed(1)
    hierarchy = Hierarchy.for_config(cfg, ts.layout.size, ts.max_dof, ts.layout)
    policy = replace(NumpyPolicy.from_hierarchy(hierarchy, {}), compiled=True)
    _, calls = evaluations(policy.with_unseen("ik", ts.layout), ts, 1, True, monkeypatch)
    assert calls == 0
    _, calls = evaluations(policy.with_unseen("first", ts.layout), ts, 1, True, monkeypatch)
    assert calls == 2
