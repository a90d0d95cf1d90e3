"""Rollouts on a Ray cluster: the run's environments split among Ray actors.

Each worker is a Ray actor holding the task sets of a contiguous slice of the run's
``num_envs`` environments. Every iteration the learner puts the policy snapshot
(:class:`~modrobot.learning.rollout.numpy_actor.NumpyActor`, the masters, the observation
normalizer: plain NumPy) into the object store once, every worker runs
:func:`~modrobot.learning.rollout.collectors.collect_slice` for its global environment ids, and
the learner joins the slices in environment order. Reward scaling, normalizer updates and
the PPO updates stay on the learner, as with :class:`~.collectors.LocalCollector`.

Same seed, same numbers: :func:`~modrobot.learning.rollout.numpy_actor.collect` draws its randomness
from per-environment generators and reseeds each environment from (seed, iteration, env
id) at the start of every iteration, so the trajectories do not depend on the split.
Two outputs of ``collect`` are computed over the whole batch at once, and NumPy's BLAS
kernels round a row differently depending on the number of rows (the critic's
``(n, h) @ (h, 1)`` product of the values and of the bootstrap values): the workers
send the normalized observations those read, and the learner evaluates the critic over
the joined batch exactly as ``LocalCollector`` does (the other outputs, the final
distances included, are each environment's own). A Ray run thus ends with the same
weights as a local one, to the bit, when every worker runs the same CPU kernels as the
learner (one machine, or identical nodes with identical software); on mixed hardware
the runs agree statistically, not bitwise.

Faults: a worker whose actor dies (killed, crashed, its node lost) is replaced by a new
actor for the same slice, and the slice is collected again for the same iteration, which
gives the same data; after ``max_retries`` failures of one slice in one iteration the run
stops with a :class:`~modrobot.errors.LearningError` (the last checkpoint is intact:
resume it, on either backend).

This module imports ``ray`` only when a :class:`RayCollector` is made: the local backend
never loads it.
"""

from __future__ import annotations

import contextlib
import logging
import os
import re
import socket
from collections.abc import Sequence
from typing import Any

import numpy as np

from ...errors import LearningError, ModrobotError
from ..mlsh.train_config import TrainConfig
from .collectors import collect_slice, join_slices, make_taskset_factory, warm_kernels
from .numpy_actor import NumpyActor, NumpyMaster, TaskVector

MAX_RETRIES = 3
"""Failures of one slice in one iteration before the run gives up."""
START_TIMEOUT = 300.0
"""Seconds a new worker may take to be scheduled and build its task sets [s]."""
CONNECT_TIMEOUT = 5.0
"""Seconds to wait for a TCP connection to a cluster's address [s]."""

LOG = logging.getLogger(__name__)


def import_ray() -> Any:
    """The ``ray`` module, or a clear error saying how to install it."""
    try:
        import ray
    except ImportError:
        raise LearningError(
            "--backend ray: the ray package is not installed (pip install 'modrobot[ray]')"
        ) from None
    return ray


def split_envs(num_envs: int, workers: int) -> list[range]:
    """Contiguous slices of ``range(num_envs)`` for ``workers`` workers, in order, their
    sizes differing by at most one."""
    if not 1 <= workers <= num_envs:
        raise LearningError(
            f"--workers: expected 1 to num_envs ({num_envs}) rollout workers, got {workers}"
        )
    base, extra = divmod(num_envs, workers)
    out, start = [], 0
    for w in range(workers):
        size = base + (w < extra)
        out.append(range(start, start + size))
        start += size
    return out


def _check_reachable(address: str) -> None:
    """Fail fast (Ray itself retries for minutes) when nothing listens at ``address``."""
    hostport = address.removeprefix("ray://")
    host, sep, port = hostport.rpartition(":")
    host = host.strip("[]")  # [::1]:6379
    if not sep or not host or not port.isdigit():
        raise LearningError(
            f"--address: expected HOST:PORT, ray://HOST:PORT or auto, got {address!r}"
        )
    try:
        socket.create_connection((host, int(port)), timeout=CONNECT_TIMEOUT).close()
    except OSError as e:
        reason = e.strerror or type(e).__name__
        raise LearningError(
            f"--address {address}: no Ray cluster reachable there ({reason}); start one with "
            "'ray start --head --port=6379' or check the address"
        ) from None


