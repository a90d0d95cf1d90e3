"""The compiled step (ReachBatch / TaskSetBatch / TaskVector ``compiled=True``): whole
rollouts equal the NumPy batch path's, bit for bit, on every example."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
import torch

from modrobot.learning import Perturbation, ReachTask
from modrobot.learning.envs.reach_batch import ReachBatch, available
from modrobot.learning.envs.taskset_batch import TaskSetBatch
from modrobot.learning.mlsh.policy import Hierarchy
from modrobot.learning.mlsh.train_config import TrainConfig
from modrobot.learning.rollout.collectors import make_taskset_factory
from modrobot.learning.rollout.numpy_actor import NumpyActor, NumpyMaster, TaskVector, collect
from tests.conftest import EXAMPLES, ROBOT_EXAMPLES
from tests.learning.test_reach_batch import (
    MAX_STEPS,
    TASK_FILES,
    TRAIN_CONFIGS,
    assert_bitwise,
    run_config,
)
from tests.learning.test_reach_batch import check as check_per_env

pytestmark = pytest.mark.skipif(not available(), reason="needs mujoco.batch (MuJoCo 4.1)")


def check(cfg: TrainConfig) -> None:
    """Two iterations of ``collect`` (the tasks shifted between them, so that the batches
    regroup) on the NumPy batch path, then on the compiled path over the same task sets
    (``collect`` resets them alike, seeded) and policy: equal arrays."""
    envs = TaskVector(make_taskset_factory(cfg), cfg.num_envs, threads=2)
    torch.manual_seed(0)
    first = envs.sets[0]
    policy = Hierarchy.for_config(cfg, envs.obs_dim, envs.act_dim, first.layout)
    actor = NumpyActor(policy.subs, policy.critic)
    masters = [NumpyMaster(policy.new_master())] * cfg.num_envs
    runs = []
    for compiled in (False, True):
        envs.batch = TaskSetBatch(envs.sets, threads=2, compiled=compiled)
        out = []
        for iteration in range(2):
            tasks = [(i + 3 * iteration) % len(first.tasks) for i in range(cfg.num_envs)]
            got = collect(
                envs, tasks, range(cfg.num_envs), actor, masters, policy.normalizer,
                seed=cfg.seed, iteration=iteration, horizon=2 * MAX_STEPS + MAX_STEPS // 2,
                macro=cfg.macro_duration, k=cfg.k, random_subpolicy=cfg.random_subpolicy,
            )  # fmt: skip
            out.append(got)
        envs.close()
        runs.append(out)
    assert_bitwise(runs[1], runs[0])
    assert np.all(runs[0][0]["done"].sum(0) >= 2)  # resets mid-rollout were compared


def check_perturbed_joint_config(**env: Any) -> None:
    """The joint-by-joint config on the paper's tasks under the whole perturbation model,
    with ``env`` changes: whole rollouts of the per-env path, the NumPy batch path and the
    compiled one, to the bit."""
    cfg = run_config(
        EXAMPLES / "mlsh_scara_joint.yaml", tasks=str(EXAMPLES / "tasks/scara_paper_robust.yaml")
    )
    cfg = TrainConfig.from_dict({**cfg.to_dict(), "env": {**cfg.env, **env}})
    check_per_env(cfg)
    check(cfg)


def test_relative_actions_roll_out_as_per_env_and_numpy() -> None:
    """``action_mode: relative`` under the whole perturbation model (its latency holds
    targets set from older positions) with joint features in joint frames: whole
    rollouts of the per-env path, the NumPy batch path and the compiled one, to the
    bit."""
    check_perturbed_joint_config(joint_frames=True, action_mode="relative")


@pytest.mark.parametrize("frames", [False, True], ids=["world", "joint_frames"])
def test_observed_targets_roll_out_as_per_env_and_numpy(frames: bool) -> None:
    """``observe_targets`` (the error, Jacobians and frames of the arm at its servo
    targets, a second MuJoCo batch) under the whole perturbation model (latency and
    noise included): whole rollouts of the per-env path, the NumPy batch path and the
    compiled one, to the bit."""
    check_perturbed_joint_config(joint_frames=frames, observe_targets=True)


@pytest.mark.parametrize("path", TRAIN_CONFIGS, ids=lambda p: p.stem)
def test_training_configs_roll_out_as_numpy(path: Path) -> None:
    """Every example training config (flat observations, joint features, the padded sets
    of several robots): whole rollouts on the compiled path equal the NumPy path's."""
    check(run_config(path))


