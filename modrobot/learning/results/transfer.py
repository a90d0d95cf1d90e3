"""A run on another task set: the task set supplies the robots, targets and episode
settings, the run its observation settings (``modrobot evaluate RUN --tasks``, ``modrobot
adapt``, ``modrobot control``).

The observation settings are those that decide what the policy reads and what its
actions do: the padding (``max_dof``: the run's action size), the configuration
``descriptor``, and the environment's ``joint_features``, ``joint_frames``,
``observe_targets``, ``ik_damping``, ``action_mode``, ``max_delta``,
``max_delta_linear`` and ``action_curve``. Everything else (robots, targets, episode
length, control period, starts, rewards) comes from the task set, so a run is evaluated
zero-shot on robots and joint counts it never saw, up to its padding.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from ..._yaml import load_yaml, read_source
from ...errors import LearningError, did_you_mean
from ..envs.perturb import Perturbation, perturbation_of
from ..envs.taskset import TaskSet

OBSERVATION_ENV = (
    "joint_features",
    "joint_frames",
    "observe_targets",
    "ik_damping",
    "action_mode",
    "max_delta",
    "max_delta_linear",
    "action_curve",
)
"""Environment settings that shape the observation and what an action does: a run's,
whatever the task set says."""


@dataclasses.dataclass(frozen=True)
class ObservationSettings:
    """What a run's policy reads, as a task set must give it.

    Attributes:
        max_dof: Joint slots (the policy's action size).
        descriptor: Whether observations end with the configuration descriptor.
        env: The :data:`OBSERVATION_ENV` settings, by name.
    """

    max_dof: int
    descriptor: bool
    env: Mapping[str, Any]


def _task_file(cfg: Any) -> dict[str, Any]:
    data = load_yaml(read_source(cfg.tasks), str(cfg.tasks))
    if not isinstance(data, dict):
        raise LearningError(f"{cfg.tasks}: expected a mapping with 'tasks'")
    return data


def run_env(cfg: Any) -> dict[str, Any]:
    """The environment settings a run trained with: its task file's ``env`` with the
    config's ``env`` overrides (no robot is built)."""
    return {**dict(_task_file(cfg).get("env") or {}), **dict(cfg.env)}


def run_observation(cfg: Any, act_dim: int) -> ObservationSettings:
    """The observation settings of a run (its config ``cfg``, its policy's ``act_dim``),
    read from the run's own task file and ``env`` overrides (no robot is built)."""
    from ..envs.config import ReachConfig

    data = _task_file(cfg)
    env = {**dict(data.get("env") or {}), **dict(cfg.env)}
    config = ReachConfig.from_dict(env, where=f"{cfg.tasks}: env")
    return ObservationSettings(
        max_dof=int(act_dim),
        descriptor=bool(data.get("descriptor", True)),
        env={name: getattr(config, name) for name in OBSERVATION_ENV},
    )


def taskset_for_run(
    tasks: str | Path,
    settings: ObservationSettings,
    obs_dim: int,
    *,
    run: str | Path = "the run",
    perturbed: bool | Perturbation = False,
    schedule: str = "fixed",
) -> TaskSet:
    """The task set in ``tasks`` (robots by path, relative to it) with a run's observation
    settings, checked to give the run's ``obs_dim`` observations.

    Raises:
        LearningError: A robot with more joints than the run's padding (naming the task,
            its robot and both counts), or an observation of another size.
    """
    path = Path(tasks)
    if not path.is_file():
        raise LearningError(f"--tasks {path}: no such task-set file")
    raw = TaskSet.from_yaml(
        path,
        env=dict(settings.env),
        schedule=schedule,
        perturbation=perturbation_of(perturbed),
        max_dof=None,
    )
    for task, name in zip(raw.tasks, raw.task_names, strict=True):
        if task.dof > settings.max_dof:
            raise LearningError(
                f"{path}: task {name}: robot {task.assembly.name} has {task.dof} joints; "
                f"{run} drives at most {settings.max_dof} (its padding, max_dof); evaluate "
                f"a run trained with max_dof >= {task.dof}"
            )
    out = TaskSet(
        raw.tasks,
        descriptor=settings.descriptor,
        schedule=schedule,
        name=raw.name,
        max_dof=settings.max_dof,
    )
    if int(out.layout.size) != int(obs_dim):
        raise LearningError(
            f"{path}: its observations have {int(out.layout.size)} entries with {run}'s "
            f"settings; the policy takes {obs_dim}"
        )
    return out


def masters_for(
    trained: Mapping[str, Any], names: Sequence[str], master: str | None
) -> dict[str, Any]:
    """The master acting on each task: ``master`` (a trained task's name) on every task,
    or else each task's own where the run trained one under its name (tasks without
    one run sub-policy 0).

    Raises:
        LearningError: ``master`` is not a trained task, with the nearest name.
    """
    if master is not None:
        if not trained:
            raise LearningError(
                f"--master {master}: the run trained no per-task master (flat PPO, or "
                "master: shared, whose one master acts on every task: leave --master out)"
            )
        if master not in trained:
            raise LearningError(
                f"--master {master}: the run has no master of that task"
                f"{did_you_mean(master, list(trained))} (its tasks: {', '.join(trained)})"
            )
        return dict.fromkeys(names, trained[master])
    return {name: trained[name] for name in names if name in trained}


def write_taskset_for_run(
    tasks: str | Path, settings: ObservationSettings, folder: str | Path
) -> Path:
    """A copy of the task-set file ``tasks`` in ``folder`` with a run's observation
    settings (padding, descriptor, observation env) and its robot and family paths made
    absolute: the task set a run adapted from that run trains on.

    Returns:
        The file written (``folder/<name of tasks>``).
    """
    import json

    import yaml

    from ..._files import write_atomic

    path = Path(tasks)
    if not path.is_file():
        raise LearningError(f"--tasks {path}: no such task-set file")
    data = load_yaml(read_source(path), str(path))
    if not isinstance(data, dict) or not isinstance(data.get("tasks"), list):
        raise LearningError(f"{path}: expected a mapping with a list of 'tasks'")
    plain = json.loads(json.dumps(data))
    for item in plain["tasks"]:
        for key in ("robot", "family"):
            if isinstance(item, dict) and key in item:
                item[key] = str((path.parent / str(item[key])).resolve())
    plain["env"] = {**dict(plain.get("env") or {}), **dict(settings.env)}
    plain["max_dof"] = settings.max_dof
    plain["descriptor"] = settings.descriptor
    out = Path(folder) / path.name
    write_atomic(out, yaml.safe_dump(plain, sort_keys=False))
    return out
