"""Evaluation of a trained hierarchy: final distances per configuration and target, success
rates, the masters' sub-policy sequences and how consistent they are.

The final distance of an episode is the paper's measure: the distance from the target of
the mean of the last 10 end-effector positions.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from ...errors import LearningError
from ..envs.taskset import TaskSet

if TYPE_CHECKING:
    from ..mlsh.numpy_policy import NumpyPolicy
    from ..mlsh.policy import Hierarchy

LAST_POINTS = 10


@dataclass
class Episode:
    """One evaluated episode.

    Attributes:
        task: Task name.
        ee: End-effector positions after each step, (T, 3) [m].
        target: Target position [m].
        subpolicies: The sub-policy acting at each step, (T,).
        final_distance: Distance of the mean of the last 10 positions from the target [m].
        q: Joint positions after each step, (T, dof) [rad or m]; recorded episodes only
            (``Evaluator(record=...)``), else ``None``.
    """

    task: str
    ee: np.ndarray
    target: np.ndarray
    subpolicies: np.ndarray
    final_distance: float
    q: np.ndarray | None = None

    def macro_sequence(self, macro: int) -> tuple[int, ...]:
        """The master's choices, one per macro step."""
        return tuple(int(k) for k in self.subpolicies[::macro])


@dataclass
class EvalResult:
    """Evaluation of every task.

    Attributes:
        episodes: The episodes, by task name.
        macro: Steps per master decision.
        iteration: Training iteration it was made at.
    """

    episodes: dict[str, list[Episode]]
    macro: int = 5
    iteration: int = 0
    perturbed: bool = False
    meta: dict[str, Any] = field(default_factory=dict)

    def per_task_mm(self) -> dict[str, float]:
        """Mean final distance of each task [mm]."""
        return {
            t: 1000 * float(np.mean([e.final_distance for e in eps]))
            for t, eps in self.episodes.items()
        }

    @property
    def worst_mm(self) -> float:
        """The largest per-task mean final distance [mm] (the selection metric)."""
        return max(self.per_task_mm().values())

    @property
    def mean_mm(self) -> float:
        """Mean final distance over every episode [mm]."""
        return 1000 * float(
            np.mean([e.final_distance for eps in self.episodes.values() for e in eps])
        )

    def task_table(self) -> list[dict[str, Any]]:
        """One row per task: distances (mm), success rates, sub-policy consistency."""
        rows = []
        for task, eps in self.episodes.items():
            d = 1000 * np.array([e.final_distance for e in eps])
            seqs = [e.macro_sequence(self.macro) for e in eps]
            rows.append(
                {
                    "task": task,
                    "target": [round(float(v), 7) for v in eps[0].target],
                    "episodes": len(eps),
                    "distance_mm_mean": float(d.mean()),
                    "distance_mm_std": float(d.std()),
                    "distance_mm_max": float(d.max()),
                    "success_5mm": float(np.mean(d <= 5.0)),
                    "success_1mm": float(np.mean(d <= 1.0)),
                    "sequence": list(Counter(seqs).most_common(1)[0][0]),
                    "sequence_consistency": consistency(seqs),
                }
            )
        return rows

    def summary(self) -> dict[str, Any]:
        """Plain summary (for summary.json and checkpoints)."""
        return {
            "worst_mm": self.worst_mm,
            "mean_mm": self.mean_mm,
            "per_task_mm": self.per_task_mm(),
            "iteration": self.iteration,
        }

    def to_dict(self) -> dict[str, Any]:
        """Summary data that can be stored in a checkpoint."""
        return {
            "macro": self.macro,
            "iteration": self.iteration,
            "per_task": {t: [e.final_distance for e in eps] for t, eps in self.episodes.items()},
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> EvalResult:
        """Rebuild the distances part of a result stored by :meth:`to_dict`."""
        eps = {
            t: [
                Episode(t, np.zeros((0, 3)), np.zeros(3), np.zeros(0, dtype=int), float(d))
                for d in ds
            ]
            for t, ds in data["per_task"].items()
        }
        return cls(eps, macro=int(data["macro"]), iteration=int(data["iteration"]))


def consistency(sequences: list[tuple[int, ...]]) -> float:
    """Average, over macro steps, of the share of episodes making the most common choice
    (1.0: every episode chose the same sequence)."""
    if not sequences:
        return 0.0
    length = min(len(s) for s in sequences)
    if length == 0:
        return 1.0
    shares = []
    for i in range(length):
        counts = Counter(s[i] for s in sequences)
        shares.append(counts.most_common(1)[0][1] / len(sequences))
    return float(np.mean(shares))


class Evaluator:
    """Deterministic episodes of every task, all stepped together.

    One environment per task and episode (a one-task set each, padded as ``taskset``
    pads; after a task's first, twins of it: :meth:`TaskSet.twin`), stepped in MuJoCo
    batches (:class:`~modrobot.learning.envs.taskset_batch.TaskSetBatch`, on ``threads``
    threads, which take each episode's start as it is reset: the episodes of a task
    stepped there share one simulation data) and driven by the policy in NumPy
    (:class:`~modrobot.learning.mlsh.numpy_policy.NumpyPolicy`, or its compiled means):
    one forward pass per control step for all tasks and episodes. Build it once and
    :meth:`run` it as often as needed (the trainer's periodic evaluations reuse its
    environments).

    Episode ``e`` of task ``i`` starts as ``taskset.reset(seed=seed + 1000 * i + e,
    options={"task": i})`` starts it.

    The first ``record`` episodes of each task also record their joint positions
    (:attr:`Episode.q`, for videos): those step one by one (:meth:`TaskSet.step`, whose
    numbers the batches give to the bit), the others in the batches.

    Args:
        taskset: The tasks (its own tasks are not stepped; copies are).
        episodes: Episodes per task.
        tasks: Task names to evaluate (default: all).
        threads: MuJoCo threads (default: the CPUs this process may use).
        record: Episodes per task whose joint positions are recorded (0 to ``episodes``).
        compiled: Step the batches with their compiled kernels (the same numbers; numba
            is imported, so ``modrobot evaluate``'s start-up leaves it off).
        slices: Split the episodes into this many parts, each stepped on a thread of its
            own (one MuJoCo thread each), so that one part's policy and bookkeeping run
            while the other's physics does: the same numbers (an episode's do not depend
            on the others beside it), about 15 % sooner on 2 cores.
    """

    def __init__(
        self,
        taskset: TaskSet,
        episodes: int,
        *,
        tasks: list[str] | None = None,
        threads: int | None = None,
        record: int = 0,
        compiled: bool = False,
        slices: int = 1,
        _pairs: Sequence[tuple[int, int]] | None = None,
    ) -> None:
        from ..envs.reach_batch import available

        if not 0 <= record <= episodes:
            raise LearningError(
                f"record: expected 0 to {episodes} episodes per task (the episodes "
                f"evaluated), got {record}"
            )
        self.taskset = taskset
        self.episodes = episodes
        self.record = record
        self.names = list(tasks or taskset.task_names)
        self.index = [taskset.index(n) for n in self.names]
        # (task, episode) of each environment: every episode of every task, or a part's
        self.pairs = list(
            _pairs or [(k, e) for k in range(len(self.names)) for e in range(episodes)]
        )
        self.threads = threads or _cpus()
        self.batch: Any = None
        self._parts: list[Evaluator] = []
        if slices > 1 and len(self.pairs) > 1:
            each = max(1, self.threads // slices)
            for chunk in np.array_split(np.arange(len(self.pairs)), min(slices, len(self.pairs))):
                part = [self.pairs[j] for j in chunk]
                self._parts.append(
                    Evaluator(
                        taskset, episodes, tasks=self.names, threads=each, record=record,
                        compiled=compiled, _pairs=part,
                    )
                )  # fmt: skip
            self.envs: list[TaskSet] = []
            self._batched, self._alone = [], []
            return
        batchable = available()
        self._batched = [j for j, (_, e) in enumerate(self.pairs) if batchable and e >= record]
        self._alone = [j for j, (_, e) in enumerate(self.pairs) if not batchable or e < record]
        batched = set(self._batched)
        self.envs = _episode_sets(
            taskset,
            [self.index[k] for k, _ in self.pairs],
            [j in batched for j in range(len(self.pairs))],
        )
        if self._batched:
            from ..envs.taskset_batch import TaskSetBatch

            self.batch = TaskSetBatch(
                [self.envs[j] for j in self._batched], self.threads, compiled=compiled
            )

    def run(
        self,
        policy: Hierarchy | NumpyPolicy,
        *,
        seed: int,
        masters: Mapping[str, Any] | None = None,
    ) -> EvalResult:
        """The episodes of every task under ``policy`` (masters by task name, by default
        the policy's own; none for flat PPO)."""
        from ..mlsh.numpy_policy import UNSEEN, NumpyPolicy

        acting = (
            policy
            if isinstance(policy, NumpyPolicy)
            else NumpyPolicy.from_hierarchy(policy, masters)
        )
        if isinstance(policy, NumpyPolicy) and masters is not None:
            raise LearningError("masters: give them with the NumPy policy's state instead")
        if self._parts:
            return self._run_parts(acting, seed)
        obs, omask, amask, drivers = [], [], [], []
        rows = {j: b for b, j in enumerate(self._batched)} if self.batch is not None else {}
        for j, env in enumerate(self.envs):
            k, e = self.pairs[j]
            name = self.names[k]
            o, info = env.reset(seed=seed + 1000 * self.index[k] + e, options={"task": 0})
            if j in rows:  # taken in before the next episode of its task resets its data
                self.batch.take(rows[j])
            obs.append(o)
            omask.append(info["obs_mask"])
            amask.append(info["action_mask"])
            drivers.append(acting.driver(name))
        n = len(self.envs)
        horizon = self.envs[0].task.config.max_steps
        ee = np.zeros((n, horizon, 3))
        which = np.zeros((n, horizon), dtype=np.int64)
        current = np.zeros(n, dtype=np.int64)
        o_arr = np.stack(obs)
        om = np.stack(omask).astype(np.float32)
        am = np.stack(amask).astype(np.float32)
        targets = np.stack([env.task.target for env in self.envs])
        steps = None
        if UNSEEN in drivers and acting.unseen == "ik":  # step sizes of the tasks ik drives
            steps = np.stack(
                [
                    action_steps(env.task, am.shape[1])
                    if drivers[j] == UNSEEN
                    else np.ones(am.shape[1])
                    for j, env in enumerate(self.envs)
                ]
            )
        recorded = {
            j: _joint_reader(self.envs[j]) for j in range(n) if self.pairs[j][1] < self.record
        }
        joints = {j: np.zeros((horizon, self.envs[j].task.dof)) for j in recorded}
        batched = np.array(self._batched, dtype=np.int64)
        alone = self._alone if self.batch is not None else list(range(n))
        from ..rollout import episodes as whole

        if (
            self.batch is not None
            and not alone
            and steps is None
            and whole.evaluation_supported(self.batch, acting, drivers)
        ):  # every period between two macro steps in one compiled call: the same numbers
            whole.run_evaluation(self.batch, o_arr, om, am, acting, drivers, horizon, ee, which)
        else:  # period by period
            for t in range(horizon):
                actions, current = acting.act(o_arr, om, am, drivers, current, t, steps)
                which[:, t] = current
                if self.batch is not None:
                    o_arr[batched] = self.batch.step(actions[batched], outcomes=False)[0]
                    ee[batched, t] = self.batch.ee_positions()
                for j in alone:
                    o_arr[j], _, _, _, info = self.envs[j].step(actions[j])
                    ee[j, t] = info["ee_position"]
                    if j in recorded:
                        joints[j][t] = recorded[j]()
        if self.batch is not None:
            self.batch.sync()
        out: dict[str, list[Episode]] = {}
        for j in range(n):
            tail = ee[j, -LAST_POINTS:].mean(axis=0)
            name = self.names[self.pairs[j][0]]
            episode = Episode(
                name,
                ee[j],
                targets[j],
                which[j],
                float(np.linalg.norm(tail - targets[j])),
                joints.get(j),
            )
            out.setdefault(name, []).append(episode)
        return EvalResult(out, macro=acting.macro)

    def _run_parts(self, acting: NumpyPolicy, seed: int) -> EvalResult:
        """The parts' episodes, each part on a thread (MuJoCo's batches and NumPy's
        products release the GIL), gathered by task in the order of the pairs."""
        from concurrent.futures import ThreadPoolExecutor

        with ThreadPoolExecutor(len(self._parts)) as pool:
            results = list(pool.map(lambda part: part.run(acting, seed=seed), self._parts))
        out: dict[str, list[Episode]] = {}
        for result in results:  # the parts are consecutive runs of the pairs
            for name, episodes in result.episodes.items():
                out.setdefault(name, []).extend(episodes)
        return EvalResult(out, macro=acting.macro)

    def close(self) -> None:
        """Release the MuJoCo batches."""
        for part in self._parts:
            part.close()
        if self.batch is not None:
            self.batch.close()


def evaluate(
    policy: Hierarchy | NumpyPolicy,
    taskset: TaskSet,
    *,
    episodes: int,
    seed: int,
    masters: Mapping[str, Any] | None = None,
    tasks: list[str] | None = None,
    threads: int | None = None,
    record: int = 0,
) -> EvalResult:
    """Run ``episodes`` deterministic episodes of each task, from random joint states,
    all tasks and episodes side by side (:class:`Evaluator`). Masters come from
    ``masters`` by task name (default: the policy's; none for flat PPO). The first
    ``record`` episodes of each task record their joint positions (:attr:`Episode.q`)."""
    evaluator = Evaluator(taskset, episodes, tasks=tasks, threads=threads, record=record)
    try:
        return evaluator.run(policy, seed=seed, masters=masters)
    finally:
        evaluator.close()


def action_steps(task: Any, slots: int) -> np.ndarray:
    """The joint step of a unit action of ``task`` (a :class:`~modrobot.learning.envs.
    reach.ReachTask`) per joint slot, padded with ones to ``slots`` [rad or m]: its
    ``max_delta`` for revolute joints, ``max_delta_linear`` for prismatic ones.

    Raises:
        LearningError: Actions that are not linear increments (``action_mode: absolute``
            or ``action_curve: square``): no step per unit action.
    """
    cfg = task.config
    if cfg.action_mode != "delta" or cfg.action_curve != "linear":
        raise LearningError(
            f"task {task.name}: the unseen rule ik needs action_mode: delta and "
            f"action_curve: linear (got {cfg.action_mode}, {cfg.action_curve}); expected "
            "--unseen first"
        )
    out = np.ones(slots)
    out[: task.dof] = task.step_size
    return out


def _joint_reader(env: TaskSet) -> Any:
    """A function returning the joint positions of ``env``'s active task now, in its
    assembly's joint order."""
    task = env.task
    model, data = task.model, task.data
    adr = np.array([model.jnt_qposadr[model.joint(name).id] for name in task.assembly.joint_names])
    return lambda: data.qpos[adr]


def _cpus() -> int:
    """The CPUs this process may run on."""
    import os

    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def _episode_sets(taskset: TaskSet, indices: list[int], batched: list[bool]) -> list[TaskSet]:
    """:func:`one_task_set` of each task index of ``indices`` (one per episode): the first
    set of an unperturbed task made so, the others its twins (:meth:`TaskSet.twin`, the
    same set without working out its padding and spaces again). The episodes of a task
    stepped in the batches (``batched``) share one simulation data (their resets are
    taken into the batch one by one, :meth:`Evaluator.run`); those stepped alone have
    their own."""
    first: dict[int, TaskSet] = {}
    shared: dict[int, TaskSet] = {}  # the first batched set of each task: its data shared
    out = []
    for i, in_batch in zip(indices, batched, strict=True):
        if taskset.tasks[i].perturbation is not None:  # its own model: no twins
            out.append(one_task_set(taskset, i))
            continue
        if i not in first:
            made = first[i] = one_task_set(taskset, i)
        elif in_batch and i in shared:
            made = shared[i].twin(share_data=True)
        else:
            made = first[i].twin()
        if in_batch:
            shared.setdefault(i, made)
        out.append(made)
    return out


def one_task_set(taskset: TaskSet, index: int) -> TaskSet:
    """A set of a copy of task ``index`` of ``taskset`` alone, with its spaces and
    padding: the same observations as ``taskset`` gives on that task."""
    from ..envs.reach import ReachTask

    t = taskset.tasks[index]
    if t.perturbation is None:  # the model shared, nothing built again (80 for a run's)
        task = t.twin()
    else:  # a perturbed task writes its own model
        task = ReachTask(
            t.assembly, t.target_fn, config=t.config, perturbation=t.perturbation, name=t.name
        )
        task.reference = dict(t.reference)
    return TaskSet(
        [task],
        descriptor=taskset.descriptor,
        schedule="fixed",
        name=taskset.name,
        max_dof=taskset.max_dof,
    )