@pytest.mark.parametrize("features", [False, True], ids=["plain", "joint_features"])
@pytest.mark.parametrize("path", TASK_FILES, ids=lambda p: p.stem)
def test_task_files_roll_out_as_numpy(path: Path, features: bool) -> None:
    """Every example task set (the paper's SCARAs, the spatial and HEBI arms), with and
    without joint features; the perturbation model (scara_paper_robust, mixed_train_robust:
    gains, damping, masses, observation noise, latency) included."""
    sharing = "joint" if features else "residual"
    cfg = run_config(EXAMPLES / "mlsh_scara.yaml", tasks=str(path), sharing=sharing)
    cfg = TrainConfig.from_dict({**cfg.to_dict(), "env": {**cfg.env, "joint_features": features}})
    check(cfg)


@pytest.mark.parametrize(
    "path", [EXAMPLES / "tasks" / "scara_paper.yaml", EXAMPLES / "tasks" / "mixed_train.yaml"]
)
def test_joint_frames_roll_out_as_numpy(path: Path) -> None:
    """Joint frames (env.joint_frames) on the paper's SCARAs and the spatial arms."""
    cfg = run_config(EXAMPLES / "mlsh_scara_joint.yaml", tasks=str(path))
    check(TrainConfig.from_dict({**cfg.to_dict(), "env": {**cfg.env, "joint_frames": True}}))


def batches(
    path: Path, config: dict[str, Any], perturbed: bool, n: int = 3
) -> tuple[ReachBatch, ReachBatch]:
    """A NumPy and a compiled batch of ``n`` twin tasks each, reset alike and loaded."""
    made = []
    for compiled in (False, True):
        perturbation = Perturbation() if perturbed else None
        tasks = [ReachTask(path, config=config, perturbation=perturbation) for _ in range(n)]
        for i, t in enumerate(tasks):
            t.reset(seed=i)
        batch = ReachBatch(tasks, threads=2, compiled=compiled)
        for i in range(n):
            batch.load(i)
        made.append(batch)
    return made[0], made[1]


def assert_same_step(a: ReachBatch, b: ReachBatch, actions: np.ndarray) -> np.ndarray:
    """One step of both batches: equal results (values and dtypes), states and servo
    targets; returns where an episode was truncated."""
    want = a.step(actions)
    for x, y in zip(want, b.step(actions), strict=True):
        assert x.dtype == y.dtype and x.shape == y.shape
        assert np.array_equal(x, y, equal_nan=True)
    assert np.array_equal(a._rows, b._rows)
    assert np.array_equal(a.ctrl, b.ctrl)
    assert np.array_equal(a.steps, b.steps)
    return want[3]


