"""MLSH (Frans et al. 2017) and flat PPO on a task set, read top to bottom.

The run is a sequence of iterations. Workers (groups of ``envs_per_task`` environments)
each hold a task and a master; every ``W + U`` iterations each worker draws a new task
and a freshly initialised master. An iteration:

1. rollout: every environment runs one episode; masters pick a sub-policy every N steps
   (during training with probability ``random_subpolicy`` a random one), the chosen
   sub-policy acts at every step;
2. master update: each worker's master learns by PPO on its macro steps (rewards summed
   over each macro step, discount gamma ** N);
3. sub-policy update (after the W warm-up iterations of a task): PPO on every step, each
   sample training the sub-policy that produced it; the low-level critic learns always;
4. evaluation every ``eval_every`` iterations (deterministic, each task, random initial
   joint states); the best evaluated policy is kept as ``best.pt``;
5. checkpoint every ``checkpoint_every`` iterations (``checkpoint.pt``, atomic).

Flat PPO is the same loop with one sub-policy and no master. With ``master: shared``
every worker acts with one master, never re-initialised, and the master update is one
PPO update of it on every worker's macro steps.
"""

from __future__ import annotations

import contextlib
import copy
import json
import math
import time
from collections.abc import Callable, Iterable
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from ..._files import write_atomic
from ..._progress import note_if_slow
from ...errors import LearningError
from ..envs.taskset import TaskSet, snapshot_taskset
from ..results.evaluate import Episode, EvalResult, Evaluator
from ..rollout.collectors import (
    COMPILE_NOTE,
    Collector,
    LocalCollector,
    local_slices,
    physics_threads,
    warm_kernels,
)
from ..rollout.numpy_actor import NumpyActor, NumpyMaster
from .adam import Adam
from .batch import Batch, MasterBatch, StepBatch
from .checkpoint import RESUMABLE_CHANGES, check_state, load_checkpoint, save_checkpoint
from .masters import update_masters
from .metrics import read_metrics, write_metrics
from .networks import Master, RunningMeanStd
from .normalizer import floor_groups
from .numpy_policy import NumpyPolicy
from .policy import Hierarchy
from .ppo import gae, normalize
from .profile import Profile
from .progress import Progress
from .runs import check_task_files, prepare_new_run, task_files
from .sub_update import UpdateSettings, update_subpolicies
from .train_config import TrainConfig


def make_taskset(cfg: TrainConfig) -> TaskSet:
    """The run's task set (each environment holds one; workers choose the task)."""
    return TaskSet.from_yaml(cfg.tasks, env=dict(cfg.env), schedule="fixed")


def make_adam(params: Iterable[nn.Parameter], lr: float) -> Adam:
    """The optimizer of every network of the run (Adam with eps 1e-5, as in CleanRL).

    :class:`~modrobot.learning.mlsh.adam.Adam`: ``torch.optim.Adam(foreach=True)``'s
    numbers (one call per step for all the tensors) without importing ``torch._dynamo``."""
    return Adam(params, lr=lr, eps=1e-5)


def _one_interop_thread() -> None:
    """One inter-op thread (nothing here runs torch ops in parallel); settable only
    before torch's first parallel work, so a second Trainer in the process keeps it."""
    if torch.get_num_interop_threads() != 1:
        with contextlib.suppress(RuntimeError):  # too late in this process: harmless
            torch.set_num_interop_threads(1)


@dataclass
class Worker:
    """One MLSH worker: a task, its master and the master's optimizer."""

    task: int
    master: Master | None
    optimizer: Adam | None


