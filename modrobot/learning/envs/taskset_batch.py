"""``TaskSetBatch``: several task sets stepped together, their active tasks in batches.

The active tasks of the sets are grouped by robot and configuration
(:meth:`ReachBatch.key`); each group is one :class:`ReachBatch`, stepped in one MuJoCo
call per control period. The sets' observations are padded as :meth:`TaskSet.step` pads
them. Resets stay each set's own (:meth:`TaskSet.reset`, with its random generators):
before every step the batch takes in the tasks that started an episode since the last
one, and regroups when a set switched to another task.

With ``concurrent``, the groups simulate side by side, each called from a thread of its
own: MuJoCo releases the GIL while it simulates, and a batch spread over several threads
waits for the slowest at every substep, so two robots' batches simulated at once fill
each other's idle time (an evaluation's 80 episodes of two robots: about 10 % less wall
time). The numbers do not depend on it (each group computes its own rows, as alone).
"""

from __future__ import annotations

from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor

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

    def __init__(self, members: list[int], sets: list[TaskSet], threads: int) -> None:
        self.sets = np.array(members)
        self.batch = ReachBatch([sets[i].tasks[sets[i].active] for i in members], threads)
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
        concurrent: Simulate the groups (one per robot and configuration) at the same
            time, each on a thread of its own (the caller's for the first); else one
            after the other. The same numbers either way.
    """

    def __init__(
        self, sets: Sequence[TaskSet], threads: int = 1, *, concurrent: bool = False
    ) -> None:
        self.sets = list(sets)
        self.threads = threads
        self.concurrent = concurrent
        self._pool: ThreadPoolExecutor | None = None
        self._workers = 0
        first = self.sets[0]
        self.obs_dim = int(first.layout.size)
        self._descriptor = first.layout["descriptor"].slice if first.descriptor else None
        self._groups: list[_Group] = []
        self._tasks: tuple[int, ...] = ()
        self._loaded: list[tuple[int, int] | None] = [None] * len(self.sets)
        self._cache: dict[tuple[int, ...], list[_Group]] = {}

    def _active(self) -> tuple[int, ...]:
        return tuple(id(s.tasks[s.active]) for s in self.sets)

    def _regroup(self, active: tuple[int, ...]) -> None:
        groups = self._cache.pop(active, None)
        if groups is None:
            keys: dict[object, list[int]] = {}
            for i, s in enumerate(self.sets):
                keys.setdefault(ReachBatch.key(s.tasks[s.active]), []).append(i)
            groups = [_Group(m, self.sets, self.threads) for m in keys.values()]
        if self._tasks:
            self._cache[self._tasks] = self._groups
            while len(self._cache) > CACHE:
                self._cache.pop(next(iter(self._cache)))
        self._groups, self._tasks = groups, active
        self._loaded = [None] * len(self.sets)

    def _take_resets(self) -> None:
        active = self._active()
        if active != self._tasks:
            self._regroup(active)
        for g in self._groups:
            for j, i in enumerate(g.sets.tolist()):
                task = g.batch.tasks[j]
                if self._loaded[i] != _token(task):
                    g.batch.load(j)
                    self._loaded[i] = _token(task)

    def step(
        self, actions: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """One control step of every set (the first ``dof`` entries of each action).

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
        parts = [actions[g.sets, : g.dof].astype(np.float64) for g in self._groups]
        for g, (o, r, te, tr, d) in zip(self._groups, self._step_groups(parts), strict=True):
            obs[g.sets[:, None], g.target] = o[:, g.source]
            reward[g.sets], term[g.sets], trunc[g.sets], dist[g.sets] = r, te, tr, d
            if self._descriptor is not None:
                obs[g.sets, self._descriptor] = g.descriptor
        return obs, reward, term, trunc, dist

    def _step_groups(
        self, actions: list[np.ndarray]
    ) -> list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]]:
        """:meth:`ReachBatch.step` of each group with its actions. ``concurrent``: the
        groups' physics at once (the first's on the caller's thread, the others' on the
        pool's), the rest on the caller's thread."""
        groups = self._groups
        if not self.concurrent or len(groups) == 1:
            return [g.batch.step(a) for g, a in zip(groups, actions, strict=True)]
        if self._pool is None or self._workers < len(groups) - 1:
            if self._pool is not None:
                self._pool.shutdown()
            self._workers = len(groups) - 1
            self._pool = ThreadPoolExecutor(self._workers, thread_name_prefix="batch")
        clipped = [g.batch.apply(a) for g, a in zip(groups, actions, strict=True)]
        others = [self._pool.submit(g.batch.simulate) for g in groups[1:]]
        groups[0].batch.simulate()
        for future in others:
            future.result()
        return [g.batch.outcome(a) for g, a in zip(groups, clipped, strict=True)]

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
        """Release the MuJoCo batches and the threads simulating them."""
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None
        for groups in [self._groups, *self._cache.values()]:
            for g in groups:
                g.batch.close()
        self._groups, self._cache, self._tasks = [], {}, ()