@pytest.mark.parametrize("products", [True, False], ids=["compiled_products", "numpy_dls"])
@pytest.mark.parametrize("perturbed", [False, True], ids=["exact", "perturbed"])
@pytest.mark.parametrize("path", ROBOT_EXAMPLES, ids=lambda p: p.stem)
def test_reach_batch_steps_every_robot_as_numpy(
    path: Path, perturbed: bool, products: bool, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Every example robot, with joint features (every other robot in joint frames),
    perturbed or not, float32 and float64 actions beyond [-1, 1], the damped
    least-squares products compiled (where they match this CPU's BLAS) or left to NumPy:
    every step's results, the MuJoCo state and the servo targets equal the NumPy batch's
    through resets; after store() the tasks continue on their own alike."""
    from modrobot.learning.envs import _step_kernel

    if not products:
        monkeypatch.setattr(_step_kernel, "products_match", lambda dof, damping: False)
    frames = ROBOT_EXAMPLES.index(path) % 2 == 0
    config = {"joint_features": True, "joint_frames": frames, "max_steps": MAX_STEPS}
    a, b = batches(path, config, perturbed)
    rng = np.random.default_rng(0)
    for step in range(2 * MAX_STEPS):
        actions = rng.uniform(-1.3, 1.3, (a.n, a.dof))
        ended = assert_same_step(a, b, actions.astype(np.float32) if step % 2 else actions)
        for j in np.flatnonzero(ended).tolist():
            for batch in (a, b):
                batch.tasks[j].reset(seed=step)
                batch.load(j)
    for i in range(a.n):
        a.store(i)
        b.store(i)
    action = rng.uniform(-1, 1, a.dof)
    for x, y in zip(a.tasks, b.tasks, strict=True):
        assert np.array_equal(x.step(action)[0], y.step(action)[0])
    a.close()
    b.close()


@pytest.mark.parametrize(
    "config",
    [
        {"reward": {"shape": "seed", "action_penalty": 0.01}},
        {"reward": {"success_bonus": 1.0}, "terminate_on_success": True},
        {"action_mode": "absolute"},
        {"action_mode": "relative"},
        {"action_curve": "square", "joint_features": True},
        {"action_curve": "square", "action_mode": "relative"},
    ],
    ids=["seed_reward", "bonus_terminate", "absolute", "relative", "square", "square_relative"],
)
def test_rewards_and_action_modes_as_numpy(config: dict[str, Any]) -> None:
    """The reward shapes (the seed's RMSE, the precision log, the success bonus, the
    action penalty: a BLAS dot of a few numbers, added one by one here) and the action
    modes, on targets of every scale from 10 µm to 1 m (so the distance and its log take
    many values): the compiled results equal NumPy's, bit for bit."""
    config = {**config, "max_steps": 1000, "success_threshold": 0.02}
    a, b = batches(EXAMPLES / "scara_4dof.yaml", config, perturbed=False, n=8)
    rng = np.random.default_rng(3)
    for _ in range(40):
        ee = a.ee_positions()
        direction = rng.normal(size=(a.n, 3))
        scale = 10.0 ** rng.uniform(-5, 0, (a.n, 1))
        a.target[:] = b.target[:] = ee + direction * scale
        assert_same_step(a, b, rng.uniform(-1.5, 1.5, (a.n, a.dof)))
    a.close()
    b.close()


def test_clips_as_numpy_on_ties_and_nan() -> None:
    """The kernels' maximum and minimum are NumPy's: NaN propagates from either side,
    ties of signed zeros keep the second operand."""
    from modrobot.learning.envs._step_kernel import _maximum, _minimum

    values = [0.0, -0.0, 1.0, -1.0, np.nan, np.inf, -np.inf]
    for x in values:
        for y in values:
            for ours, theirs in ((_maximum, np.maximum), (_minimum, np.minimum)):
                want = theirs(np.array([x]), np.array([y]))[0]
                got = ours(x, y)
                assert np.array_equal(np.array([got]), np.array([want]), equal_nan=True)
                assert np.signbit(got) == np.signbit(want)


def test_action_penalty_of_many_joints_as_numpy() -> None:
    """The action penalty's dot on a robot of 18 joints (HEBI's Daisy, whose joints
    mostly do not move its end effector): BLAS adds 16 or more products in blocks, not
    one by one; the compiled rewards are NumPy's still, bit for bit."""
    config = {"reward": {"action_penalty": 0.01}, "max_steps": MAX_STEPS}
    a, b = batches(EXAMPLES / "hebi" / "daisy.yaml", config, perturbed=False, n=2)
    rng = np.random.default_rng(1)
    for _ in range(MAX_STEPS - 1):
        assert_same_step(a, b, rng.uniform(-1.3, 1.3, (a.n, a.dof)))
    a.close()
    b.close()