class Trainer:
    """Runs (or resumes) training into a run directory.

    Args:
        cfg: The settings.
        run_dir: Folder for config, checkpoints, metrics and TensorBoard logs.
        resume: Continue from ``run_dir/checkpoint.pt``.
        overwrite: Replace the run in ``run_dir`` (only a folder that is provably a
            modrobot run); without it, a new run starts only in a missing or empty folder.
        progress: Show a progress bar with live metrics.
        on_iteration: Called after each iteration with its metrics row; returning true
            stops the run (after that iteration's checkpoint).
        collector: Where rollouts run (default: a :class:`LocalCollector`); the caller
            closes it.
    """

    def __init__(
        self,
        cfg: TrainConfig,
        run_dir: str | Path,
        *,
        resume: bool = False,
        overwrite: bool = False,
        progress: bool = True,
        on_iteration: Callable[[dict[str, Any]], bool | None] | None = None,
        collector: Collector | None = None,
    ) -> None:
        torch.set_num_threads(cfg.threads)
        _one_interop_thread()
        self.cfg = cfg
        self.run_dir = Path(run_dir)
        self.overwrite = overwrite
        state: dict[str, Any] | None = None
        if resume:
            path = self.run_dir / "checkpoint.pt"
            if not path.is_file():
                what = (
                    "no checkpoint.pt there"
                    if self.run_dir.is_dir()
                    else "no such run folder, no checkpoint"
                )
                raise LearningError(f"{self.run_dir}: {what}, nothing to resume")
            state = load_checkpoint(path)
            check_task_files(self.run_dir, state, path)  # names an edited file of the run's copy
        else:  # refused here, before anything is written; train() writes the folder
            prepare_new_run(self.run_dir, overwrite=overwrite, remove=False, inputs=[cfg.tasks])
        self.progress = progress
        self.on_iteration = on_iteration
        self._tasks_rel = f"tasks/{Path(cfg.tasks).name}"
        proto = make_taskset(cfg)
        self.fingerprint = proto.fingerprint()
        # what runs made before perturbations were in the hash recorded (their resume)
        self._unperturbed_fingerprint = proto.fingerprint(perturbations=False)
        self.task_names = proto.task_names
        self.horizon = proto.tasks[0].config.max_steps
        self.obs_dim = int(proto.layout.size)
        self.act_dim = int(proto.max_dof)
        self.layout = proto.layout
        self._proto = proto  # the evaluator's tasks (copied there, never stepped)
        if collector is None:
            slices = local_slices(cfg)
            collector = LocalCollector(cfg, self.horizon, compiled=True, slices=slices)
        self.collector: Collector = collector
        # the compiled rollouts' and evaluations' kernels, before any is timed (and after
        # the inputs are read: an error in them comes first)
        with note_if_slow(COMPILE_NOTE, enabled=progress):
            warm_kernels(
                policy=cfg.compiled_policy,
                update=True,
                joint=cfg.sharing == "joint",
                torch_path=cfg.sharing == "none",
            )
        torch.manual_seed(cfg.seed)
        self.rng = np.random.default_rng(cfg.seed)
        self.policy = Hierarchy.for_config(cfg, self.obs_dim, self.act_dim, proto.layout)
        self.sub_opt = make_adam(self.policy.subs.parameters(), cfg.sub_lr)
        self.critic_opt = make_adam(self.policy.critic.parameters(), cfg.sub_lr)
        if cfg.init_from and not resume:  # a resumed run restores its own networks
            self._init_from(cfg.init_from)
        self.workers = [Worker(0, None, None) for _ in range(cfg.workers)]
        self.shared_opt: Adam | None = None  # the shared master's (master: shared)
        self.ret_rms = RunningMeanStd()
        self.returns = np.zeros(cfg.num_envs)
        self.iteration = 0
        self.steps = 0
        self.wall = 0.0
        self.best = math.inf
        self.last_eval: EvalResult | None = None
        self._evaluator: Evaluator | None = None
        self._screens: dict[tuple[str, int, int], Evaluator] = {}  # by task, episodes
        self._others: dict[str, Evaluator] = {}  # every task but one (screened), by it
        self._eval_key = ""  # fingerprint of the policy last evaluated
        # (iteration, episodes) collected ahead: during the last evaluation (overlap_eval,
        # by the policy as it is), or during the last update (overlap_collect, by the
        # policy before it; a future until it is taken or saved)
        self._prefetched: (
            tuple[int, dict[str, np.ndarray] | Future[dict[str, np.ndarray]]] | None
        ) = None
        self._pool: ThreadPoolExecutor | None = None  # overlap_collect's collecting thread
        self.resumes: list[dict[str, Any]] = []
        self.task_files: dict[str, str] = {}
        self._csv_rows: list[dict[str, Any]] = []
        self._resumed = state is not None
        self._opened = False  # the run folder, written by train()
        self.profile = Profile()  # where train()'s time goes (modrobot train --profile)
        if state is not None:
            self._restore(state)

    def _open_run(self) -> None:
        """Write the run folder: a new run's (replacing an old run with ``overwrite``),
        or a resumed run's config and metrics cut back to its checkpoint."""
        if self._opened:
            return
        if self._resumed:
            rows = read_metrics(self.run_dir / "metrics.csv")
            self._csv_rows = [r for r in rows if int(r["iteration"]) <= self.iteration]
        else:
            prepare_new_run(self.run_dir, overwrite=self.overwrite, inputs=[self.cfg.tasks])
            self.run_dir.mkdir(parents=True, exist_ok=True)
            snapshot_taskset(self.cfg.tasks, self.run_dir / "tasks")  # the run's own copy
            self.task_files = task_files(self.run_dir)
        self._write_config()  # for a resumed run: its settings now, with the changes
        write_metrics(self.run_dir / "metrics.csv", self._csv_rows)
        self._opened = True

    def _write_config(self) -> None:
        import yaml

        write_atomic(
            self.run_dir / "config.yaml", yaml.safe_dump(self._saved_config(), sort_keys=False)
        )

    # ------------------------------------------------------------------ the loop
    def train(self) -> dict[str, Any]:
        """Train until ``total_steps`` environment steps (or ``max_minutes``) are done.

        Creates the run folder (a new run) or updates it (a resumed one) first.
        """
        prof = self.profile = Profile()
        prof.start()
        with prof.part("other"):
            from torch.utils.tensorboard import SummaryWriter

            self._open_run()
            cfg = self.cfg
            writer = SummaryWriter(str(self.run_dir / "tb"), purge_step=self.iteration)
            per_iter = cfg.num_envs * self.horizon
            total_iters = max(1, math.ceil(cfg.total_steps / per_iter))
            bar = Progress(total_iters, self.iteration, enabled=self.progress)
        start_wall = time.perf_counter() - self.wall

        def out_of_time() -> bool:
            return bool(cfg.max_minutes) and self.wall >= cfg.max_minutes * 60

        try:
            while self.iteration < total_iters:
                if out_of_time():
                    break
                with prof.part("other"):  # the parts inside take their own time out
                    t0 = time.perf_counter()
                    row = self._iteration()
                    self.wall = time.perf_counter() - start_wall
                    row["wall_s"] = round(self.wall, 2)
                    row["steps_per_s"] = round(per_iter / (time.perf_counter() - t0), 1)
                    prof.iterations += 1
                    prof.env_steps += per_iter
                    final = self.iteration >= total_iters or out_of_time()
                    if final and row["eval_worst_mm"] == "":
                        _eval_fields(row, self._evaluate_full())  # the final one, in its row
                    self._csv_rows.append(row)
                    write_metrics(self.run_dir / "metrics.csv", self._csv_rows)
                    for key, value in row.items():
                        if isinstance(value, (int, float)) and key != "iteration":
                            writer.add_scalar(key, value, self.iteration)
                    if self.iteration % cfg.checkpoint_every == 0 or self.iteration == total_iters:
                        with prof.part("checkpoint"):
                            self._save("checkpoint.pt")
                    bar.update(row, self.last_eval)
                    stop = bool(self.on_iteration and self.on_iteration(row))
                    reached = row["eval_worst_mm"] != "" and cfg.stop_at_mm > 0
                    stop = stop or (reached and float(row["eval_worst_mm"]) <= cfg.stop_at_mm)
                if stop:
                    break  # the caller asked to stop
        finally:
            with prof.part("other"):
                bar.close()
                writer.close()
            if self._pool is not None:  # a collection still running ends first
                self._pool.shutdown(wait=True)
                self._pool = None
        if self.last_eval is None or self.last_eval.iteration != self.iteration:
            result = self._evaluate_full()  # stopped early (on_iteration): into the last row
            last = self._csv_rows[-1] if self._csv_rows else None
            if last is not None and int(last["iteration"]) == self.iteration:
                _eval_fields(last, result)
                with prof.part("other"):
                    write_metrics(self.run_dir / "metrics.csv", self._csv_rows)
        with prof.part("checkpoint"):
            self._save("checkpoint.pt")
        with prof.part("evaluation"):  # their MuJoCo batches (a next train() builds them anew)
            for evaluator in (self._evaluator, *self._screens.values(), *self._others.values()):
                if evaluator is not None:
                    evaluator.close()
        self._evaluator, self._screens, self._others = None, {}, {}
        summary = {
            "iterations": self.iteration,
            "env_steps": self.steps,
            "wall_s": round(self.wall, 1),
            "best_worst_task_mm": self.best,
            "final": self.last_eval.summary() if self.last_eval else None,
            "resumes": self.resumes,
        }
        with prof.part("other"):
            prof.stop()
            summary["profile"] = prof.to_dict()
            write_atomic(
                self.run_dir / "summary.json", (json.dumps(summary, indent=2) + "\n").encode()
            )
        return summary

    def _iteration(self) -> dict[str, Any]:
        cfg = self.cfg
        phase = self.iteration % cfg.period
        if phase == 0:
            self._new_period()
        mlsh = cfg.algorithm == "mlsh"
        warm = mlsh and phase < cfg.warmup
        lr = cfg.sub_lr_final + (cfg.sub_lr - cfg.sub_lr_final) * max(
            0.0, 1.0 - self.steps / max(cfg.total_steps, 1)
        )
        for opt in (self.sub_opt, self.critic_opt):
            for group in opt.param_groups:
                group["lr"] = lr

        # ---------------------------------------------------------------- rollout
        prof = self.profile
        with prof.part("rollout"):
            batch = self._rollout()
        self.steps += cfg.num_envs * self.horizon
        self.iteration += 1
        if cfg.overlap_collect and self._can_prefetch():
            self._collect_beside_update()

        # ---------------------------------------------------------------- master update
        with prof.part("master update"):
            master_loss = self._update_masters(batch) if mlsh else 0.0

        # ---------------------------------------------------------------- sub-policy update
        with prof.part("sub-policy update"):
            losses = self._update_subpolicies(
                batch, train_policy=not warm and not cfg.freeze_subpolicies
            )

        row: dict[str, Any] = {
            "iteration": self.iteration,
            "env_steps": self.steps,
            "phase": "warmup" if warm else "joint",
            "sub_lr": lr,
            "train_distance_mm": round(1000 * float(np.mean(batch.final_distance)), 4),
            "master_loss": round(master_loss, 6),
            **losses,
            "log_std": round(float(self.policy.subs.log_std.detach().mean()), 4),
            "eval_worst_mm": "",
            "eval_mean_mm": "",
        }

        # ---------------------------------------------------------------- evaluation
        if self.iteration % cfg.eval_every == 0:
            result = self._evaluate(prefetch=cfg.overlap_eval, screen=True)
            if result is not None:  # else screened out (eval_screen_mm)
                _eval_fields(row, result)
        return row

    # ------------------------------------------------------------------ pieces
    def _new_period(self) -> None:
        """Each worker draws a task; MLSH workers get a fresh master (``master: shared``:
        all of them the one shared master, made at the first period)."""
        cfg, n = self.cfg, len(self.task_names)
        shared = cfg.algorithm == "mlsh" and cfg.master == "shared"
        for w in self.workers:  # keep what each master learnt, for evaluation
            if w.master is not None and not shared:
                self.policy.masters[self.task_names[w.task]] = self.policy.clone_master(w.master)
        if cfg.task_sampling == "stratified":
            order = np.concatenate(
                [self.rng.permutation(n) for _ in range(math.ceil(len(self.workers) / n))]
            )
            tasks = order[: len(self.workers)]
        else:
            tasks = self.rng.integers(n, size=len(self.workers))
        if shared and self.shared_opt is None:  # made once (or started from init_from)
            pol = self.policy
            if pol.shared_master is None:
                pol.shared_master = pol.new_master()
            self.shared_opt = make_adam(pol.shared_master.parameters(), cfg.master_lr)
        for w, task in zip(self.workers, tasks, strict=True):
            w.task = int(task)
            if shared:  # every worker acts with the one master, which keeps learning
                w.master, w.optimizer = self.policy.shared_master, self.shared_opt
            elif cfg.algorithm == "mlsh":
                w.master = self.policy.new_master()
                w.optimizer = make_adam(w.master.parameters(), cfg.master_lr)

    def _env_tasks(self) -> list[int]:
        return [w.task for w in self.workers for _ in range(self.cfg.envs_per_task)]

    def _actors(self) -> tuple[NumpyActor, list[NumpyMaster | None]]:
        """NumPy copies of the sub-policies with the critic, and of each env's master, as
        they are now."""
        pol, per, compiled = self.policy, self.cfg.envs_per_task, self.cfg.compiled_policy
        masters = [
            NumpyMaster(w.master, compiled=compiled) if w.master is not None else None
            for w in self.workers
            for _ in range(per)
        ]
        # the NumPy policy unless compiled_policy (the compiled one's numbers are NumPy's
        # to rounding only, which moves a run's trajectory); the environments step
        # compiled either way, to the bit
        return NumpyActor(pol.subs, pol.critic, compiled=compiled), masters

    def _collect(self) -> dict[str, np.ndarray]:
        """This iteration's episodes, by the policy as it is now (nothing else changes)."""
        actor, masters = self._actors()
        return self.collector.collect(
            self._env_tasks(), actor, masters, self.policy.normalizer, self.iteration
        )

    def _collect_beside_update(self) -> None:
        """Start collecting the next iteration's episodes on a thread, by the policy and
        masters as they are now (before this iteration's updates) and the normalizer as
        it is after this batch (``overlap_collect``): the networks are snapshot here, so
        the updates on this thread do not reach the collection."""
        if self._pool is None:
            self._pool = ThreadPoolExecutor(1, thread_name_prefix="modrobot-collect")
        actor, masters = self._actors()
        normalizer = copy.deepcopy(self.policy.normalizer)
        future = self._pool.submit(
            self.collector.collect, self._env_tasks(), actor, masters, normalizer, self.iteration
        )
        self._prefetched = (self.iteration, future)

    def _take_prefetched(self) -> dict[str, np.ndarray] | None:
        """The episodes collected ahead for this iteration (waiting for a collection
        still running), else ``None``."""
        prefetched, self._prefetched = self._prefetched, None
        if prefetched is None or prefetched[0] != self.iteration:
            if prefetched is not None and isinstance(prefetched[1], Future):
                prefetched[1].result()  # not for this iteration: let it end, raise its error
            return None
        raw = prefetched[1]
        return raw.result() if isinstance(raw, Future) else raw

    def _refresh_old_policy(self, raw: dict[str, np.ndarray]) -> None:
        """Log-probabilities and values of episodes collected by the policy one update
        old (``overlap_collect``), computed again by the networks as they are now: PPO's
        ratios then start at 1 and its clipping bounds the step from the current policy
        (the actions stay those of the older one, which differs little)."""
        pol, per = self.policy, self.cfg.envs_per_task
        horizon, n = raw["logp"].shape
        with torch.no_grad():
            x = torch.as_tensor(raw["x"].reshape(horizon * n, -1))
            act = torch.as_tensor(raw["act"].reshape(horizon * n, -1))
            which = torch.as_tensor(raw["which"].reshape(horizon * n))
            mask = torch.as_tensor(raw["amask"]).expand(horizon, n, -1).reshape(horizon * n, -1)
            logp, _ = pol.subs.log_prob(x, which, act, mask)
            raw["logp"] = logp.double().numpy().reshape(horizon, n)
            raw["value"] = pol.critic(x).double().numpy().reshape(horizon, n)
            # the bootstrap values too (a batch saved ahead without what they read: as is)
            last_x = torch.as_tensor(raw["last_x"]) if "last_x" in raw else None
            if last_x is not None:
                raw["last_value"] = pol.critic(last_x).double().numpy()
            for w, worker in enumerate(self.workers):
                if worker.master is None:
                    continue
                cols = slice(w * per, (w + 1) * per)
                m_x = torch.as_tensor(raw["m_x"][:, cols])
                logp_all = torch.log_softmax(worker.master.logits(m_x), -1)
                chosen = torch.as_tensor(raw["m_k"][:, cols])[..., None]
                raw["m_logp"][:, cols] = logp_all.gather(-1, chosen)[..., 0].double().numpy()
                raw["m_val"][:, cols] = worker.master.value(m_x).double().numpy()
                if last_x is not None:
                    raw["last_mvalue"][cols] = worker.master.value(last_x[cols]).double().numpy()

    def _pending_state(self) -> dict[str, Any] | None:
        """The episodes collected ahead by the policy before the last update
        (``overlap_collect``), for the checkpoint: that policy is not saved, so a resumed
        run could not collect them again."""
        if self._prefetched is None or not self.cfg.overlap_collect:
            return None
        iteration, raw = self._prefetched
        if isinstance(raw, Future):
            raw = raw.result()
            self._prefetched = (iteration, raw)
        return {"iteration": iteration, "arrays": {k: torch.from_numpy(v) for k, v in raw.items()}}

    def _can_prefetch(self) -> bool:
        """Whether the next iteration's episodes may be collected now: it starts no new
        period (which draws tasks and masters) and the run goes on to it, as far as known
        here (a stop after this iteration only wastes the collected episodes)."""
        cfg = self.cfg
        total_iters = max(1, math.ceil(cfg.total_steps / (cfg.num_envs * self.horizon)))
        return self.iteration % cfg.period != 0 and self.iteration < total_iters

    def _rollout(self) -> Batch:
        cfg, pol = self.cfg, self.policy
        raw = self._take_prefetched()  # collected during the last evaluation or update
        if raw is None:
            raw = self._collect()
        elif cfg.overlap_collect:
            self._refresh_old_policy(raw)
        horizon, macro = self.horizon, cfg.macro_duration
        # rewards are scaled here, in step order, so that every backend scales alike
        rewards = np.empty_like(raw["reward"])
        for t in range(horizon):
            rewards[t] = self._scale(raw["reward"][t], raw["done"][t])
        n_macro = raw["m_k"].shape[0]
        macro_rewards = np.stack(
            [rewards[m * macro : (m + 1) * macro].sum(0) for m in range(n_macro)]
        )
        macro_dones = np.stack(
            [raw["term"][m * macro : (m + 1) * macro].any(0) for m in range(n_macro)]
        ).astype(np.float64)
        if cfg.normalize_obs and not cfg.freeze_subpolicies:
            masks = np.broadcast_to(raw["omask"], raw["raw"].shape).reshape(-1, self.obs_dim)
            pol.normalizer.update(raw["raw"].reshape(-1, self.obs_dim), masks)
        return Batch(
            steps=StepBatch(
                obs=raw["x"],
                actions=raw["act"],
                logprobs=raw["logp"],
                values=raw["value"],
                rewards=rewards,
                dones=raw["term"].astype(np.float64),
                subpolicy=raw["which"],
                action_mask=raw["amask"],
                last_value=raw["last_value"],
            ),
            master=MasterBatch(
                obs=raw["m_x"],
                choices=raw["m_k"],
                logprobs=raw["m_logp"],
                values=raw["m_val"],
                rewards=macro_rewards,
                dones=macro_dones,
                last_value=raw["last_mvalue"],
            ),
            final_distance=raw["final_distance"],
        )

    def _scale(self, reward: np.ndarray, done: np.ndarray) -> np.ndarray:
        """Rewards divided by the running std of the discounted return."""
        if not self.cfg.scale_rewards:
            return np.asarray(reward, dtype=np.float64)
        self.returns = self.returns * self.cfg.gamma + reward
        self.ret_rms.update(self.returns)
        self.returns[done] = 0.0
        return np.asarray(reward) / math.sqrt(float(self.ret_rms.var) + 1e-8)

    def _update_masters(self, batch: Batch) -> float:
        """PPO for every worker's master on its macro steps (batched over the masters:
        :func:`~modrobot.learning.mlsh.masters.update_masters`)."""
        cfg, b = self.cfg, batch.master
        adv, ret = gae(
            b.rewards,
            b.values,
            b.dones,
            b.last_value,
            cfg.gamma**cfg.macro_duration,
            cfg.master_gae_lambda,
        )
        per = cfg.envs_per_task
        live = [
            (i, w.master, w.optimizer)
            for i, w in enumerate(self.workers)
            if w.master is not None and w.optimizer is not None
        ]
        if not live:
            return 0.0

        def by_worker(a: np.ndarray, i: int) -> np.ndarray:
            return a[:, i * per : (i + 1) * per].reshape(-1, *a.shape[2:])

        def stacked(a: np.ndarray, dtype: torch.dtype | None = None) -> torch.Tensor:
            return torch.as_tensor(np.stack([by_worker(a, i) for i, _, _ in live]), dtype=dtype)

        if cfg.master == "shared":  # one master, every worker's decisions
            return self._update_shared_master(b, adv, ret)
        adv_t = stacked(adv, torch.float32)
        return update_masters(
            [m for _, m, _ in live],
            [o for _, _, o in live],
            stacked(b.obs),
            stacked(b.choices),
            stacked(b.logprobs, torch.float32),
            torch.stack([normalize(a) for a in adv_t]),
            stacked(ret, torch.float32),
            epochs=cfg.master_epochs,
            clip=cfg.clip,
            ent_coef=cfg.master_ent_coef,
            max_grad_norm=cfg.max_grad_norm,
            parts=cfg.threads,
        )

    def _update_shared_master(self, b: MasterBatch, adv: np.ndarray, ret: np.ndarray) -> float:
        """PPO for the shared master on every worker's macro steps (``master: shared``):
        :func:`~modrobot.learning.mlsh.masters.update_masters` on a stack of one, its
        advantages normalized over all of them."""
        cfg, pol = self.cfg, self.policy
        if pol.shared_master is None or self.shared_opt is None:
            return 0.0

        def one(a: np.ndarray, dtype: torch.dtype | None = None) -> torch.Tensor:
            return torch.as_tensor(a.reshape(1, -1, *a.shape[2:]), dtype=dtype)

        return update_masters(
            [pol.shared_master],
            [self.shared_opt],
            one(b.obs),
            one(b.choices),
            one(b.logprobs, torch.float32),
            normalize(one(adv, torch.float32)[0])[None],
            one(ret, torch.float32),
            epochs=cfg.master_epochs,
            clip=cfg.clip,
            ent_coef=cfg.master_ent_coef,
            max_grad_norm=cfg.max_grad_norm,
            parts=cfg.threads,
        )

    def _update_subpolicies(self, batch: Batch, train_policy: bool) -> dict[str, Any]:
        """PPO for the sub-policies on every step (``train_policy``) and for the critic
        (:func:`~modrobot.learning.mlsh.sub_update.update_subpolicies`)."""
        cfg, pol, b = self.cfg, self.policy, batch.steps
        adv, ret = gae(b.rewards, b.values, b.dones, b.last_value, cfg.gamma, cfg.gae_lambda)
        n = adv.size
        losses = update_subpolicies(
            pol.subs,
            pol.critic,
            self.sub_opt,
            self.critic_opt,
            torch.as_tensor(b.obs.reshape(n, -1)),
            torch.as_tensor(b.actions.reshape(n, -1)),
            torch.as_tensor(b.logprobs.reshape(n), dtype=torch.float32),
            torch.as_tensor(b.subpolicy.reshape(n)),
            torch.as_tensor(np.broadcast_to(b.action_mask, b.actions.shape).reshape(n, -1).copy()),
            torch.as_tensor(adv.reshape(n), dtype=torch.float32),
            torch.as_tensor(ret.reshape(n), dtype=torch.float32),
            UpdateSettings(
                cfg.epochs,
                cfg.minibatch_size,
                cfg.clip,
                cfg.ent_coef,
                cfg.max_grad_norm,
                cfg.threads,
            ),
            torch.Generator().manual_seed(cfg.seed * 100_003 + self.iteration),
            train_policy,
        )
        return {
            "policy_loss": round(losses["policy_loss"], 6),
            "value_loss": round(losses["value_loss"], 6),
            "clip_fraction": round(losses["clip_fraction"], 4),
        }

    def _current_masters(self) -> dict[str, Master]:
        """For each task: the master of a worker on it now, else the stored one."""
        out = dict(self.policy.masters)
        if self.cfg.master == "shared":  # the shared master acts on every task
            return out
        for w in self.workers:
            if w.master is not None:
                out[self.task_names[w.task]] = w.master
        return out

    def _evaluate(self, prefetch: bool = False, screen: bool = False) -> EvalResult | None:
        """An evaluation of the policy as it is (``screen``: screened as
        ``eval_screen_mm`` says, ``None`` if screened out)."""
        with self.profile.part("evaluation"):
            return self._evaluate_now(prefetch, screen)

    def _evaluate_full(self) -> EvalResult:
        result = self._evaluate()
        assert result is not None  # only screened evaluations are left out
        return result

    def _run_evaluation(self, acting: NumpyPolicy, screen: bool) -> EvalResult | None:
        """The episodes of every task (:class:`Evaluator`, seed ``10_000 + seed``), or
        with ``screen`` and ``eval_screen_mm`` ``None`` if one task (the farthest at the
        last evaluation, else the first task) is seen farther than ``eval_screen_mm`` on
        average (and the rows' rounding): first by its first episode (its first two
        where two run side by side in the time of one, in 2 slices acting compiled, and
        the run has other tasks),
        which must end within ``eval_episodes`` times the distance, then with its other
        episodes (a task within the distance on average has no set of its episodes
        summing beyond ``eval_episodes`` times it).

        They are the full evaluation's episodes of that task, from the same starts, and
        the full evaluation takes them as they are (the other tasks' run after them). An
        evaluation within the distance has every task within it, so none is left out;
        after one within the distance there is no screen (the next is most often within
        too)."""
        cfg, seed = self.cfg, 10_000 + self.cfg.seed
        # in 2 slices on 2 cores when nothing runs beside them (the same numbers, sooner
        # from SLICED episodes on; fewer are stepped sooner in one)
        slices = 2 if physics_threads() >= 2 and not cfg.overlap_eval else 1

        def evaluator(tasks: list[str] | None, pairs: list[tuple[int, int]] | None) -> Evaluator:
            n = len(pairs) if pairs else len(tasks or self.task_names) * cfg.eval_episodes
            return Evaluator(
                self._proto, cfg.eval_episodes, tasks=tasks, compiled=True, _pairs=pairs,
                slices=slices if n >= (SLICED_WHOLE if cfg.compiled_policy else SLICED) else 1,
            )  # fmt: skip

        if self._evaluator is None:  # built once: the task file is read at start only
            self._evaluator = evaluator(None, None)
        last = self.last_eval.per_task_mm() if self.last_eval is not None else {}
        # a row reads 4 decimals (_eval_fields) and the stop reads the row: a task the row
        # puts within the distance is within this (float rounding aside)
        within = (cfg.eval_screen_mm + 0.5e-4) * (1 + 1e-9)
        many = len(self.task_names) > 1
        episodes = cfg.eval_episodes
        if (
            not (screen and cfg.eval_screen_mm > 0)
            or (last and max(last.values()) <= within)
            or (not many and episodes == 1)  # the screen would be the evaluation
        ):
            return self._evaluator.run(acting, seed=seed)
        name = max(last, key=lambda t: last[t]) if last else self.task_names[0]
        seen: list[Episode] = []
        # the first stage: as many episodes as run side by side in the time of one (one
        # task alone: its first, as its last stage is the evaluation whatever it holds)
        side_by_side = slices == 2 and (SLICED_WHOLE if cfg.compiled_policy else SLICED) <= 2
        first = min(2 if side_by_side and many else 1, episodes)
        stages = [(0, first), (first, episodes)] if episodes > first else [(0, first)]
        for stage in stages:
            if (name, *stage) not in self._screens:
                self._screens[(name, *stage)] = evaluator([name], [(0, e) for e in range(*stage)])
            seen += self._screens[(name, *stage)].run(acting, seed=seed).episodes[name]
            if not many and stage[1] == episodes:  # the whole evaluation: no screen
                break
            if sum(e.final_distance for e in seen) * 1000 > within * episodes:
                return None
        if not many:
            return EvalResult({name: seen}, macro=acting.macro)
        if name not in self._others:  # every task but the screened one
            self._others[name] = evaluator([t for t in self._evaluator.names if t != name], None)
        rest = self._others[name].run(acting, seed=seed).episodes
        by_task = {t: seen if t == name else rest[t] for t in self._evaluator.names}
        return EvalResult(by_task, macro=acting.macro)

    def _evaluate_beside_rollout(self, acting: NumpyPolicy, screen: bool) -> EvalResult | None:
        """The evaluation on a worker thread while this thread collects the next
        iteration's episodes: both act with the policy as it is now (the next rollout
        would collect with it too), on their own environments and seeds, and MuJoCo's
        batches and NumPy's kernels release the GIL, so the numbers are those of the two
        one after the other. The next :meth:`_rollout` takes the episodes."""
        with ThreadPoolExecutor(1) as pool:
            future = pool.submit(self._run_evaluation, acting, screen)
            try:
                with self.profile.part("rollout"):
                    self._prefetched = (self.iteration, self._collect())
            finally:
                result = future.result()  # waits (and raises what the evaluation raised)
        return result

    def _evaluate_now(self, prefetch: bool, screen: bool) -> EvalResult | None:
        acting = NumpyPolicy.from_hierarchy(self.policy, self._current_masters())
        if self.cfg.compiled_policy:  # as the rollouts act (and modrobot evaluate of the run)
            acting = replace(acting, compiled=True)
        key = acting.fingerprint()
        result: EvalResult | None
        if self.last_eval is not None and key == self._eval_key and self.last_eval.episodes:
            # nothing the evaluation reads changed since the last one: the same episodes
            result = replace(self.last_eval, iteration=self.iteration)
        elif prefetch and self._can_prefetch() and self._prefetched is None:
            result = self._evaluate_beside_rollout(acting, screen)
        else:
            result = self._run_evaluation(acting, screen)
        if result is None:  # screened out: nothing evaluated to keep
            return None
        result.iteration = self.iteration
        self._eval_key = key
        self.last_eval = result
        if result.worst_mm < self.best:
            self.best = result.worst_mm
            self._save("best.pt")
        return result

    def _init_from(self, source: str) -> None:
        """Start from another run's sub-policies, critic and normalization."""
        path = Path(source)
        if path.is_dir():
            path = path / "best.pt" if (path / "best.pt").exists() else path / "checkpoint.pt"
        state = load_checkpoint(path)
        trained = Hierarchy.from_state(state["policy"])
        if (trained.obs_dim, trained.act_dim, trained.k) != (
            self.obs_dim,
            self.act_dim,
            self.cfg.k,
        ):
            raise LearningError(
                f"init_from {path}: its policy takes {trained.obs_dim} observations and "
                f"{trained.act_dim} actions with {trained.k} sub-policies; this task set needs "
                f"{self.obs_dim} and {self.act_dim} with {self.cfg.k} (pad both task sets to "
                "the same max_dof)"
            )
        shared = self.cfg.algorithm == "mlsh" and self.cfg.master == "shared"
        widths = [
            ("sharing", trained.subs.sharing, self.cfg.sharing),
            ("hidden", int(trained.subs.w1.shape[2]), self.cfg.hidden),
        ]
        if shared and trained.shared_master is not None:  # taken as it is, below
            widths.append(("master_hidden", trained.master_hidden, self.cfg.master_hidden))
        for key, theirs, ours in widths:
            if theirs != ours:
                raise LearningError(
                    f"init_from {path}: {key}: {theirs!r} in that run, {ours!r} here (its "
                    f"networks are taken as they are: set {key}: {theirs!r})"
                )
        if self.cfg.obs_std_floor > 0 and trained.normalizer.std_floor <= 0:
            # statistics of a run without the floor, as this run's normalizer would have it
            trained.normalizer.set_floor(self.cfg.obs_std_floor, *floor_groups(self.layout))
        self._load_shared(trained)
        if shared:
            # a shared master serves any task: this run's starts from the source's, if any
            self.policy.shared_master = trained.shared_master

    def _load_shared(self, source: Hierarchy) -> None:
        """Take the sub-policies, critic and normalizer of ``source`` (not its masters)."""
        self.policy.subs.load_state_dict(source.subs.state_dict())
        self.policy.critic.load_state_dict(source.critic.state_dict())
        self.policy.normalizer = source.normalizer

    def _master_from(self, state: dict[str, Any]) -> Master:
        master = self.policy.new_master()
        master.load_state_dict(state)
        return master

    # ------------------------------------------------------------------ checkpoints
    def _state(self) -> dict[str, Any]:
        pol = self.policy
        # the saved policy acts with the workers' current masters; pol itself is unchanged
        policy_state = replace(pol, masters=self._current_masters()).state()
        own = self.cfg.master != "shared"  # workers with masters of their own
        return {
            "config": self._saved_config(),
            "fingerprint": self.fingerprint,
            "fingerprint_perturbations": True,  # the hash reads the tasks' perturbations
            "task_names": self.task_names,
            "iteration": self.iteration,
            "env_steps": self.steps,
            "wall": self.wall,
            "best": self.best,
            "policy": policy_state,
            "stored_masters": {k: m.state_dict() for k, m in pol.masters.items()},
            "sub_opt": self.sub_opt.state_dict(),
            "critic_opt": self.critic_opt.state_dict(),
            "workers": [
                {
                    "task": w.task,
                    "master": w.master.state_dict() if w.master is not None and own else None,
                    "optimizer": (
                        w.optimizer.state_dict() if w.optimizer is not None and own else None
                    ),
                }
                for w in self.workers
            ],
            # master: shared: its weights are the policy's, its optimizer here (once)
            **({"shared_opt": self.shared_opt.state_dict()} if self.shared_opt is not None else {}),
            "ret_rms": {
                "mean": float(self.ret_rms.mean),
                "var": float(self.ret_rms.var),
                "count": float(self.ret_rms.count),
            },
            "returns": self.returns.tolist(),
            "torch_rng": torch.get_rng_state(),
            "numpy_rng": self.rng.bit_generator.state,
            "eval": self.last_eval.to_dict() if self.last_eval else None,
            "task_files": self.task_files,
            "resumes": self.resumes,
        }

    def _saved_config(self) -> dict[str, Any]:
        """The config as stored in checkpoints: tasks point at the run folder's copy."""
        return {**self.cfg.to_dict(), "tasks": self._tasks_rel}

    def _save(self, name: str) -> None:
        state = self._state()
        pending = self._pending_state() if name == "checkpoint.pt" else None
        if pending is not None:  # only the checkpoint resumes
            state["pending"] = pending
        save_checkpoint(self.run_dir / name, state)

    def _restore(self, state: dict[str, Any]) -> None:
        path = self.run_dir / "checkpoint.pt"
        check_state(
            path,
            state,
            expect_fingerprint=(
                self.fingerprint
                if state.get("fingerprint_perturbations")
                else (self.fingerprint, self._unperturbed_fingerprint)
            ),
            expect_config=self._saved_config(),
        )
        self.task_files = dict(state.get("task_files") or {})
        saved = state.get("config", {})
        now = self._saved_config()
        # a setting newer than the run (absent from its config) ran at its default there
        was = {k: saved.get(k, getattr(TrainConfig, k, None)) for k in RESUMABLE_CHANGES}
        changed = {k: [was[k], now[k]] for k in RESUMABLE_CHANGES if was[k] != now[k]}
        self.resumes = [
            *state.get("resumes", []),
            {
                "iteration": int(state["iteration"]),
                "env_steps": int(state["env_steps"]),
                "changed": changed,
            },
        ]
        restored = Hierarchy.from_state(state["policy"])
        self._load_shared(restored)
        self.policy.shared_master = restored.shared_master
        if state.get("shared_opt") is not None and restored.shared_master is not None:
            self.shared_opt = make_adam(restored.shared_master.parameters(), self.cfg.master_lr)
            self.shared_opt.load_state_dict(state["shared_opt"])
        self.policy.masters = {
            name: self._master_from(sd) for name, sd in state["stored_masters"].items()
        }
        self.sub_opt.load_state_dict(state["sub_opt"])
        self.critic_opt.load_state_dict(state["critic_opt"])
        for w, ws in zip(self.workers, state["workers"], strict=True):
            w.task = ws["task"]
            if self.shared_opt is not None:  # master: shared, past the first period
                w.master, w.optimizer = self.policy.shared_master, self.shared_opt
            elif ws["master"] is not None:
                w.master = self._master_from(ws["master"])
                w.optimizer = make_adam(w.master.parameters(), self.cfg.master_lr)
                w.optimizer.load_state_dict(ws["optimizer"])
        self.ret_rms.mean = np.asarray(state["ret_rms"]["mean"])
        self.ret_rms.var = np.asarray(state["ret_rms"]["var"])
        self.ret_rms.count = float(state["ret_rms"]["count"])
        self.returns = np.asarray(state["returns"]).copy()
        torch.set_rng_state(state["torch_rng"])
        self.rng.bit_generator.state = state["numpy_rng"]
        self.iteration = int(state["iteration"])
        self.steps = int(state["env_steps"])
        self.wall = float(state["wall"])
        self.best = float(state["best"])
        if state.get("eval"):
            self.last_eval = EvalResult.from_dict(state["eval"])
        pending = state.get("pending")
        if pending is not None:  # episodes collected ahead (overlap_collect)
            arrays = {k: v.numpy() for k, v in pending["arrays"].items()}
            self._prefetched = (int(pending["iteration"]), arrays)


