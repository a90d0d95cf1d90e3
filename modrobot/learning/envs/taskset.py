"""``TaskSet``: several reach tasks over different assemblies behind common spaces.

Switching the active task between episodes is the runtime kinematic reconfiguration of
the paper. Observations and actions are padded to the largest DoF; masks tell which
entries are real, so a policy can ignore the padding, and an optional configuration
descriptor (the joint-slot mask) tells configurations apart beyond it.

Padded observation: ``q``, ``qdot``, ``ctrl`` (``max_dof`` each, zeros past the active
task's DoF), ``ee_error`` (3), ``ee_velocity`` (3); with ``joint_features``, the joint
features padded the same way: ``jacobian`` (3 per slot), ``error_gradient``,
``servo_error`` and ``ik_step`` (``max_dof`` each; see :mod:`~modrobot.learning.envs.reach`),
with ``joint_frames`` ``frame_error`` and ``frame_velocity`` (3 per slot); then
``descriptor`` (``max_dof``: 1 for each joint slot the active configuration has, 0
otherwise) when enabled. :attr:`TaskSet.layout` names every slice.
"""

from __future__ import annotations

import copy
import dataclasses
import hashlib
import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any, TypeVar

import gymnasium as gym
import numpy as np

from ..._yaml import load_yaml, read_source, where_in
from ...errors import LearningError, did_you_mean
from ..settings_kinds import checked
from .config import ReachConfig
from .layout import ObservationLayout, observation_parts
from .perturb import Perturbation
from .reach import ReachTask
from .targets import read_target

SCHEDULES = ("random", "cycle", "fixed")
TASKSET_KEYS = (
    "name",
    "description",
    "env",
    "tasks",
    "schedule",
    "descriptor",
    "perturbation",
    "max_dof",
)
TASK_KEYS = ("name", "robot", "target", "family", "n", "seed", "reference", "perturbation")