def connect(address: str | None) -> bool:
    """Join the Ray cluster at ``address`` (``None``: start a local instance).

    A Ray instance already initialised in this process is used as it is.

    Args:
        address: ``HOST:PORT`` of a cluster's head (``ray start --head``), ``ray://HOST:PORT``
            (Ray Client), ``auto`` (the cluster this machine belongs to), or ``None``.

    Returns:
        Whether this call started Ray (then :meth:`RayCollector.close` shuts it down).

    Raises:
        LearningError: ray is not installed, or the address cannot be reached.
    """
    ray = import_ray()
    if address not in (None, "auto"):
        _check_reachable(str(address))
    if ray.is_initialized():
        return False
    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")  # no reports leave the machine
    try:
        ray.init(address=address, include_dashboard=False, logging_level=logging.WARNING)
    except (ConnectionError, RuntimeError, ValueError) as e:
        where = address or "a local instance"
        reason = " ".join(str(e).split())[:200]
        raise LearningError(
            f"--address: could not start or join Ray at {where} ({reason})"
        ) from None
    return True


def _last_line(error: BaseException) -> str:
    """The last line of an error's text (Ray's hold a traceback; its end is the cause)."""
    text = re.sub(r"\x1b\[[0-9;]*m", "", str(error))
    lines = [line.strip() for line in text.splitlines() if line.strip()]
    return lines[-1][:200] if lines else type(error).__name__


class RolloutWorker:
    """The body of one Ray actor: the environments ``env_ids`` of the run, stepped by the
    compiled kernels (as the local collector steps them: the same numbers to the bit),
    loaded before the worker reports ready, so that its first collection does not wait
    for them.

    Setup errors (a task file missing on this node, say) are kept and reported by
    :meth:`ready` instead of killing the actor, so that the learner can say what failed.

    Args:
        cfg: The run's settings.
        env_ids: The global ids of this worker's environments.
    """

    def __init__(self, cfg: TrainConfig, env_ids: range) -> None:
        self.cfg = cfg
        self.env_ids = env_ids
        self.error: str | None = None
        self.horizon = 0
        try:
            factory = make_taskset_factory(cfg)
            self.envs = TaskVector(factory, len(env_ids), compiled=True)
            self.horizon = int(self.envs.sets[0].tasks[0].config.max_steps)
            warm_kernels(policy=cfg.compiled_policy)
        except ModrobotError as e:
            self.error = str(e)

    def ready(self) -> dict[str, Any]:
        """Setup outcome: ``error`` (``None`` if fine), ``horizon``, ``pid``, ``node``."""
        return {
            "error": self.error,
            "horizon": self.horizon,
            "pid": os.getpid(),
            "node": socket.gethostname(),
        }

    def collect(
        self,
        payload: tuple[NumpyActor, Sequence[NumpyMaster | None], Any],
        tasks: Sequence[int],
        iteration: int,
    ) -> dict[str, np.ndarray]:
        """One episode in each of this worker's environments.

        Args:
            payload: ``(actor, masters of all the run's environments, normalizer)``.
            tasks: The task of each of this worker's environments.
            iteration: The iteration (for seeding).

        Returns:
            The :func:`~.numpy_actor.collect` arrays, without the batch-wide ``value`` and
            ``last_value`` (the learner evaluates them at ``x`` and ``last_x``).
        """
        actor, masters, normalizer = payload
        ids = self.env_ids
        try:
            part = collect_slice(
                self.envs,
                ids,
                tasks,
                actor,
                masters[ids.start : ids.stop],
                normalizer,
                iteration,
                self.cfg,
                self.horizon,
                values=False,  # the driver evaluates the critic on the joined batch
            )
        except ModrobotError as e:  # as a LearningError: its one-argument form pickles
            raise LearningError(str(e)) from None
        for key in ("value", "last_value"):
            del part[key]
        return part