SLICED = 12
"""Episodes from which an evaluation in 2 slices (``overlap_eval: false``, 2 cores) ends
sooner than in one: the joint-by-joint config's 12 and 16 took 178 and 198 ms in 2, 194
and 245 in one; its 1, 3, 4 and 8 took 31, 65, 70 and 151 ms in one, 36, 105, 102 and
165 in 2 (``Evaluator.run``, medians of 5, alternating): each episode's policy and
bookkeeping hold the GIL, and with few episodes a slice they outweigh the physics the
other slice runs meanwhile. Acting with the compiled means (``compiled_policy``), which
hold it less: 3 episodes 59 ms in one against 73 in 2, 4 even, 8 119 against 112, 12 207
against 179, on a slower machine the same day.

With the compiled means, the periods between two macro steps run as one compiled call
(:func:`~modrobot.learning.rollout.episodes.run_evaluation`), which holds the GIL for
nothing but the masters' choices: from :data:`SLICED_WHOLE` episodes on, 2 slices end
sooner."""
SLICED_WHOLE = 2
"""As :data:`SLICED`, acting with the compiled means: the joint-by-joint config's 3
episodes took 40-65 ms in 2 slices against 59-75 in one (medians of 10, alternating,
2026-12-25)."""


def _eval_fields(row: dict[str, Any], result: EvalResult) -> None:
    row["eval_worst_mm"] = round(result.worst_mm, 4)
    row["eval_mean_mm"] = round(result.mean_mm, 4)
