"""Where rollouts run: the learner asks a collector for one episode per environment.

``LocalCollector`` steps every environment in this process. Other backends (a Ray
cluster, say) split the environments among workers and concatenate what they return;
because :func:`~modrobot.learning.rollout.numpy_actor.collect` draws its randomness from
per-environment generators, any split gives the same data.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import Any, Protocol

import numpy as np

from ...errors import LearningError
from ..mlsh.train_config import TrainConfig
from .numpy_actor import NumpyActor, NumpyMaster, TaskVector, collect


class Collector(Protocol):
    """Something that runs one episode in each of the run's environments."""

    def collect(
        self,
        tasks: Sequence[int],
        actor: NumpyActor,
        masters: Sequence[NumpyMaster | None],
        normalizer: Any,
        iteration: int,
    ) -> dict[str, np.ndarray]:
        """The :func:`~.numpy_actor.collect` arrays of every environment."""
        ...

    def close(self) -> None:
        """Release workers."""
        ...


def make_taskset_factory(cfg: TrainConfig) -> Any:
    """A picklable factory of the run's task set."""
    return _TaskSetFactory(cfg.tasks, dict(cfg.env))


class _TaskSetFactory:
    def __init__(self, tasks: str, env: dict[str, Any]) -> None:
        self.tasks = tasks
        self.env = env

    def __call__(self) -> Any:
        from ..envs.taskset import TaskSet

        return TaskSet.from_yaml(self.tasks, env=self.env, schedule="fixed")


def collect_slice(
    envs: TaskVector,
    env_ids: Sequence[int],
    tasks: Sequence[int],
    actor: NumpyActor,
    masters: Sequence[NumpyMaster | None],
    normalizer: Any,
    iteration: int,
    cfg: TrainConfig,
    horizon: int,
) -> dict[str, np.ndarray]:
    """Collect for the environments ``env_ids`` of the run (held in ``envs``)."""
    return collect(
        envs,
        tasks,
        env_ids,
        actor,
        masters,
        normalizer,
        seed=cfg.seed,
        iteration=iteration,
        horizon=horizon,
        macro=cfg.macro_duration,
        k=cfg.k,
        random_subpolicy=cfg.random_subpolicy,
    )


def concatenate(parts: Sequence[dict[str, np.ndarray]]) -> dict[str, np.ndarray]:
    """Join the results of several workers along the environment axis."""
    out = {}
    for key in parts[0]:
        axis = 0 if parts[0][key].ndim == 1 or key in ("omask", "amask") else 1
        if key in ("last_x", "last_value", "last_mvalue", "final_distance"):
            axis = 0
        out[key] = np.concatenate([p[key] for p in parts], axis=axis)
    return out


THREADS_VARIABLE = "MODROBOT_MUJOCO_THREADS"
"""Environment variable that sets the MuJoCo threads of a local collector."""


def physics_threads() -> int:
    """The MuJoCo threads of a local collector: :data:`THREADS_VARIABLE` if set, else the
    CPUs this process may run on (on cores busy with other work, 1 can be faster; the
    numbers do not depend on it)."""
    value = os.environ.get(THREADS_VARIABLE)
    if value is not None:
        if not value.isdigit() or int(value) < 1:
            raise LearningError(f"{THREADS_VARIABLE}: expected a positive integer, got {value!r}")
        return int(value)
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


class LocalCollector:
    """Every environment in this process, stepped in MuJoCo batches.

    Args:
        cfg: The run's settings.
        horizon: Control steps per episode.
        threads: MuJoCo threads (default: :func:`physics_threads`); the numbers do not
            depend on it.
    """

    def __init__(self, cfg: TrainConfig, horizon: int, threads: int | None = None) -> None:
        self.cfg = cfg
        self.horizon = horizon
        self.threads = physics_threads() if threads is None else threads
        self.envs = TaskVector(make_taskset_factory(cfg), cfg.num_envs, threads=self.threads)

    def collect(
        self,
        tasks: Sequence[int],
        actor: NumpyActor,
        masters: Sequence[NumpyMaster | None],
        normalizer: Any,
        iteration: int,
    ) -> dict[str, np.ndarray]:
        """One episode per environment."""
        return collect_slice(
            self.envs,
            range(self.cfg.num_envs),
            tasks,
            actor,
            masters,
            normalizer,
            iteration,
            self.cfg,
            self.horizon,
        )

    def close(self) -> None:
        """Stop the MuJoCo threads."""
        self.envs.close()
