"""Evaluation of a trained hierarchy: final distances per configuration and target, success
rates, the masters' sub-policy sequences and how consistent they are.

The final distance of an episode is the paper's measure: the distance from the target of
the mean of the last 10 end-effector positions.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..envs.taskset import TaskSet
from ..mlsh.networks import Master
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
    """

    task: str
    ee: np.ndarray
    target: np.ndarray
    subpolicies: np.ndarray
    final_distance: float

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


def evaluate(
    policy: Hierarchy,
    taskset: TaskSet,
    *,
    episodes: int,
    seed: int,
    masters: dict[str, Master] | None = None,
    make_taskset: Callable[[], TaskSet] | None = None,
    tasks: list[str] | None = None,
    copies: list[TaskSet] | None = None,
) -> EvalResult:
    """Run ``episodes`` deterministic episodes of each task, from random joint states.

    Episodes of a task run side by side (one task-set copy each) so the networks act on
    batches. Masters come from ``masters`` by task name (none for flat PPO). ``copies``
    (``episodes - 1`` copies of ``taskset``, reused between calls) saves building them.
    """
    masters = masters if masters is not None else policy.masters
    factory = make_taskset or (lambda: copy_taskset(taskset))
    if copies is None or len(copies) != episodes - 1:
        copies = [factory() for _ in range(episodes - 1)]
    sets = [taskset, *copies]
    names = tasks or taskset.task_names
    out: dict[str, list[Episode]] = {}
    for name in names:
        index = taskset.index(name)
        obs, masks, amasks = [], [], []
        for e, ts in enumerate(sets):
            o, info = ts.reset(seed=seed + 1000 * index + e, options={"task": index})
            obs.append(o)
            masks.append(info["obs_mask"])
            amasks.append(info["action_mask"])
        horizon = sets[0].task.config.max_steps
        ee = np.zeros((episodes, horizon, 3))
        which = np.zeros((episodes, horizon), dtype=int)
        current = np.zeros(episodes, dtype=np.int64)
        master = masters.get(name) if policy.k > 1 else None  # None: sub-policy 0
        m_list = [master] * episodes
        o_arr = np.stack(obs)
        om, am = np.stack(masks).astype(np.float32), np.stack(amasks).astype(np.float32)
        targets = np.zeros((episodes, 3))
        for t in range(horizon):
            actions, current = policy.act(o_arr, om, am, m_list, current, t)
            which[:, t] = current
            new_obs = []
            for e, ts in enumerate(sets):
                o, _, _, _, info = ts.step(actions[e])
                new_obs.append(o)
                ee[e, t] = info["ee_position"]
                targets[e] = info["target"]
            o_arr = np.stack(new_obs)
        eps = []
        for e in range(episodes):
            tail = ee[e, -LAST_POINTS:].mean(axis=0)
            eps.append(
                Episode(name, ee[e], targets[e], which[e], float(np.linalg.norm(tail - targets[e])))
            )
        out[name] = eps
    return EvalResult(out, macro=policy.macro)


def copy_taskset(taskset: TaskSet) -> TaskSet:
    from ..envs.reach import ReachTask

    tasks = [
        ReachTask(
            t.assembly, t.target_fn, config=t.config, perturbation=t.perturbation, name=t.name
        )
        for t in taskset.tasks
    ]
    return TaskSet(
        tasks,
        descriptor=taskset.descriptor,
        schedule="fixed",
        name=taskset.name,
        max_dof=taskset.max_dof,
    )
