"""Batches of several robots simulated at the same time (TaskSetBatch(concurrent=True),
the evaluation's): the numbers of the batches stepped one after the other, to the bit."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from modrobot.learning.envs.reach_batch import available
from modrobot.learning.envs.taskset_batch import TaskSetBatch
from modrobot.learning.results.evaluate import Evaluator
from modrobot.learning.results.report import load_run_numpy, taskset_of
from modrobot.learning.rollout.collectors import make_taskset_factory
from tests.conftest import EXAMPLES
from tests.learning.test_reach_batch import run_config

pytestmark = pytest.mark.skipif(not available(), reason="needs mujoco.batch (MuJoCo 4.1)")

SETS = 6
STEPS = 30
TASK_FILES = ("scara_paper.yaml", "scara_paper_robust.yaml")


def steps(task_file: str, concurrent: bool) -> list[tuple[np.ndarray, ...]]:
    """``STEPS`` steps of ``SETS`` task sets of ``task_file`` (both robots) under random
    actions, one set restarting on another robot's task mid-way (the batches regroup)."""
    cfg = run_config(EXAMPLES / "mlsh_scara.yaml", tasks=str(EXAMPLES / "tasks" / task_file))
    factory = make_taskset_factory(cfg)
    sets = [factory() for _ in range(SETS)]
    for i, s in enumerate(sets):
        s.reset(seed=100 + i, options={"task": i % len(s.tasks)})
    batch = TaskSetBatch(sets, threads=2, concurrent=concurrent)
    rng = np.random.default_rng(0)
    out = []
    for t in range(STEPS):
        actions = rng.uniform(-1.0, 1.0, (SETS, sets[0].max_dof)).astype(np.float32)
        out.append((*batch.step(actions), batch.ee_positions()))
        if t == 7:
            sets[1].reset(seed=7, options={"task": 2})
    assert len(batch._groups) == 2 and (batch._pool is not None) == concurrent
    batch.close()
    assert batch._pool is None  # its threads stopped
    return out


@pytest.mark.parametrize("task_file", TASK_FILES)
def test_concurrent_batches_step_as_one_after_the_other(task_file: str) -> None:
    """Observations, rewards, episode ends, distances and end-effector positions of
    batches simulated at once equal those of the batches one after the other, to the bit;
    the perturbation model (latency, observation noise, model draws) included."""
    together, apart = steps(task_file, True), steps(task_file, False)
    for got, want in zip(together, apart, strict=True):
        for g, w in zip(got, want, strict=True):
            assert g.dtype == w.dtype and np.array_equal(g, w)


def test_concurrent_evaluation_is_the_sequential_one() -> None:
    """An evaluation whose robots' batches simulate at once gives the episodes of one
    whose batches step one after the other, to the bit."""
    cfg, policy, _ = load_run_numpy(Path(EXAMPLES / "pretrained"))
    ts = taskset_of(cfg)
    runs = []
    for concurrent in (True, False):
        evaluator = Evaluator(ts, 2, concurrent=concurrent)
        runs.append(evaluator.run(policy, seed=5))
        evaluator.close()
    together, apart = runs
    for name in ts.task_names:
        for x, y in zip(together.episodes[name], apart.episodes[name], strict=True):
            assert np.array_equal(x.ee, y.ee) and np.array_equal(x.subpolicies, y.subpolicies)
            assert x.final_distance == y.final_distance
