"""Batched stepping (ReachBatch, TaskSetBatch, TaskVector): whole rollouts equal those of
ReachTask.step / TaskSet.step on each environment, bit for bit, on every example."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import mujoco
import numpy as np
import pytest
import torch

from modrobot.errors import LearningError
from modrobot.learning import Perturbation, ReachTask
from modrobot.learning.envs.reach_batch import ReachBatch, available
from modrobot.learning.mlsh.policy import Hierarchy
from modrobot.learning.mlsh.train_config import TrainConfig
from modrobot.learning.rollout.collectors import make_taskset_factory
from modrobot.learning.rollout.numpy_actor import NumpyActor, NumpyMaster, TaskVector, collect
from tests.conftest import EXAMPLES, ROBOT_EXAMPLES

pytestmark = pytest.mark.skipif(not available(), reason="needs mujoco.batch (MuJoCo 4.1)")

MAX_STEPS = 12
"""Episode length here; rollouts run 2.5 episodes, so every environment resets mid-way."""
NUM_ENVS = 5
TRAIN_CONFIGS = sorted(EXAMPLES.glob("mlsh_*.yaml"))
TASK_FILES = sorted((EXAMPLES / "tasks").glob("*.yaml"))


def run_config(base: Path, **changes: Any) -> TrainConfig:
    """``base`` with 5 environments of one task each and short episodes."""
    cfg = TrainConfig.from_yaml(base)
    data = {**cfg.to_dict(), "num_envs": NUM_ENVS, "envs_per_task": 1, **changes}
    data["env"] = {**dict(data.get("env") or {}), "max_steps": MAX_STEPS}
    return TrainConfig.from_dict(data)


def rollouts(cfg: TrainConfig, **vector: Any) -> list[dict[str, np.ndarray]]:
    """Two iterations of ``collect`` (the tasks shifted between them, so that the batches
    regroup), on a TaskVector built with ``vector``."""
    envs = TaskVector(make_taskset_factory(cfg), cfg.num_envs, **vector)
    torch.manual_seed(0)
    first = envs.sets[0]
    policy = Hierarchy.for_config(cfg, envs.obs_dim, envs.act_dim, first.layout)
    actor = NumpyActor(policy.subs, policy.critic)
    masters = [NumpyMaster(policy.new_master()) for _ in range(cfg.num_envs)]
    out = []
    for iteration in range(2):
        tasks = [(i + 3 * iteration) % len(first.tasks) for i in range(cfg.num_envs)]
        out.append(
            collect(
                envs,
                tasks,
                range(cfg.num_envs),
                actor,
                masters,
                policy.normalizer,
                seed=cfg.seed,
                iteration=iteration,
                horizon=2 * MAX_STEPS + MAX_STEPS // 2,
                macro=cfg.macro_duration,
                k=cfg.k,
                random_subpolicy=cfg.random_subpolicy,
            )
        )
    envs.close()
    return out


def assert_bitwise(got: list[dict[str, np.ndarray]], want: list[dict[str, np.ndarray]]) -> None:
    for g, w in zip(got, want, strict=True):
        assert g.keys() == w.keys()
        for key in w:
            assert g[key].dtype == w[key].dtype and g[key].shape == w[key].shape, key
            assert np.array_equal(g[key], w[key]), key


def check(cfg: TrainConfig) -> None:
    per_env = rollouts(cfg, batched=False)
    batched = rollouts(cfg, threads=2)
    assert_bitwise(batched, per_env)
    assert np.all(per_env[0]["done"].sum(0) >= 2)  # resets mid-rollout were compared


@pytest.mark.parametrize("path", TRAIN_CONFIGS, ids=lambda p: p.stem)
def test_training_configs_roll_out_as_per_env(path: Path) -> None:
    """Every example training config: observations (with the joint features where the
    config asks for them), actions, rewards, episode ends, master decisions and final
    distances of whole rollouts equal the per-environment path's, to the bit."""
    check(run_config(path))


@pytest.mark.parametrize("features", [False, True], ids=["plain", "joint_features"])
@pytest.mark.parametrize("path", TASK_FILES, ids=lambda p: p.stem)
def test_task_files_roll_out_as_per_env(path: Path, features: bool) -> None:
    """Every example task set, with and without joint features; the perturbation model
    (scara_paper_robust: gains, damping, masses, observation noise, latency) included."""
    sharing = "joint" if features else "residual"
    cfg = run_config(EXAMPLES / "mlsh_scara.yaml", tasks=str(path), sharing=sharing)
    cfg = TrainConfig.from_dict({**cfg.to_dict(), "env": {**cfg.env, "joint_features": features}})
    check(cfg)


