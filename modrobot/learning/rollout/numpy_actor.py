"""Fast rollouts: task sets stepped in lockstep, and the policy evaluated in NumPy.

gymnasium's vector environments work with task sets (see the tests), but for training
the per-step cost matters more than generality: ``TaskVector`` steps its task sets
directly (no info merging), and ``NumpyActor`` runs the small networks in NumPy from a
snapshot of their weights, which is several times faster than torch for batches of a
few observations. Randomness comes from one NumPy generator, saved with checkpoints.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import torch

from ..envs.reach_batch import available
from ..envs.taskset import TaskSet
from ..envs.taskset_batch import TaskSetBatch
from ..mlsh.forward import NUMPY, joint_mean
from ..mlsh.networks import (
    LOG_2PI,
    Critic,
    JointSubPolicies,
    Master,
    SubPolicies,
)
from ..mlsh.numpy_policy import JointWeights, mlp_forward
from . import episodes


class TaskVector:
    """``n`` task sets stepped in lockstep; an episode that ends restarts on the same task.

    The sets' active tasks are stepped in MuJoCo batches
    (:class:`~modrobot.learning.envs.taskset_batch.TaskSetBatch`: one call per control
    period for all the tasks of one robot, observations and rewards computed for all at
    once), with the numbers of :meth:`TaskSet.step` on each set, to the bit. Without
    ``mujoco.batch`` (MuJoCo < 4.1), or with ``batched=False``, each set steps itself.
    Resets are always the sets' own.

    Args:
        factory: Builds one task set.
        n: Number of task sets.
        threads: MuJoCo threads stepping the batches, the caller's included (the numbers
            do not depend on it).
        batched: Step in MuJoCo batches when MuJoCo has them.
        compiled: Step the batches with compiled kernels (numba, the GIL released while
            they run; the same numbers).
    """

    def __init__(
        self,
        factory: Callable[[], TaskSet],
        n: int,
        *,
        threads: int = 1,
        batched: bool = True,
        compiled: bool = False,
    ) -> None:
        first = factory()
        # twins of the first set (the compiled models, spaces and bounds shared, nothing
        # built again), unless a task is perturbed (it writes its own model)
        perturbed = any(t.perturbation is not None for t in first.tasks)
        self.sets = [first] + [factory() if perturbed else first.twin() for _ in range(n - 1)]
        self.n = n
        self.obs_dim = int(first.layout.size)
        self.act_dim = int(first.max_dof)
        self.tasks = [0] * n
        batch = batched and available()
        self.batch = TaskSetBatch(self.sets, threads, compiled=compiled) if batch else None
        """The batched stepper, or ``None`` when each set steps itself."""

    def obs_masks(self) -> np.ndarray:
        """Observation mask of each set's task, (n, obs_dim)."""
        return np.stack([s.obs_mask(t) for s, t in zip(self.sets, self.tasks, strict=True)])

    def action_masks(self) -> np.ndarray:
        """Action mask of each set's task, (n, act_dim)."""
        return np.stack([s.action_mask(t) for s, t in zip(self.sets, self.tasks, strict=True)])

    def reset(self, tasks: Sequence[int], seed: int) -> np.ndarray:
        """Start an episode of task ``tasks[i]`` in set ``i`` (seeded ``seed + i``)."""
        self.tasks = [int(t) for t in tasks]
        obs = np.empty((self.n, self.obs_dim), dtype=np.float32)
        for i, (s, t) in enumerate(zip(self.sets, self.tasks, strict=True)):
            obs[i], _ = s.reset(seed=seed + i, options={"task": t})
        return obs

    def step(
        self, actions: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """One control step of every set.

        Returns:
            ``(obs, reward, terminated, truncated, distance, final_obs)``: where an
            episode ended, ``obs`` is the next episode's first observation and
            ``final_obs`` the last one of the ended episode (elsewhere equal to ``obs``).
        """
        if self.batch is not None:
            obs, reward, term, trunc, dist = self.batch.step(actions)
        else:
            n = self.n
            obs = np.empty((n, self.obs_dim), dtype=np.float32)
            reward = np.empty(n)
            term = np.zeros(n, dtype=bool)
            trunc = np.zeros(n, dtype=bool)
            dist = np.empty(n)
            for i, s in enumerate(self.sets):
                o, r, te, tr, info = s.step(actions[i])
                obs[i], reward[i], term[i], trunc[i], dist[i] = o, r, te, tr, info["distance"]
        final = obs.copy()
        for i in np.flatnonzero(term | trunc).tolist():
            obs[i], _ = self.sets[i].reset(options={"task": self.tasks[i]})
        return obs, reward, term, trunc, dist, final

    def sync(self) -> None:
        """Bring the sets' tasks up to date with the batches (for their own ``step``)."""
        if self.batch is not None:
            self.batch.sync()

    def close(self) -> None:
        """Release the MuJoCo batches' threads."""
        if self.batch is not None:
            self.batch.close()


def _np(t: torch.Tensor) -> np.ndarray:
    return t.detach().cpu().numpy().astype(np.float64)


def _np32(t: torch.Tensor) -> np.ndarray:
    return t.detach().cpu().numpy().astype(np.float32)


def _mlp(net: torch.nn.Sequential) -> list[tuple[np.ndarray, np.ndarray]]:
    layers: list[Any] = [net[i] for i in (0, 2, 4)]
    return [(_np(layer.weight).T, _np(layer.bias)) for layer in layers]


class NumpyActor:
    """A NumPy snapshot of the sub-policies and critic (refresh after each update).

    Args:
        subs: The sub-policies.
        critic: The low-level critic.
        compiled: Run :meth:`mean`, :meth:`act_with_noise` and :meth:`value` as compiled
            kernels (:mod:`~modrobot.learning.mlsh._forward_kernel`: numba, loaded here;
            each row on its own, without the GIL) instead of NumPy: the same numbers to
            rounding (sums in another order), each row's independent of its batch. The
            joint-by-joint means are 0 on the padded slots (``mask`` 0: as in training,
            :func:`~modrobot.learning.mlsh.forward.joint_mean_real`), whose work is
            skipped.
    """

    def __init__(
        self, subs: SubPolicies | JointSubPolicies, critic: Critic, *, compiled: bool = False
    ) -> None:
        self.w1, self.b1 = _np(subs.w1), _np(subs.b1)
        self.w2, self.b2 = _np(subs.w2), _np(subs.b2)
        w3, b3 = subs.heads()
        self.w3, self.b3 = _np(w3), _np(b3)
        self.log_std = _np(subs.log_std)
        self.critic = _mlp(critic.v)
        self.joint: JointWeights | None = None
        if isinstance(subs, JointSubPolicies):
            # in float32, torch's own weights (the float64 copies hold the same values):
            # the forward runs about 2.4x faster than in float64 (float32 tanh, products)
            self.joint = JointWeights(
                subs.joint_index.numpy(),
                subs.global_index.numpy(),
                _np32(subs.sign),
                _np32(subs.scaled),
                subs.error_inputs.numpy(),
                self.w1.astype(np.float32),
                self.b1.astype(np.float32),
                self.w2.astype(np.float32),
                self.b2.astype(np.float32),
                self.w3.astype(np.float32),
                self.b3.astype(np.float32),
            )
        self.compiled = compiled
        """Whether the compiled kernels run (see the class docstring)."""
        if compiled:
            _kernels().warm()  # numba's import and the kernels' load, once, here
            self._critic = _stacked(self.critic)
            if self.joint is not None:  # C order: the kernels' loops vectorize (2.4x)
                self._joint_c = _kernels().joint_arguments(self.joint)

    def mean(self, x: np.ndarray, which: np.ndarray, mask: np.ndarray | None = None) -> np.ndarray:
        """Mean action of sub-policy ``which[i]`` at ``x[i]`` (``mask``: the real joints,
        for joint-by-joint sub-policies, which run
        :func:`~modrobot.learning.mlsh.forward.joint_mean` as in training)."""
        if self.compiled:
            return self._compiled_mean(x, which, mask)
        if self.joint is not None:  # in float32 (the actions are float32 anyway)
            mu: np.ndarray = joint_mean(NUMPY, self.joint, x.astype(np.float32), which, mask)
            return mu.astype(np.float64)
        if self.w1.shape[0] == 1:  # shared trunk
            h = np.tanh(x @ self.w1[0] + self.b1[0])
            h = np.tanh(h @ self.w2[0] + self.b2[0])
        else:
            h = np.tanh(np.einsum("bi,bih->bh", x, self.w1[which]) + self.b1[which])
            h = np.tanh(np.einsum("bi,bih->bh", h, self.w2[which]) + self.b2[which])
        out: np.ndarray = np.einsum("bi,bih->bh", h, self.w3[which]) + self.b3[which]
        return out

    def sample(
        self, x: np.ndarray, which: np.ndarray, mask: np.ndarray, rng: np.random.Generator
    ) -> tuple[np.ndarray, np.ndarray]:
        """Sampled actions (zero where masked) and their log-probabilities."""
        noise = rng.standard_normal((len(x), self.w3.shape[2]))
        return self.act_with_noise(x, which, mask, noise)

    def act_with_noise(
        self, x: np.ndarray, which: np.ndarray, mask: np.ndarray, noise: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Actions ``mu + std * noise`` (zero where masked) and their log-probabilities."""
        if self.compiled:
            return self._compiled_act(x, which, mask, noise)
        mu = self.mean(x, which, mask)
        log_std = self.log_std[which]
        action = (mu + np.exp(log_std) * noise) * mask
        logp = ((-0.5 * noise * noise - log_std - 0.5 * LOG_2PI) * mask).sum(-1)
        return action.astype(np.float32), logp

    def value(self, x: np.ndarray) -> np.ndarray:
        """Low-level critic's values."""
        if self.compiled:
            zero = np.zeros(len(x), dtype=np.int64)
            values: np.ndarray = _kernels().mlp(_rows(x), *self._critic, zero, zero)
            return values[:, 0]
        return mlp_forward(self.critic, x)[:, 0]

    def _trunks(self, which: np.ndarray) -> np.ndarray:
        """The hidden layers of each row: its sub-policy's, or the shared trunk's."""
        return np.zeros(len(which), dtype=np.int64) if self.w1.shape[0] == 1 else which

    def _compiled_mean(
        self, x: np.ndarray, which: np.ndarray, mask: np.ndarray | None
    ) -> np.ndarray:
        k = _kernels()
        which = np.ascontiguousarray(which, dtype=np.int64)
        if self.joint is not None:
            mu: np.ndarray = k.joint_means(self._joint_c, x, which, mask)
            return mu
        weights = (self.w1, self.b1, self.w2, self.b2, self.w3, self.b3)
        out: np.ndarray = k.mlp(_rows(x), *weights, self._trunks(which), which)
        return out

    def _compiled_act(
        self, x: np.ndarray, which: np.ndarray, mask: np.ndarray, noise: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        k = _kernels()
        which = np.ascontiguousarray(which, dtype=np.int64)
        noise = np.ascontiguousarray(noise, dtype=np.float64)
        if self.joint is not None:
            x32 = np.ascontiguousarray(x, dtype=np.float32)
            m32 = np.ascontiguousarray(mask, dtype=np.float32)
            got: tuple[np.ndarray, np.ndarray] = k.joint_gaussian(
                x32, *self._joint_c, which, self.log_std, noise, m32
            )
            return got
        weights = (self.w1, self.b1, self.w2, self.b2, self.w3, self.b3)
        trunk = self._trunks(which)
        got = k.mlp_gaussian(
            _rows(x), *weights, trunk, which, self.log_std, noise, _rows(mask, np.float32)
        )
        return got


class NumpyMaster:
    """A NumPy snapshot of one master.

    Args:
        master: The master.
        compiled: Run :meth:`choose` and :meth:`value` as compiled kernels (as
            :class:`NumpyActor`'s ``compiled``): the same choices for the same draws.
    """

    def __init__(self, master: Master, *, compiled: bool = False) -> None:
        self.pi = _mlp(master.pi)
        self.v = _mlp(master.v)
        self.compiled = compiled
        """Whether the compiled kernels run."""
        if compiled:
            _kernels().warm()
            self._pi = [a for layer in self.pi for a in map(np.ascontiguousarray, layer)]
            self._v = _stacked(self.v)

    def choose(self, x: np.ndarray, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """Sampled sub-policy indices and their log-probabilities."""
        if self.compiled:
            u = rng.random(len(x))
            got: tuple[np.ndarray, np.ndarray] = _kernels().choose(_rows(x), *self._pi, u)
            return got
        logits = mlp_forward(self.pi, x)
        logits = logits - logits.max(-1, keepdims=True)
        logp_all = logits - np.log(np.exp(logits).sum(-1, keepdims=True))
        p = np.exp(logp_all)
        u = rng.random(len(x))[:, None]
        k = np.minimum((np.cumsum(p, -1) < u).sum(-1), p.shape[1] - 1)
        return k, logp_all

    def value(self, x: np.ndarray) -> np.ndarray:
        """The master critic's values."""
        if self.compiled:
            zero = np.zeros(len(x), dtype=np.int64)
            values: np.ndarray = _kernels().mlp(_rows(x), *self._v, zero, zero)
            return values[:, 0]
        return mlp_forward(self.v, x)[:, 0]


def _kernels() -> Any:
    """The compiled kernels' module (importing numba: only the compiled paths call it)."""
    from ..mlsh import _forward_kernel

    return _forward_kernel


def _stacked(layers: list[tuple[np.ndarray, np.ndarray]]) -> list[np.ndarray]:
    """An MLP's layers as :func:`~modrobot.learning.mlsh._forward_kernel.mlp` reads them:
    one network of a stack (a leading axis of 1), contiguous."""
    return [np.ascontiguousarray(a)[None] for layer in layers for a in layer]


def _rows(x: np.ndarray, dtype: Any = None) -> np.ndarray:
    """``x`` as a contiguous 2-D array (float32 observations stay float32)."""
    return np.ascontiguousarray(x, dtype=dtype)


def env_generators(seed: int, iteration: int, envs: Sequence[int]) -> list[np.random.Generator]:
    """One random generator per environment and iteration: the same numbers whichever
    process steps that environment."""
    return [np.random.default_rng([seed, iteration, e]) for e in envs]


def collect(
    envs: TaskVector,
    tasks: Sequence[int],
    env_ids: Sequence[int],
    actor: NumpyActor,
    masters: Sequence[NumpyMaster | None],
    normalizer: Any,
    *,
    seed: int,
    iteration: int,
    horizon: int,
    macro: int,
    k: int,
    random_subpolicy: float,
    values: bool = True,
    whole_episodes: bool = True,
) -> dict[str, np.ndarray]:
    """One episode in each of ``envs``: the raw material of an iteration.

    Everything random comes from per-environment generators (:func:`env_generators`), so
    splitting the environments among processes gives the same data.

    Args:
        envs: The environments (a slice of the run's).
        tasks: Task of each environment.
        env_ids: Global index of each environment (for seeding).
        actor: Sub-policies and critic.
        masters: Master of each environment (``None``: always sub-policy 0).
        normalizer: The observation normalizer (read only).
        seed: The run's seed.
        iteration: The iteration (for seeding).
        horizon: Control steps per episode.
        macro: Steps between master decisions.
        k: Number of sub-policies.
        random_subpolicy: Probability of replacing a master's choice by a random one.
        values: Evaluate the critic (``value``, ``last_value``; else zeros: for a
            caller that evaluates it on a larger batch, as :func:`~.collectors.
            join_slices` does).
        whole_episodes: Run the episodes in compiled code from the first control period
            to the last where :func:`~.episodes.supported` (the same arrays, to the bit);
            ``False``: period by period, from here.

    Returns:
        Arrays indexed ``[step, env]`` (``[macro step, env]`` for the ``m_*`` ones):
        raw and normalized observations, actions, log-probabilities, values, rewards
        (unscaled), terminations, sub-policies; master decisions; bootstrap values and
        the normalized observations they read (``last_x``); the mean distance over the
        last 10 steps.
    """
    n = envs.n
    gens = env_generators(seed, iteration, env_ids)
    reset_seed = int(np.random.default_rng([seed, iteration]).integers(2**31 - 10_000))
    obs = np.empty((n, envs.obs_dim), dtype=np.float32)
    envs.tasks = [int(t) for t in tasks]
    for i, (s, t) in enumerate(zip(envs.sets, envs.tasks, strict=True)):
        obs[i], _ = s.reset(seed=reset_seed + int(env_ids[i]), options={"task": t})
    omask = envs.obs_masks().astype(np.float32)
    amask = envs.action_masks().astype(np.float32)
    n_macro = -(-horizon // macro)
    out: dict[str, np.ndarray] = {
        "raw": np.zeros((horizon, n, envs.obs_dim)),
        "x": np.zeros((horizon, n, envs.obs_dim), dtype=np.float32),
        "act": np.zeros((horizon, n, envs.act_dim), dtype=np.float32),
        "logp": np.zeros((horizon, n)),
        "value": np.zeros((horizon, n)),
        "reward": np.zeros((horizon, n)),
        "term": np.zeros((horizon, n), dtype=bool),
        "done": np.zeros((horizon, n), dtype=bool),
        "which": np.zeros((horizon, n), dtype=np.int64),
        "m_x": np.zeros((n_macro, n, envs.obs_dim), dtype=np.float32),
        "m_k": np.zeros((n_macro, n), dtype=np.int64),
        "m_logp": np.zeros((n_macro, n)),
        "m_val": np.zeros((n_macro, n)),
        "omask": omask,
        "amask": amask,
    }
    if whole_episodes and episodes.supported(envs, actor, masters, horizon):
        episodes.run_episodes(
            envs, obs, omask, amask, out, gens, actor, masters, normalizer,
            horizon=horizon, macro=macro, k=k, random_subpolicy=random_subpolicy,
            values=values,
        )  # fmt: skip
        return out
    current = np.zeros(n, dtype=np.int64)
    recent = []
    normalize = normalizer.frozen(compiled=actor.compiled)  # constant during the rollout
    x = normalize(obs, omask)
    final = obs
    for t in range(horizon):
        if t % macro == 0:
            m = t // macro
            out["m_x"][m] = x
            for i, nm in enumerate(masters):
                if nm is None:
                    continue
                g = gens[i]
                ki, logp_all = nm.choose(x[i : i + 1], g)
                choice = int(ki[0])
                if g.random() < random_subpolicy:
                    choice = int(g.integers(k))
                out["m_k"][m, i] = choice
                out["m_logp"][m, i] = logp_all[0, choice]
                out["m_val"][m, i] = nm.value(x[i : i + 1])[0]
            current = out["m_k"][m].copy()
            # the period's noise at once, each generator's draws in their order
            span = min(macro, horizon - t)
            block = np.stack([g.standard_normal((span, envs.act_dim)) for g in gens], 1)
        noise = block[t % macro]
        action, logp = actor.act_with_noise(x, current, amask, noise)
        out["raw"][t] = obs
        out["x"][t] = x
        out["act"][t] = action
        out["logp"][t] = logp
        if values:
            out["value"][t] = actor.value(x)
        out["which"][t] = current
        obs, reward, term, trunc, dist, final = envs.step(action)
        out["reward"][t] = reward
        out["term"][t] = term
        out["done"][t] = term | trunc
        if t >= horizon - 10:
            recent.append(dist)
        x = normalize(obs, omask)
    xf = normalize(final, omask)
    out["last_x"] = xf  # what the bootstrap values read (recomputed: overlap_collect)
    out["last_value"] = actor.value(xf) if values else np.zeros(n)
    out["last_mvalue"] = np.array(
        [nm.value(xf[i : i + 1])[0] if nm is not None else 0.0 for i, nm in enumerate(masters)]
    )
    out["final_distance"] = mean_rows(recent, n)
    return out


def mean_rows(rows: Sequence[np.ndarray], n: int) -> np.ndarray:
    """The mean of ``rows`` (arrays of ``n``), added in order, each column on its own:
    ``np.mean(rows, axis=0)``'s numbers for ``n`` above 1, whatever ``n`` (for one column,
    NumPy sums pairwise instead)."""
    if not rows:
        return np.zeros(n)
    total = np.array(rows[0], dtype=np.float64)
    for r in rows[1:]:
        total += r
    out: np.ndarray = total / len(rows)
    return out