class TaskSet(gym.Env[np.ndarray, np.ndarray]):
    """Reach tasks over several assemblies, with common padded spaces and masks.

    Args:
        tasks: The tasks (any assemblies, any DoF).
        descriptor: Append the configuration descriptor to observations.
        schedule: How :meth:`reset` picks the next task: ``"random"`` (uniform, or
            ``weights``; seeded by ``reset(seed=...)``), ``"cycle"``, or ``"fixed"``
            (stay on the task set by :meth:`set_task` or ``reset(options={"task": i})``).
        weights: Relative probabilities of the tasks for the ``random`` schedule.
        name: Name of the task set.
        max_dof: Pad to this many joints (default: the largest task's DoF); a larger value
            lets a policy trained here act on arms with more joints later.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 25}  # noqa: RUF012

    def __init__(
        self,
        tasks: Sequence[ReachTask],
        *,
        descriptor: bool = True,
        schedule: str = "random",
        weights: Sequence[float] | None = None,
        name: str = "taskset",
        max_dof: int | None = None,
    ) -> None:
        if not tasks:
            raise LearningError("a task set needs at least one task")
        if schedule not in SCHEDULES:
            raise LearningError(f"schedule: expected one of {SCHEDULES}, got {schedule!r}")
        names = [t.name for t in tasks]
        if len(set(names)) != len(names):
            dupes = sorted({n for n in names if names.count(n) > 1})
            raise LearningError(f"task names must be unique; repeated: {', '.join(dupes)}")
        self.tasks = list(tasks)
        self.name = name
        self.schedule = schedule
        self.descriptor = descriptor
        largest = max(t.dof for t in tasks)
        if max_dof is not None and max_dof < largest:
            raise LearningError(f"max_dof: {max_dof} is below the largest task's DoF ({largest})")
        self.max_dof = max_dof or largest
        w = np.ones(len(tasks)) if weights is None else np.asarray(weights, dtype=float)
        if w.shape != (len(tasks),) or np.any(w < 0) or w.sum() <= 0:
            raise LearningError(f"weights: expected {len(tasks)} non-negative numbers")
        self.weights = w / w.sum()
        features = {t.config.joint_features for t in tasks}
        if len(features) > 1:
            raise LearningError("joint_features: every task of a task set must have the same")
        self.joint_features = features.pop()
        frames = {t.config.joint_frames for t in tasks}
        if len(frames) > 1:
            raise LearningError("joint_frames: every task of a task set must have the same")
        self.joint_frames = frames.pop()
        self.layout = self._layout()
        low = np.full(self.layout.size, -1.0, dtype=np.float32)
        high = np.ones(self.layout.size, dtype=np.float32)
        for t in tasks:
            padded_low, padded_high = (
                self._pad_raw(t, t.bounds[0]),
                self._pad_raw(t, t.bounds[1]),
            )
            low, high = np.minimum(low, padded_low), np.maximum(high, padded_high)
        self.observation_space = gym.spaces.Box(low, high, dtype=np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(self.max_dof,), dtype=np.float32)
        self._action_masks = [np.arange(self.max_dof) < t.dof for t in tasks]
        self._obs_masks = [self._make_obs_mask(t) for t in tasks]
        self.active = 0
        self._next: int | None = None
        self._cycle = -1
        self.render_mode = tasks[0].render_mode

    def twin(self, *, share_data: bool = False) -> TaskSet:
        """A set equal to this one in everything but its state: twins of its tasks
        (:meth:`ReachTask.twin`, with ``share_data``), the same layout, padding, masks
        and spaces (the spaces copied, each with its own random generator), its own
        random generator and schedule state, as a new :class:`TaskSet` of the twins would
        be (without working them out again: an evaluation holds one set per episode).

        Raises:
            LearningError: A perturbed task (it writes its model: no twin).
        """
        twin = copy.copy(self)
        twin.tasks = [t.twin(share_data=share_data) for t in self.tasks]
        twin.observation_space = _space_copy(self.observation_space)
        twin.action_space = _space_copy(self.action_space)
        twin._np_random = None
        twin._np_random_seed = None
        twin.active = 0
        twin._next = None
        twin._cycle = -1
        return twin

    def _layout(self) -> ObservationLayout:
        n = self.max_dof
        slots = [f"slot{i}" for i in range(n)]
        parts = observation_parts(
            slots, self.joint_features, padded=True, joint_frames=self.joint_frames
        )
        if self.descriptor:
            parts.append(
                (
                    "descriptor",
                    [f"has[{s}]" for s in slots],
                    "1",
                    "1 where the configuration has a joint in that slot",
                )
            )
        return ObservationLayout.build(parts)

    # ------------------------------------------------------------------ masks
    def action_mask(self, index: int | None = None) -> np.ndarray:
        """True for the action entries the task uses (its joints), shape (max_dof,)."""
        return self._action_masks[self.active if index is None else index].copy()

    def obs_mask(self, index: int | None = None) -> np.ndarray:
        """True for the observation entries that carry data (padding is False)."""
        return self._obs_masks[self.active if index is None else index].copy()

    def _make_obs_mask(self, task: ReachTask) -> np.ndarray:
        """True where :meth:`_pad_raw` puts the task's observation, and on the descriptor."""
        mask = self._pad_raw(task, np.ones(task.layout.size)) > 0
        if self.descriptor:
            mask[self.layout["descriptor"].slice] = True
        return mask

    def descriptor_of(self, index: int) -> np.ndarray:
        """The configuration descriptor of task ``index``."""
        return self.action_mask(index).astype(np.float32)

    @property
    def task(self) -> ReachTask:
        """The active task."""
        return self.tasks[self.active]

    @property
    def task_names(self) -> list[str]:
        """Names of the tasks, in order."""
        return [t.name for t in self.tasks]

    def index(self, name: str) -> int:
        """Index of the task called ``name``."""
        names = self.task_names
        if name not in names:
            raise LearningError(f"no task {name!r}{did_you_mean(name, names)}")
        return names.index(name)

    def set_task(self, index: int) -> None:
        """Make task ``index`` the one the next :meth:`reset` starts."""
        if not 0 <= index < len(self.tasks):
            raise LearningError(f"task index {index} out of range 0..{len(self.tasks) - 1}")
        self._next = index

    @property
    def next_task(self) -> int | None:
        """The task the next :meth:`reset` starts (settable; ``None``: by schedule)."""
        return self._next

    @next_task.setter
    def next_task(self, index: int | None) -> None:
        if index is None:
            self._next = None
        else:
            self.set_task(int(index))

    def fingerprint(self, perturbations: bool = True) -> str:
        """A hash of the tasks (assemblies, targets, settings, perturbations): equal sets,
        equal hashes. A nominal task's part is what it was before perturbations were read;
        ``perturbations=False`` leaves them out (what runs made before recorded)."""
        data: list[Any] = []
        for t in self.tasks:
            row: list[Any] = [t.name, t.assembly.key, repr(t.target_fn), t.config.to_dict()]
            if perturbations and t.perturbation is not None:
                row.append(dataclasses.asdict(t.perturbation))
            data.append(row)
        data.append([self.descriptor, self.max_dof])
        return hashlib.sha256(json.dumps(data, default=str).encode()).hexdigest()[:16]

    # ------------------------------------------------------------------ gym API
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start an episode on the next task.

        Options:
            ``task``: index (or name) of the task to run (for the ``fixed`` schedule it
            stays); ``carry_over``: start the joints that the previous configuration
            shares (same instance id and joint) where they are now; ``q``/``target``: as
            for :meth:`ReachTask.reset`.
        """
        super().reset(seed=seed)
        options = dict(options or {})
        previous = self.tasks[self.active]
        carry = bool(options.pop("carry_over", False))
        if "task" in options:
            chosen = options.pop("task")
            self.active = self.index(chosen) if isinstance(chosen, str) else int(chosen)
            if not 0 <= self.active < len(self.tasks):
                raise LearningError(f"task index {self.active} out of range")
            if self.schedule == "fixed":
                self._next = self.active
        elif self._next is not None:
            self.active = self._next
            if self.schedule != "fixed":
                self._next = None
        elif self.schedule == "random":
            self.active = int(self.np_random.choice(len(self.tasks), p=self.weights))
        elif self.schedule == "cycle":
            self._cycle = (self._cycle + 1) % len(self.tasks)
            self.active = self._cycle
        task = self.tasks[self.active]
        task_seed = int(self.np_random.integers(2**31))
        if carry and "q" not in options:
            state = previous.joint_state()
            q0 = self.np_random.uniform(task.lower, task.upper)
            for i, jname in enumerate(task.assembly.joint_names):
                if jname in state:
                    q0[i] = state[jname][0]
            options["q"] = q0
        obs, info = task.reset(seed=task_seed, options=options)
        return self._pad(obs), self._info(info)

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Step the active task with the first ``dof`` entries of ``action``."""
        task = self.tasks[self.active]
        a = np.asarray(action, dtype=np.float64).reshape(self.max_dof)[: task.dof]
        obs, reward, terminated, truncated, info = task.step(a)
        return self._pad(obs), reward, terminated, truncated, self._info(info)

    def _pad(self, obs: np.ndarray) -> np.ndarray:
        out = self._pad_raw(self.tasks[self.active], obs)
        if self.descriptor:
            out[self.layout["descriptor"].slice] = self.descriptor_of(self.active)
        return out

    def _pad_raw(self, task: ReachTask, obs: np.ndarray) -> np.ndarray:
        """A task's observation in the padded layout: each field where it belongs, the
        joint slots the task lacks left at zero."""
        out = np.zeros(self.layout.size, dtype=np.float32)
        for field in task.layout.fields:
            start = self.layout[field.name].start
            out[start : start + field.size] = obs[field.slice]
        return out

    def _info(self, info: dict[str, Any]) -> dict[str, Any]:
        del info["task"]
        info["task_index"] = self.active
        info["action_mask"] = self._action_masks[self.active].copy()
        info["obs_mask"] = self._obs_masks[self.active].copy()
        return info

    def render(self) -> np.ndarray | None:
        """The active task's image."""
        return self.task.render()

    def close(self) -> None:
        """Close every task."""
        for task in self.tasks:
            task.close()

    # ------------------------------------------------------------------ files
    @classmethod
    def from_yaml(cls, path: str | Path, **overrides: Any) -> TaskSet:
        """A task set from a YAML file (see ``examples/tasks/scara_paper.yaml``).

        ``overrides`` replace top-level keys (e.g. ``env={"max_steps": 100}`` is merged
        into the file's ``env``).
        """
        source = str(path)
        data = load_yaml(read_source(path), source)
        return cls.from_data(data, base_dir=Path(path).parent, source=source, **overrides)

    @classmethod
    def from_data(
        cls, data: Any, *, base_dir: Path = Path(), source: str = "<taskset>", **overrides: Any
    ) -> TaskSet:
        """A task set from plain data."""
        if not isinstance(data, dict):
            raise LearningError(f"{source}: expected a mapping with 'tasks'")
        for key in data:
            if key not in TASKSET_KEYS:
                raise LearningError(
                    f"{source}: unknown key {key!r}{did_you_mean(key, TASKSET_KEYS)}"
                )
        env = dict(data.get("env") or {})
        env.update(overrides.pop("env", None) or {})
        perturbation = overrides.pop("perturbation", data.get("perturbation"))
        if not isinstance(perturbation, Perturbation):  # as written: read as an entry's is
            perturbation = _item_perturbation(perturbation, str(source))
        config = ReachConfig.from_dict(env, where=f"{source}: env")
        items = data.get("tasks")
        if not isinstance(items, list) or not items:
            raise LearningError(f"{source}: 'tasks' must be a non-empty list")
        tasks: list[ReachTask] = []
        for i, item in enumerate(items):
            tasks.extend(_tasks_of(item, i, base_dir, source, config, perturbation))
        max_dof = _setting(data, "max_dof", "int | None", source)
        if max_dof is not None and max_dof < 1:
            raise LearningError(
                f"{where_in(source, data, 'max_dof')}: max_dof: expected an integer >= 1, "
                f"got {max_dof}"
            )
        schedule = _setting(data, "schedule", "str", source, "random")
        if schedule not in SCHEDULES:  # said even when the caller sets its own
            raise LearningError(
                f"{where_in(source, data, 'schedule')}: schedule: expected one of {SCHEDULES}, "
                f"got {schedule!r}{did_you_mean(schedule, SCHEDULES)}"
            )
        kwargs: dict[str, Any] = {
            "descriptor": _setting(data, "descriptor", "bool", source, True),
            "max_dof": max_dof,
            "schedule": schedule,
            "name": _setting(data, "name", "str", source, Path(source).stem),
        }
        kwargs.update(overrides)
        try:
            return cls(tasks, **kwargs)
        except LearningError as e:  # the set's own checks (schedule, max_dof against DoF)
            key = str(e).split(":", 1)[0]
            raise LearningError(f"{where_in(source, data, key)}: {e}") from None


