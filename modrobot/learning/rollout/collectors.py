"""Where rollouts run: the learner asks a collector for one episode per environment.

``LocalCollector`` steps every environment in this process. Other backends (a Ray
cluster, say) split the environments among workers and concatenate what they return;
because :func:`~modrobot.learning.rollout.numpy_actor.collect` draws its randomness from
per-environment generators, any split gives the same data.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor, wait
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
    values: bool = True,
) -> dict[str, np.ndarray]:
    """Collect for the environments ``env_ids`` of the run (held in ``envs``;
    ``values``: as :func:`~.numpy_actor.collect`)."""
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
        values=values,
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


COMPILE_NOTE = (
    "compiling the training's kernels (the first training after install, about 70 s; "
    "kept in numba's cache)..."
)
"""What a training with a progress bar says when loading its kernels takes over 2 s."""


def warm_kernels(
    policy: bool = False, update: bool = False, joint: bool = False, torch_path: bool = False
) -> float:
    """Load the compiled kernels training runs (the environments' step; with ``policy``
    the policy's and the whole episodes', for ``compiled_policy``; with ``update`` the
    updates' compiled parts, which a collecting worker does not run, and with ``joint``
    too the joint-by-joint sub-policies'; the kernels of the torch path's update where
    the parts cannot run, or with ``torch_path``: ``sharing: none``) before the first
    iteration, compiling them when numba's cache holds none (the first run after
    install); returns the seconds it took."""
    import time

    from ..envs import _step_kernel

    start = time.perf_counter()
    _step_kernel.warm()
    if policy:
        from ..mlsh import _forward_kernel
        from . import _native

        _forward_kernel.warm()
        found = _native.functions()
        if found is not None:
            from . import _episode_kernel

            _episode_kernel.warm(found.lapack_int)
    if update:
        from ..mlsh import _adam_kernel, _part_kernel, _update_kernel
        from . import _native

        _adam_kernel.warm()
        parts = _native.blas() is not None
        if torch_path or not parts:
            _update_kernel.warm(joint=joint)
        if parts:
            _part_kernel.warm(joint=joint)
    return time.perf_counter() - start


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


def local_slices(cfg: TrainConfig) -> int:
    """The environment slices a local collector of ``cfg`` steps: ``collect_slices``, or
    when it is 0, 2 on 2 CPUs or more unless the sub-policies act joint by joint in
    NumPy, else 1: two slices overlap only where the Python per step, which holds the
    GIL, is light, and the joint-by-joint NumPy forward is not (docs/learning.md,
    "Environment slices"); its compiled kernels (``compiled_policy``) release the GIL."""
    if cfg.collect_slices:
        return cfg.collect_slices
    light = cfg.sharing != "joint" or cfg.compiled_policy
    return 2 if light and physics_threads() >= 2 else 1


class LocalCollector:
    """Every environment in this process, stepped in MuJoCo batches.

    With ``slices`` above 1, the environments are cut into that many contiguous slices
    (:func:`~.ray_backend.split_envs`, as the Ray backend cuts them among its workers),
    each stepped by its own :class:`~.numpy_actor.TaskVector` on its own thread (one
    MuJoCo thread each): the physics and the compiled kernels release the GIL, so the
    slices run side by side on as many cores. The slices are joined as the Ray backend
    joins its workers' (NumPy's critic evaluated on the joined batch; the compiled
    critic's rows do not depend on their batch, so its values are the slices' own), so
    the arrays are the same to the bit whatever the number of slices.

    Args:
        cfg: The run's settings.
        horizon: Control steps per episode.
        threads: MuJoCo threads (default: :func:`physics_threads`); the numbers do not
            depend on it. With several slices, each slice steps on 1.
        slices: Environment slices stepped side by side (default: 1).
        compiled: Step the environments with their compiled kernels.
    """

    def __init__(
        self,
        cfg: TrainConfig,
        horizon: int,
        threads: int | None = None,
        slices: int = 1,
        compiled: bool = False,
    ) -> None:
        from .ray_backend import split_envs

        self.cfg = cfg
        self.horizon = horizon
        self.threads = physics_threads() if threads is None else threads
        factory = make_taskset_factory(cfg)
        self.slices = split_envs(cfg.num_envs, max(1, min(slices, cfg.num_envs)))
        per = self.threads if len(self.slices) == 1 else 1
        self.vectors = [
            TaskVector(factory, len(s), threads=per, compiled=compiled) for s in self.slices
        ]
        self._pool: ThreadPoolExecutor | None = None
        if len(self.slices) > 1:
            self._pool = ThreadPoolExecutor(
                len(self.slices) - 1, thread_name_prefix="modrobot-slice"
            )

    @property
    def envs(self) -> TaskVector:
        """The first slice's environments (every slice's have the same spaces)."""
        return self.vectors[0]

    def collect(
        self,
        tasks: Sequence[int],
        actor: NumpyActor,
        masters: Sequence[NumpyMaster | None],
        normalizer: Any,
        iteration: int,
    ) -> dict[str, np.ndarray]:
        """One episode per environment."""
        if self._pool is None:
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

        # the compiled critic's rows do not depend on their batch: its values in each
        # slice are the joined batch's; NumPy's are evaluated on the joined batch only
        kept = actor.compiled

        def one(i: int) -> dict[str, np.ndarray]:
            s = self.slices[i]
            return collect_slice(
                self.vectors[i],
                s,
                list(tasks)[s.start : s.stop],
                actor,
                masters[s.start : s.stop],
                normalizer,
                iteration,
                self.cfg,
                self.horizon,
                values=kept,
            )

        futures = [self._pool.submit(one, i) for i in range(1, len(self.slices))]
        try:
            parts = [one(0)]
        finally:  # the other slices end before this returns or raises
            wait(futures)
        return join_slices(parts + [f.result() for f in futures], actor, values=not kept)

    def close(self) -> None:
        """Stop the slices' threads and the MuJoCo threads."""
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None
        for v in self.vectors:
            v.close()


def join_slices(
    parts: Sequence[dict[str, np.ndarray]],
    actor: NumpyActor,
    values: bool = True,
) -> dict[str, np.ndarray]:
    """The :func:`~.numpy_actor.collect` arrays of environment slices, joined in order,
    with the batch-wide outputs (the critic's values, and the bootstrap values at the
    parts' ``last_x``) evaluated on the joined batch, as
    :func:`~.numpy_actor.collect` evaluates them on one slice; ``values`` false: the
    parts' own (the compiled critic's, whose rows do not depend on their batch)."""
    out = concatenate(parts)
    if not values:
        return out
    x = out["x"]
    value = np.zeros(x.shape[:2])
    for t in range(x.shape[0]):
        value[t] = actor.value(x[t].copy())
    out["value"] = value
    out["last_value"] = actor.value(out["last_x"])
    return out
