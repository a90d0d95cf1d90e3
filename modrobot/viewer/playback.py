"""A trained run's policy, playing episodes of the viewed robot toward a chosen target.

The run's best policy is read in NumPy (no torch: :func:`~modrobot.learning.results.report.
load_run_numpy`), and its task set built as evaluation builds it. The tasks whose robot is
the viewed assembly (equal content keys) can be played: an episode starts from the
viewer's joint values and aims at the viewer's target, stepped in MuJoCo as in training,
the task's master choosing the sub-policies. Importing this module imports the learning
stack (gymnasium); the viewer imports it only when given a run.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import LearningError, ViewerError

if TYPE_CHECKING:
    from ..assembly.assembly import Assembly


@dataclass(frozen=True)
class Step:
    """One control step of a played episode.

    Attributes:
        q: Joint positions after the step [rad or m].
        ee: End-effector position after the step [m].
        distance: Distance from the end effector to the target [m].
        subpolicy: The sub-policy that acted.
    """

    q: np.ndarray
    ee: np.ndarray
    distance: float
    subpolicy: int


class Playback:
    """The policy of the run in ``run_dir``, for the tasks on ``asm``.

    Args:
        run_dir: A run folder (from ``modrobot train``, or ``examples/pretrained``).
        asm: The assembly viewed.
        checkpoint: ``"best"`` or ``"last"``.

    Raises:
        ViewerError: No task of the run is on ``asm``'s robot (the message names the run's
            robots), or the run cannot be read.
    """

    def __init__(self, run_dir: str | Path, asm: Assembly, checkpoint: str = "best") -> None:
        from ..learning.results.evaluate import one_task_set
        from ..learning.results.report import load_run_numpy, taskset_of

        run = Path(run_dir)
        try:
            cfg, policy, _state = load_run_numpy(run, checkpoint)
            taskset = taskset_of(cfg)
        except LearningError as e:
            raise ViewerError(f"--run {run}: {e}") from None
        self.policy = policy
        matching = [i for i, t in enumerate(taskset.tasks) if t.assembly.key == asm.key]
        if not matching:
            robots = sorted({t.assembly.name for t in taskset.tasks})
            raise ViewerError(
                f"--run {run}: no task of the run is on the robot {asm.name!r} (expected one "
                f"of its robots: {', '.join(robots)}; a spec with the same modules and "
                "parameters)"
            )
        self.tasks: tuple[str, ...] = tuple(taskset.tasks[i].name for i in matching)
        self._envs = {taskset.tasks[i].name: one_task_set(taskset, i) for i in matching}
        first = self._envs[self.tasks[0]].tasks[0]
        self.horizon: int = first.config.max_steps
        self.dt: float = first.config.substeps * float(first.model.opt.timestep)
        """Control period [s]: one step of an episode in simulated time."""

    def target_of(self, task: str) -> np.ndarray:
        """The target ``task`` was trained on [m] (``None``-free: a random-target task
        gives one sample of its targets)."""
        env = self._env(task)
        return np.asarray(env.tasks[0].target_fn(np.random.default_rng(0)), dtype=float)

    def episode(self, task: str, q0: Any, target: Any, seed: int = 0) -> Iterator[Step]:
        """The steps of one deterministic episode of ``task`` from ``q0`` toward ``target``."""
        env = self._env(task)
        obs, info = env.reset(
            seed=seed, options={"task": 0, "q": np.asarray(q0, float), "target": target}
        )
        omask = info["obs_mask"][None].astype(np.float32)
        amask = info["action_mask"][None].astype(np.float32)
        driver = [self.policy.driver(task)]
        current = np.zeros(1, dtype=np.int64)
        reach = env.tasks[0]
        for t in range(self.horizon):
            actions, current = self.policy.act(obs[None], omask, amask, driver, current, t)
            obs, _, terminated, truncated, info = env.step(actions[0])
            yield Step(
                reach.q, np.asarray(info["ee_position"]), float(info["distance"]), int(current[0])
            )
            if terminated or truncated:
                return

    def _env(self, task: str) -> Any:
        from ..errors import did_you_mean

        if task not in self._envs:
            raise ViewerError(
                f"no task {task!r} on this robot in the run (expected one of "
                f"{', '.join(self.tasks)}){did_you_mean(task, self.tasks)}"
            )
        return self._envs[task]

    def close(self) -> None:
        """Release the simulations."""
        for env in self._envs.values():
            env.close()