def test_joint_frames_roll_out_as_per_env() -> None:
    """The paper's tasks with env.joint_frames and the joint-by-joint sub-policies that
    read them: whole rollouts as the per-env path's (the spatial arms' frames: the
    robot test above)."""
    cfg = run_config(EXAMPLES / "mlsh_scara_joint.yaml")
    check(TrainConfig.from_dict({**cfg.to_dict(), "env": {**cfg.env, "joint_frames": True}}))


def twins(
    path: Path, seeds: list[int], frames: bool = False
) -> tuple[list[ReachTask], list[ReachTask]]:
    """Two identical sets of perturbed tasks with joint features (in joint frames with
    ``frames``), reset alike."""
    config = {"joint_features": True, "joint_frames": frames, "max_steps": MAX_STEPS}
    made = []
    for _ in range(2):
        tasks = [ReachTask(path, config=config, perturbation=Perturbation()) for _ in seeds]
        for t, s in zip(tasks, seeds, strict=True):
            t.reset(seed=s)
        made.append(tasks)
    return made[0], made[1]


def recording(obj: Any, method: str) -> list[np.ndarray]:
    """The values ``obj.method`` returns from now on, in a list."""
    seen: list[np.ndarray] = []
    inner = getattr(obj, method)

    def wrapper(*args: Any) -> np.ndarray:
        seen.append(inner(*args))
        return seen[-1]

    setattr(obj, method, wrapper)
    return seen


@pytest.mark.parametrize("path", ROBOT_EXAMPLES, ids=lambda p: p.stem)
def test_reach_batch_steps_every_robot_as_reach_task(path: Path) -> None:
    """Every example robot, perturbed, with joint features (every other robot with them
    in joint frames, env.joint_frames): ReachBatch.step gives what ReachTask.step gives
    each task, through resets: the float64 measurements before the float32 observation
    (end-effector velocity, Jacobian columns, their products, the joint frames, the
    noise), the MuJoCo state, the servo targets, rewards and episode ends, to the bit;
    after store() the tasks continue on their own exactly as their twins do."""
    seeds = [0, 1, 2]
    alone, batched = twins(path, seeds, frames=ROBOT_EXAMPLES.index(path) % 2 == 0)
    batch = ReachBatch(batched, threads=2)
    for i in range(len(seeds)):
        batch.load(i)
    measured = recording(batch, "_measure")
    singles = [recording(t, "_measure") for t in alone]
    state = np.empty_like(batch._rows[0])
    rng = np.random.default_rng(0)
    for step in range(2 * MAX_STEPS):
        actions = rng.uniform(-1.3, 1.3, (len(seeds), batch.dof))
        obs, reward, term, trunc, dist = batch.step(actions)
        for i, task in enumerate(alone):
            o, r, te, tr, info = task.step(actions[i])
            assert np.array_equal(measured[-1][i], singles[i][-1]), (step, i)
            assert np.array_equal(obs[i], o), (step, i)
            assert (reward[i], term[i], trunc[i], dist[i]) == (r, te, tr, info["distance"])
            mujoco.mj_getState(task.model, task.data, state, mujoco.mjtState.mjSTATE_INTEGRATION)
            assert np.array_equal(batch._rows[i], state), (step, i)
            assert np.array_equal(batch.ctrl[i], task._ctrl), (step, i)
        if step == 5:  # one task starts a new episode mid-way, as TaskVector does
            alone[1].reset(seed=9)
            batched[1].reset(seed=9)
            batch.load(1)
        for j in np.flatnonzero(trunc).tolist():
            alone[j].reset(seed=step)
            batched[j].reset(seed=step)
            batch.load(j)
    for i in range(len(seeds)):
        batch.store(i)
    for _ in range(3):
        a = rng.uniform(-1, 1, batch.dof)
        for x, y in zip(alone, batched, strict=True):
            assert np.array_equal(x.step(a)[0], y.step(a)[0])
    batch.close()