class RayCollector:
    """Rollouts on Ray actors; the learner joins their slices in environment order.

    Args:
        cfg: The run's settings.
        horizon: Control steps per episode (``None``: as the workers' task sets say).
        workers: Number of Ray actors (default: the CPUs the cluster reports, at most
            ``num_envs``); each takes one CPU.
        address: Cluster to join (see :func:`connect`; ``None``: start a local instance).
        max_retries: Replacements of one slice's worker per iteration before giving up.

    Raises:
        LearningError: ray missing, cluster unreachable, bad worker count, or a worker
            that cannot build its task sets.
    """

    def __init__(
        self,
        cfg: TrainConfig,
        horizon: int | None = None,
        workers: int | None = None,
        address: str | None = None,
        *,
        max_retries: int = MAX_RETRIES,
    ) -> None:
        self.cfg = cfg
        self.max_retries = max_retries
        self.actors: list[Any] = []
        self._ray = import_ray()
        self._owns_ray = connect(address)
        try:
            cpus = int(self._ray.cluster_resources().get("CPU", 0))
            if workers is None:
                workers = max(1, min(cpus, cfg.num_envs))
            elif workers > cpus:
                raise LearningError(
                    f"--workers {workers}: the Ray cluster has {cpus} CPUs and each worker "
                    "takes one; ask for fewer workers or add nodes"
                )
            self.slices = split_envs(cfg.num_envs, workers)
            self._remote = self._ray.remote(
                num_cpus=1, max_restarts=0, scheduling_strategy="SPREAD"
            )(RolloutWorker)
            self.actors = [self._remote.remote(cfg, s) for s in self.slices]
            infos = []
            for i, handle in enumerate(self.actors):
                try:
                    infos.append(self._await_ready(i, handle))
                except self._ray.exceptions.RayActorError as e:
                    raise LearningError(
                        f"{self._describe(i)}: died while starting ({_last_line(e)})"
                    ) from None
            found = {info["horizon"] for info in infos}
            if len(found) != 1 or (horizon is not None and found != {horizon}):
                raise LearningError(
                    f"ray workers report episode lengths {sorted(found)}, expected {horizon}"
                )
            self.horizon = found.pop()
        except BaseException:
            self.close()
            raise

    @property
    def workers(self) -> int:
        """Number of Ray actors."""
        return len(self.slices)

    def _describe(self, i: int) -> str:
        s = self.slices[i]
        return f"ray worker {i} (environments {s.start}-{s.stop - 1})"

    def _await_ready(self, i: int, handle: Any) -> dict[str, Any]:
        ray = self._ray
        try:
            info: dict[str, Any] = ray.get(handle.ready.remote(), timeout=START_TIMEOUT)
        except ray.exceptions.GetTimeoutError:
            raise LearningError(
                f"{self._describe(i)}: not started within {START_TIMEOUT:.0f} s "
                "(no free CPU in the Ray cluster?)"
            ) from None
        if info["error"] is not None:
            raise LearningError(f"{self._describe(i)} on {info['node']}: {info['error']}")
        return info

    def _replace(self, i: int) -> None:
        ray = self._ray
        with contextlib.suppress(Exception):  # already gone
            ray.kill(self.actors[i])
        handle = self._remote.remote(self.cfg, self.slices[i])
        self.actors[i] = handle
        self._await_ready(i, handle)

    def collect(
        self,
        tasks: Sequence[int],
        actor: NumpyActor,
        masters: Sequence[NumpyMaster | None],
        normalizer: Any,
        iteration: int,
    ) -> dict[str, np.ndarray]:
        """One episode per environment, on the workers; the same arrays as
        :meth:`LocalCollector.collect`."""
        payload = self._ray.put((actor, list(masters), normalizer))
        tasks = [int(t) for t in tasks]
        refs = [self._submit(i, payload, tasks, iteration) for i in range(self.workers)]
        parts = [self._gather(i, ref, payload, tasks, iteration) for i, ref in enumerate(refs)]
        return self._join(parts, actor)

    def _submit(self, i: int, payload: Any, tasks: list[int], iteration: int) -> Any:
        s = self.slices[i]
        return self.actors[i].collect.remote(payload, tasks[s.start : s.stop], iteration)

    def _gather(
        self, i: int, ref: Any, payload: Any, tasks: list[int], iteration: int
    ) -> dict[str, np.ndarray]:
        """Worker ``i``'s slice; a dead worker is replaced and the slice collected again
        (a replacement dying while it starts counts as a failure too)."""
        ray = self._ray
        failures = 0
        while True:
            try:
                if ref is None:
                    self._replace(i)
                    ref = self._submit(i, payload, tasks, iteration)
                part: dict[str, np.ndarray] = ray.get(ref)
                return part
            except (ray.exceptions.RayActorError, ray.exceptions.ObjectLostError) as e:
                failures += 1
                reason = type(e).__name__
                if failures > self.max_retries:
                    raise LearningError(
                        f"{self._describe(i)} died {failures} times in iteration {iteration + 1} "
                        f"({reason}); giving up (the last checkpoint is intact: resume it)"
                    ) from None
                LOG.warning(
                    "%s died in iteration %d (%s); replaced it, collecting its slice again",
                    self._describe(i),
                    iteration + 1,  # 1-based, as in metrics.csv and checkpoints
                    reason,
                )
                ref = None
            except ray.exceptions.RayTaskError as e:
                if isinstance(e.cause, ModrobotError):
                    raise LearningError(f"{self._describe(i)}: {e.cause}") from None
                raise

    def _join(self, parts: list[dict[str, np.ndarray]], actor: NumpyActor) -> dict[str, np.ndarray]:
        """Concatenate the slices and evaluate the batch-wide outputs as ``collect`` does."""
        return join_slices(parts, actor)

    def close(self) -> None:
        """Stop the workers (and Ray, if this collector started it)."""
        ray = self._ray
        for a in self.actors:
            with contextlib.suppress(Exception):  # already gone
                ray.kill(a)
        self.actors = []
        if self._owns_ray and ray.is_initialized():
            ray.shutdown()
        self._owns_ray = False