_Space = TypeVar("_Space", bound=gym.spaces.Space[Any])


def _space_copy(space: _Space) -> _Space:
    """A copy of ``space`` (its bounds shared: nothing writes them) with a random generator
    of its own, not yet seeded, as a new space's."""
    out = copy.copy(space)
    out._np_random = None  # type: ignore[assignment]  # drawn on first use, as a new one's
    return out


def _setting(
    data: Any, key: str, kind: str, source: str, default: Any = None, prefix: str = ""
) -> Any:
    """``data[key]`` checked to be of ``kind`` (see :func:`checked`), else ``default``
    (``prefix``: where ``data`` is in the file, as ``tasks[2].``)."""
    if key not in data:
        return default
    return checked(kind, data[key], f"{where_in(source, data, key)}: {prefix}{key}")


def _tasks_of(
    item: Any,
    index: int,
    base_dir: Path,
    source: str,
    config: ReachConfig,
    perturbation: Perturbation | None,
) -> list[ReachTask]:
    where = f"{source}: tasks[{index}]"
    if not isinstance(item, dict):
        raise LearningError(f"{where}: expected a mapping with 'robot' or 'family'")
    for key in item:
        if key not in TASK_KEYS:
            raise LearningError(f"{where}: unknown key {key!r}{did_you_mean(key, TASK_KEYS)}")
    if "perturbation" in item:  # the entry's own, whatever the set's
        perturbation = _item_perturbation(item["perturbation"], where)
    target = item.get("target", "random")
    if "target" in item:
        try:  # checked here, to say where (the robot is not needed for it)
            read_target(target)
        except LearningError as e:
            raise LearningError(f"{where_in(source, item, 'target')}: tasks[{index}].{e}") from None
    for key in ("robot", "family", "name"):
        if key in item:
            _setting(item, key, "str", source, prefix=f"tasks[{index}].")
    if "family" in item:
        from .family import Family

        family = Family.from_yaml(base_dir / str(item["family"]))
        n = _setting(item, "n", "int", source, 4, f"tasks[{index}].")
        seed = _setting(item, "seed", "int", source, 0, f"tasks[{index}].")
        if n < 1:
            raise LearningError(
                f"{where_in(source, item, 'n')}: tasks[{index}].n: expected >= 1, got {n}"
            )
        out = []
        for k, asm in enumerate(family.sample(n, seed)):
            out.append(
                ReachTask(
                    asm,
                    target,
                    config=config,
                    perturbation=perturbation,
                    name=f"{item.get('name', family.name)}_{k}",
                )
            )
        return out
    if "robot" not in item:
        raise LearningError(f"{where}: needs 'robot' (a spec file) or 'family'")
    robot = base_dir / str(item["robot"])
    task = ReachTask(robot, target, config=config, perturbation=perturbation, name=item.get("name"))
    reference = item.get("reference")
    if reference is not None:
        if not isinstance(reference, dict) or not all(
            isinstance(v, (int, float)) for v in reference.values()
        ):
            raise LearningError(f"{where}: reference must map names to numbers (mm)")
        task.reference = {str(k): float(v) for k, v in reference.items()}
    return [task]