@pytest.mark.parametrize("path", ROBOT_EXAMPLES[:2], ids=lambda p: p.stem)
def test_a_step_without_outcomes_observes_as_one_with_them(path: Path) -> None:
    """ReachBatch.step(outcomes=False), an evaluation's: the observations, the state and
    the episode ends at the horizon of a full step, to the bit (the observation noise
    drawn alike), without rewards and distances (NaN) or successes."""
    seeds = [0, 1, 2]
    full, bare = (ReachBatch(twins(path, seeds)[1], threads=2) for _ in range(2))
    for batch in (full, bare):
        for i in range(len(seeds)):
            batch.load(i)
    rng = np.random.default_rng(3)
    for _ in range(MAX_STEPS + 2):
        actions = rng.uniform(-1.3, 1.3, (len(seeds), full.dof))
        obs, _, _, trunc, _ = full.step(actions)
        o, reward, term, tr, dist = bare.step(actions, outcomes=False)
        assert np.array_equal(obs, o) and np.array_equal(trunc, tr)
        assert np.array_equal(full._rows, bare._rows)
        assert np.isnan(reward).all() and np.isnan(dist).all() and not term.any()
    full.close()
    bare.close()


def test_one_batch_holds_one_robot() -> None:
    """Tasks of different robots (other model sizes) cannot share a batch."""
    three = ReachTask(EXAMPLES / "scara_3dof.yaml")
    four = ReachTask(EXAMPLES / "scara_4dof.yaml")
    assert ReachBatch.key(three) != ReachBatch.key(four)
    with pytest.raises(LearningError, match="one robot"):
        ReachBatch([three, four])


def test_sync_hands_the_sets_back() -> None:
    """After TaskVector.sync the sets step on their own as an unbatched vector's do, and
    the batches then continue from where the sets went."""
    cfg = run_config(EXAMPLES / "mlsh_scara_joint.yaml")
    factory = make_taskset_factory(cfg)
    a = TaskVector(factory, 3, batched=False)
    b = TaskVector(factory, 3)
    assert b.batch is not None
    a.reset([0, 2, 3], seed=4)
    b.reset([0, 2, 3], seed=4)
    rng = np.random.default_rng(1)
    for _ in range(MAX_STEPS // 2):
        actions = rng.uniform(-1, 1, (3, a.act_dim)).astype(np.float32)
        for x, y in zip(a.step(actions), b.step(actions), strict=True):
            assert np.array_equal(x, y)
    b.sync()
    actions = rng.uniform(-1, 1, (3, a.act_dim)).astype(np.float32)
    for i in range(3):
        assert np.array_equal(a.sets[i].step(actions[i])[0], b.sets[i].step(actions[i])[0])
    for _ in range(MAX_STEPS):  # the batch takes in the steps the sets took alone
        actions = rng.uniform(-1, 1, (3, a.act_dim)).astype(np.float32)
        for x, y in zip(a.step(actions), b.step(actions), strict=True):
            assert np.array_equal(x, y)
    b.close()


def test_without_mujoco_batch_every_set_steps_itself(monkeypatch: pytest.MonkeyPatch) -> None:
    """A MuJoCo without mujoco.batch: TaskVector steps each set itself, and a ReachBatch
    says which MuJoCo it needs."""
    from modrobot.learning.envs import reach_batch
    from modrobot.learning.rollout import numpy_actor

    monkeypatch.setattr(reach_batch, "available", lambda: False)
    monkeypatch.setattr(numpy_actor, "available", lambda: False)
    cfg = run_config(EXAMPLES / "mlsh_scara.yaml")
    envs = TaskVector(make_taskset_factory(cfg), 2)
    assert envs.batch is None
    envs.reset([0, 1], seed=0)
    assert envs.step(np.zeros((2, envs.act_dim), dtype=np.float32))[0].shape == (2, envs.obs_dim)
    with pytest.raises(LearningError, match=r"mujoco\.batch \(MuJoCo 4\.1"):
        ReachBatch([envs.sets[0].tasks[0]])


def test_mujoco_threads_come_from_the_environment(monkeypatch: pytest.MonkeyPatch) -> None:
    """MODROBOT_MUJOCO_THREADS sets a local collector's MuJoCo threads; junk is an error."""
    from modrobot.learning.rollout.collectors import THREADS_VARIABLE, physics_threads

    monkeypatch.setenv(THREADS_VARIABLE, "3")
    assert physics_threads() == 3
    for junk in ("0", "-1", "two"):
        monkeypatch.setenv(THREADS_VARIABLE, junk)
        with pytest.raises(LearningError, match=THREADS_VARIABLE):
            physics_threads()
    monkeypatch.delenv(THREADS_VARIABLE)
    assert physics_threads() >= 1
