"""``TaskSetBatch``: several task sets stepped together, their active tasks in batches.

The active tasks of the sets are grouped by robot and configuration
(:meth:`ReachBatch.key`); each group is one :class:`ReachBatch`, stepped in one MuJoCo
call per control period. The sets' observations are padded as :meth:`TaskSet.step` pads
them. Resets stay each set's own (:meth:`TaskSet.reset`, with its random generators):
before every step the batch takes in the tasks that started an episode since the last
one, and regroups when a set switched to another task.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .reach import ReachTask
from .reach_batch import ReachBatch
from .taskset import TaskSet

CACHE = 4
"""Groupings kept, with their MuJoCo batches, for when the sets switch back to them."""


def _token(task: ReachTask) -> tuple[int, int]:
    """Changes when the task starts an episode or steps on its own (the batch does not
    advance the task's own step count): then the batch takes its state in again."""
    return task._resets, task._steps


class _Group:
    """The sets whose active tasks share one :class:`ReachBatch`."""

    def __init__(
        self, members: list[int], sets: list[TaskSet], threads: int, compiled: bool
    ) -> None:
        self.members = members
        self.sets = np.array(members, dtype=np.int64)
        tasks = [sets[i].tasks[sets[i].active] for i in members]
        self.batch = ReachBatch(tasks, threads, compiled=compiled)
        task, padded = self.batch.tasks[0], sets[members[0]]
        fields = task.layout.fields
        self.source = np.concatenate([np.arange(f.start, f.start + f.size) for f in fields])
        self.target = np.concatenate(
            [padded.layout[f.name].start + np.arange(f.size) for f in fields]
        )
        self.dof = task.dof
        self.descriptor = np.stack([sets[i].descriptor_of(sets[i].active) for i in members])


class TaskSetBatch:
    """Task sets stepped together: :meth:`TaskSet.step` of each, in MuJoCo batches.

    Resets through the sets themselves are taken in. To step a set by hand, :meth:`sync`
    first (its task holds the state of its last reset until then); the batch takes in
    what the set did on its own at the next :meth:`step`.

    Args:
        sets: Task sets with equal layouts (built by one factory, say).
        threads: MuJoCo threads per batch, the caller's included.
        compiled: Step the batches with compiled kernels (:class:`ReachBatch`'s
            ``compiled``), the padding and scatter included: the same numbers.
    """

    def __init__(
        self, sets: Sequence[TaskSet], threads: int = 1, *, compiled: bool = False
    ) -> None:
        self.sets = list(sets)
        self.threads = threads
        self.compiled = compiled
        first = self.sets[0]
        self.obs_dim = int(first.layout.size)
        self._descriptor = first.layout["descriptor"].slice if first.descriptor else None
        self._groups: list[_Group] = []
        self._tasks: tuple[int, ...] = ()
        self._loaded: list[tuple[int, int] | None] = [None] * len(self.sets)
        self._cache: dict[tuple[int, ...], list[_Group]] = {}
        self._where: dict[int, tuple[_Group, int]] = {}  # set -> its group, row there

    def _active(self) -> tuple[int, ...]:
        return tuple([id(s.tasks[s.active]) for s in self.sets])

    def _regroup(self, active: tuple[int, ...]) -> None:
        groups = self._cache.pop(active, None)
        if groups is None:
            keys: dict[object, list[int]] = {}
            for i, s in enumerate(self.sets):
                keys.setdefault(ReachBatch.key(s.tasks[s.active]), []).append(i)
            groups = [_Group(m, self.sets, self.threads, self.compiled) for m in keys.values()]
        if self._tasks:
            self._cache[self._tasks] = self._groups
            while len(self._cache) > CACHE:
                self._cache.pop(next(iter(self._cache)))
        self._groups, self._tasks = groups, active
        self._loaded = [None] * len(self.sets)
        self._where = {i: (g, j) for g in groups for j, i in enumerate(g.members)}

    def _take_resets(self) -> None:
        active = self._active()
        if active != self._tasks:
            self._regroup(active)
        loaded = self._loaded
        for g in self._groups:
            for j, (i, task) in enumerate(zip(g.members, g.batch.tasks, strict=True)):
                if loaded[i] != (task._resets, task._steps):  # _token(task), inlined
                    g.batch.load(j)
                    loaded[i] = _token(task)

    def take(self, i: int) -> None:
        """Take set ``i``'s state into the batch now (after its reset, say), rather than
        at the next :meth:`step`: its task's simulation data may then be written before
        that (tasks sharing it, :meth:`ReachTask.twin`'s ``share_data``)."""
        active = self._active()
        if active != self._tasks:
            self._regroup(active)
        group, j = self._where[i]
        group.batch.load(j)
        self._loaded[i] = _token(group.batch.tasks[j])

    def step(
        self, actions: np.ndarray, *, outcomes: bool = True
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """One control step of every set (the first ``dof`` entries of each action);
        ``outcomes``: as :meth:`ReachBatch.step`'s.

        Returns:
            ``(obs, reward, terminated, truncated, distance)``, obs padded, float32.
        """
        self._take_resets()
        n = len(self.sets)
        obs = np.zeros((n, self.obs_dim), dtype=np.float32)
        reward = np.empty(n)
        term = np.zeros(n, dtype=bool)
        trunc = np.zeros(n, dtype=bool)
        dist = np.empty(n)
        actions = np.asarray(actions)
        if self.compiled:
            start = -1 if self._descriptor is None else int(self._descriptor.start or 0)
            results = (reward, term, trunc, dist)
            for g in self._groups:
                g.batch.step_into(
                    actions, g.sets, obs, results, g.source, g.target, g.descriptor, start
                )
            return obs, reward, term, trunc, dist
        for g in self._groups:
            a = actions[g.sets, : g.dof].astype(np.float64)
            o, r, te, tr, d = g.batch.step(a, outcomes=outcomes)
            obs[g.sets[:, None], g.target] = o[:, g.source]
            reward[g.sets], term[g.sets], trunc[g.sets], dist[g.sets] = r, te, tr, d
            if self._descriptor is not None:
                obs[g.sets, self._descriptor] = g.descriptor
        return obs, reward, term, trunc, dist

    def ee_positions(self) -> np.ndarray:
        """Every set's end-effector position after the last :meth:`step`, (n, 3) [m]."""
        out = np.zeros((len(self.sets), 3))
        for g in self._groups:
            out[g.sets] = g.batch.ee_positions()
        return out

    def sync(self) -> None:
        """Write the batches' state back into the sets' active tasks."""
        for g in self._groups:
            for j, i in enumerate(g.sets.tolist()):
                task = g.batch.tasks[j]
                if self._loaded[i] == _token(task):
                    g.batch.store(j)
                    self._loaded[i] = _token(task)

    def close(self) -> None:
        """Release the MuJoCo batches."""
        for groups in [self._groups, *self._cache.values()]:
            for g in groups:
                g.batch.close()
        self._groups, self._cache, self._tasks, self._where = [], {}, (), {}