def snapshot_taskset(source: str | Path, folder: str | Path) -> Path:
    """Copy a task-set file and the robot and family files it names into ``folder``
    (rewriting their paths), so that a run folder stays usable wherever it is moved.

    Returns:
        The copied task-set file (``folder/<name>.yaml``).
    """
    import yaml

    from ..._files import read_bounded, write_atomic
    from ..._yaml import MAX_BYTES
    from ...errors import InputFileError

    source = Path(source)
    folder = Path(folder)
    (folder / "files").mkdir(parents=True, exist_ok=True)
    data = load_yaml(read_source(source), str(source))
    if not isinstance(data, dict) or not isinstance(data.get("tasks"), list):
        raise LearningError(f"{source}: expected a mapping with a list of 'tasks'")
    plain = json.loads(json.dumps(data))
    copied: dict[Path, str] = {}
    for item in plain["tasks"]:
        for key in ("robot", "family"):
            if isinstance(item, dict) and key in item:
                src = (source.parent / str(item[key])).resolve()
                if src not in copied:
                    name = f"{len(copied):02d}_{src.name}"
                    try:  # a robot spec or family: at most 1 MB, as any YAML file
                        data = read_bounded(src, MAX_BYTES, "YAML file")
                    except InputFileError as e:
                        raise LearningError(f"{source}: tasks: {key} {e}") from None
                    write_atomic(folder / "files" / name, data)
                    copied[src] = f"files/{name}"
                item[key] = copied[src]
    target = folder / source.name
    write_atomic(
        target,
        f"# Copied from {source} when the run started.\n" + yaml.safe_dump(plain, sort_keys=False),
    )
    return target


def _item_perturbation(value: Any, where: str) -> Perturbation | None:
    """A task entry's ``perturbation``: ``true`` (the default model), ``false`` (none),
    a mapping of :class:`Perturbation`'s settings, or components joined by commas
    (``latency``, ``noise,latency``: :meth:`Perturbation.parse`). A set mixing entries
    with and without it mixes nominal and perturbed episodes: each episode is its task's.

    Raises:
        LearningError: Anything else, or an unknown setting or component.
    """
    if value is True:
        return Perturbation()
    if value is False or value is None:
        return None
    try:
        if isinstance(value, dict):
            return Perturbation.from_dict(value)
        if isinstance(value, str):
            return Perturbation.parse(value)
    except LearningError as e:
        raise LearningError(f"{where}: {e}") from None
    raise LearningError(
        f"{where}: perturbation: expected true, false, a mapping of the model's settings "
        f"or its parts joined by commas (e.g. 'latency'), got {value!r}"
    )
