"""The training configuration: one dataclass, every setting documented, loadable from YAML
and overridable from the command line."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from ..._yaml import load_yaml, read_source, where_in
from ...errors import LearningError, did_you_mean
from ..settings_kinds import checked

SHARING = ("none", "trunk", "residual", "joint")
"""What the sub-policies share (see :class:`~modrobot.learning.mlsh.networks.SubPolicies` and
:class:`~modrobot.learning.mlsh.networks.JointSubPolicies`)."""

ALGORITHMS = ("mlsh", "ppo")

MASTERS = ("per_task", "shared")
"""What masters a run trains (see :attr:`TrainConfig.master`)."""

RESUMABLE_CHANGES = (
    "total_steps",
    "max_minutes",
    "eval_every",
    "eval_episodes",
    "checkpoint_every",
    "collect_slices",
    "stop_at_mm",
    "overlap_eval",
    "eval_screen_mm",
)
"""Settings that may differ when a run is resumed (they do not change what was learnt);
``modrobot train --resume RUN`` takes them as flags only, and records the change."""

SAVED_DEFAULTS: dict[str, Any] = {
    "obs_std_floor": 0.0,
    "overlap_collect": False,
    "master": "per_task",
}
"""The value of a setting absent from a saved run's config (the run predates it and ran
without it) where that differs from the default of new runs, or where a checkpoint's
check (:func:`~modrobot.learning.mlsh.checkpoint.check_state`) needs it (``master``)."""


def saved_settings(data: Mapping[str, Any]) -> dict[str, Any]:
    """A saved run's settings (its ``config.yaml`` or a checkpoint's config) as they ran:
    :data:`SAVED_DEFAULTS` for what the run predates, and ``master: shared`` with
    ``algorithm: ppo``, which is refused now and was ignored then (flat PPO has no
    master), read as ``per_task``."""
    out = {**SAVED_DEFAULTS, **data}
    if out.get("algorithm") == "ppo" and out.get("master") == "shared":
        out["master"] = "per_task"
    return out


@dataclass(frozen=True)
class TrainConfig:
    """Settings of an MLSH (or flat PPO) training run.

    The MLSH defaults are the paper's: 4 sub-policies, a master choosing one every 5
    steps, re-initialised for each sampled task, 20 master-only warm-up iterations, then
    200 joint iterations (Frans et al. 2017; Kojcev et al.).
    """

    algorithm: str = "mlsh"
    """``mlsh``: the hierarchy; ``ppo``: one flat Gaussian policy, the same code with one
    sub-policy and no master (the baseline)."""
    tasks: str = "tasks/scara_paper.yaml"
    """Task set file (relative to the config file)."""
    env: Mapping[str, Any] = field(default_factory=dict)
    """Overrides of the task set's ``env`` settings (:class:`ReachConfig` fields)."""
    subpolicies: int = 4
    """K: number of shared sub-policies."""
    macro_duration: int = 5
    """N: the master chooses a sub-policy every N control steps."""
    warmup: int = 20
    """W: iterations per task in which only the master learns."""
    joint_updates: int = 200
    """U: iterations per task in which master and sub-policies learn."""
    num_envs: int = 8
    """Parallel environments."""
    envs_per_task: int = 2
    """Environments sharing one task and one master (a "worker" of MLSH)."""
    task_sampling: str = "stratified"
    """How workers draw tasks each period: ``stratified`` (every task as evenly as the
    workers allow, shuffled) or ``random`` (independently, uniformly)."""
    total_steps: int = 1_500_000
    """Environment steps of the whole run."""
    max_minutes: float = 0.0
    """Stop after this much wall-clock training time (0: no limit)."""
    stop_at_mm: float = 0.0
    """Stop at the first periodic evaluation whose worst task is within this distance
    [mm] (0: never; does not change what is learnt before)."""
    gamma: float = 0.99
    """Discount per control step."""
    gae_lambda: float = 0.95
    """GAE lambda of the sub-policies."""
    master_gae_lambda: float = 0.98
    """GAE lambda of the master (on macro steps; its discount is gamma ** N)."""
    clip: float = 0.2
    """PPO clipping range, both levels."""
    epochs: int = 10
    """PPO epochs per iteration (sub-policies and critic)."""
    minibatch_size: int = 400
    """Samples per sub-policy minibatch."""
    master_epochs: int = 10
    """PPO epochs per iteration of each master."""
    sub_lr: float = 3e-4
    """Learning rate of the sub-policies and the low-level critic."""
    sub_lr_final: float = 3e-5
    """Learning rate reached at the end of the run (linear annealing)."""
    master_lr: float = 1e-2
    """Learning rate of the masters."""
    hidden: int = 64
    """Width of the sub-policies' and critic's two hidden layers."""
    sharing: str = "residual"
    """What the sub-policies share: ``none`` (separate networks, the original MLSH),
    ``trunk`` (hidden layers), ``residual`` (hidden layers and a base output layer; each
    sub-policy adds a residual output layer and has its own standard deviation), ``joint``
    (as ``residual``, with one network acting joint by joint on each joint's own features:
    carries over to other joint counts; needs ``env.joint_features``)."""
    master: str = "per_task"
    """``per_task`` (the paper's): each worker's master is re-initialised for every task it
    draws, and the last one trained on a task acts on it; a task the run never trained
    on has none (sub-policy 0). ``shared``: one master for every task, never
    re-initialised, trained on every worker's decisions; it reads what the masters read
    (the whole observation: the end-effector error, so the target, and the configuration
    descriptor), and it acts on any task, trained on or not (``evaluate --tasks``,
    ``control``; ``adapt`` starts from it). See docs/learning.md, "A shared master"."""
    master_hidden: int = 32
    """Width of the master's two hidden layers."""
    log_std_init: float = -0.5
    """Initial log standard deviation of the sub-policies' actions."""
    random_subpolicy: float = 0.1
    """Probability that a master's choice is replaced by a random sub-policy in training."""
    ent_coef: float = 0.0
    """Entropy bonus of the sub-policies."""
    master_ent_coef: float = 0.01
    """Entropy bonus of the masters."""
    max_grad_norm: float = 0.5
    """Gradient clipping."""
    normalize_obs: bool = True
    """Normalize observations by running statistics (saved with the policy)."""
    obs_std_floor: float = 0.5
    """Floor of the observation normalizer's standard deviations, as a fraction of the
    largest one in the same spatial vector (``ee_error``, ``ee_velocity``, Jacobian
    columns; the descriptor: at least 0.5), so that inputs constant in training
    (``ee_error[z]`` on planar arms) do not explode on arms where they vary (0: no floor,
    as runs made before this setting; a run started from another one (``init_from``)
    gives that run's normalizer this floor)."""
    scale_rewards: bool = True
    """Divide rewards by the running standard deviation of the discounted return."""
    eval_every: int = 10
    """Iterations between evaluations (the best evaluated checkpoint is kept)."""
    eval_episodes: int = 4
    """Episodes per task in each periodic evaluation (random initial joint states)."""
    eval_screen_mm: float = 0.0
    """Screen the periodic evaluations [mm]: each first runs the episodes of one task
    (the task farthest at the last evaluation; the full evaluation's episodes of it,
    from the same starts, which it then takes as they are) and the other tasks' only if
    that task ended within this distance on average, which an evaluation within it
    implies. So the first evaluation within this distance, or a smaller one
    (``stop_at_mm``: a larger one is refused), comes at the same iteration with the same
    numbers, and a screened-out one costs one task's episodes at most; their rows stay
    empty and ``best.pt`` is the best full evaluation. After an evaluation within the
    distance the next is not screened. 0: every periodic evaluation is full."""
    checkpoint_every: int = 10
    """Iterations between checkpoints."""
    seed: int = 0
    """Seed of everything (same seed, same run on CPU)."""
    init_from: str = ""
    """A run folder (or checkpoint file) whose sub-policies, critic and observation
    normalization start this run (relative to the config file); empty: fresh networks."""
    freeze_subpolicies: bool = False
    """Keep the sub-policies and the normalization fixed (only masters and the critic
    learn): MLSH's fast adaptation to new tasks."""
    threads: int = 1
    """Threads of the updates: with 2 or more, each minibatch's two halves (and the
    masters' two halves) run side by side in compiled parts, and torch's own products
    (``sharing: none``, float64) on that many threads. Each run is deterministic at its
    count; counts above 1 round the sums otherwise, so a resumed run keeps it."""
    collect_slices: int = 0
    """Slices of the environments the local backend steps side by side, each on a thread
    of its own with one MuJoCo thread (the numbers do not depend on it). 0: 2 when the
    process may use 2 CPUs or more, unless the sub-policies act joint by joint in NumPy
    (their NumPy forward holds the GIL too long for two slices to overlap; with
    ``compiled_policy`` they run in 2), else 1 (one slice on every CPU's MuJoCo thread)."""
    compiled_policy: bool = False
    """Act in training's rollouts with the compiled policy and masters (numba kernels,
    which release the GIL) instead of NumPy: the same numbers to rounding (sums in
    another order), which moves a run's trajectory, so a resumed run keeps it. Its
    evaluations (training's and ``modrobot evaluate``'s) act with the compiled means too
    (:class:`~modrobot.learning.mlsh.numpy_policy.NumpyPolicy`'s ``compiled``), so they
    evaluate the policy the rollouts ran, and agree with each other to the bit."""
    overlap_eval: bool = True
    """Collect the next iteration's episodes while an evaluation runs (on a thread; both
    act with the same policy, so the numbers are those without it)."""
    overlap_collect: bool = False
    """Collect the next iteration's episodes while this iteration's updates run (on a
    thread), by the policy and masters before those updates: every batch is collected by
    the policy one update old, which changes what is learnt (PPO's ratios start away from
    1); see docs/learning.md, "Speed"."""

    def __post_init__(self) -> None:
        def bad(name: str, expected: str) -> LearningError:
            return LearningError(f"{name}: expected {expected}, got {getattr(self, name)!r}")

        if self.algorithm not in ALGORITHMS:
            raise bad("algorithm", f"one of {ALGORITHMS}")
        if self.sharing not in SHARING:
            raise bad("sharing", "one of " + ", ".join(repr(v) for v in SHARING))
        if self.master not in MASTERS:
            raise bad("master", "one of " + ", ".join(repr(v) for v in MASTERS))
        if self.master == "shared" and self.algorithm != "mlsh":
            raise LearningError(
                f"master: 'shared' with algorithm: {self.algorithm!r}: expected algorithm: "
                "'mlsh' (flat PPO has one policy and no master to share); set master: "
                "'per_task' (the default) or leave it out"
            )
        if self.task_sampling not in ("stratified", "random"):
            raise bad("task_sampling", "'stratified' or 'random'")
        for name in (
            "subpolicies",
            "macro_duration",
            "num_envs",
            "envs_per_task",
            "epochs",
            "minibatch_size",
            "master_epochs",
            "eval_every",
            "eval_episodes",
            "checkpoint_every",
            "hidden",
            "master_hidden",
            "threads",
        ):
            if not isinstance(getattr(self, name), int) or getattr(self, name) < 1:
                raise bad(name, "a positive integer")
        for name in ("warmup", "joint_updates", "total_steps", "collect_slices"):
            if not isinstance(getattr(self, name), int) or getattr(self, name) < 0:
                raise bad(name, "a non-negative integer")
        if self.num_envs % self.envs_per_task:
            raise LearningError(
                f"num_envs ({self.num_envs}) must be a multiple of envs_per_task "
                f"({self.envs_per_task})"
            )
        if self.algorithm == "mlsh" and self.joint_updates < 1:
            raise bad("joint_updates", "at least 1 for MLSH")
        for name in ("gamma", "gae_lambda", "master_gae_lambda", "random_subpolicy"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise bad(name, "a number in [0, 1]")
        if not self.eval_screen_mm >= 0.0:
            raise bad("eval_screen_mm", "a distance >= 0 [mm] (0: no screen)")
        if 0.0 < self.eval_screen_mm < self.stop_at_mm:  # it would leave out the stop
            raise LearningError(
                f"eval_screen_mm: expected 0 or at least stop_at_mm ({self.stop_at_mm!r} mm: "
                "a screen under the stopping distance leaves out evaluations that would "
                f"stop the run), got {self.eval_screen_mm!r}"
            )
        if not 0.0 <= self.obs_std_floor <= 1.0:
            raise bad("obs_std_floor", "a number in [0, 1] (0: no floor)")
        for name in ("sub_lr", "master_lr", "clip", "max_grad_norm"):
            if not getattr(self, name) > 0:
                raise bad(name, "a positive number")

    # ------------------------------------------------------------------ derived values
    @property
    def workers(self) -> int:
        """Number of MLSH workers (each: a task, a master, ``envs_per_task`` envs)."""
        return self.num_envs // self.envs_per_task

    @property
    def k(self) -> int:
        """Sub-policies in use (1 for flat PPO)."""
        return 1 if self.algorithm == "ppo" else self.subpolicies

    @property
    def period(self) -> int:
        """Iterations per task: W + U (flat PPO: switches tasks every U iterations)."""
        return (self.warmup if self.algorithm == "mlsh" else 0) + max(self.joint_updates, 1)

    # ------------------------------------------------------------------ I/O
    @classmethod
    def fields(cls) -> dict[str, dataclasses.Field[Any]]:
        """The settings, by name."""
        return {f.name: f for f in dataclasses.fields(cls)}

    @classmethod
    def from_dict(
        cls, data: Mapping[str, Any], where: str = "config", lines: Any = None
    ) -> TrainConfig:
        """A config from plain data; unknown keys are errors with the nearest name, and a
        value of the wrong kind or out of range is an error naming ``where`` (with the
        key's line in ``lines``, the file's mapping, when it has one) and the key."""
        names = cls.fields()

        def at(key: str) -> str:
            return str(where_in(where, lines, key))

        for key in data:
            if key not in names:
                raise LearningError(f"{at(key)}: unknown setting {key!r}{did_you_mean(key, names)}")
        values = {}
        for key, raw in data.items():
            value = checked(str(names[key].type), raw, f"{at(key)}: {key}")
            if key == "env" and not isinstance(value, Mapping):
                raise LearningError(
                    f"{at(key)}: env: expected a mapping of settings, got {value!r}"
                )
            values[key] = dict(value) if key == "env" else value
        try:
            return cls(**values)  # type: ignore[arg-type]
        except LearningError as e:  # the checks of __post_init__: the file and line said
            key = str(e).split(":", 1)[0]
            raise LearningError(f"{at(key)}: {e}") from None

    @classmethod
    def from_yaml(
        cls,
        path: str | Path,
        *,
        defaults: Mapping[str, Any] | None = None,
        saved: bool = False,
    ) -> TrainConfig:
        """Read a config file; ``tasks`` is resolved relative to it. ``defaults``: values of
        settings the file lacks, instead of the dataclass defaults. ``saved``: a run's saved
        ``config.yaml``, read as the run ran (:func:`saved_settings`)."""
        data = load_yaml(read_source(path), str(path))
        if not isinstance(data, dict):
            raise LearningError(f"{path}: expected a mapping of settings")
        lines = data
        data = {**(defaults or {}), **data}
        if saved:
            data = saved_settings(data)
        if "tasks" in data:
            data["tasks"] = str((Path(path).parent / str(data["tasks"])).resolve())
        if data.get("init_from"):
            data["init_from"] = str((Path(path).parent / str(data["init_from"])).resolve())
        return cls.from_dict(data, where=str(path), lines=lines)

    def with_overrides(self, overrides: Sequence[str]) -> TrainConfig:
        """A copy with ``key=value`` overrides (values in YAML syntax; ``env.key=v`` too)."""
        data = self.to_dict()
        for item in overrides:
            key, sep, text = item.partition("=")
            if not sep:
                raise LearningError(f"override {item!r}: expected KEY=VALUE")
            try:
                value = yaml.safe_load(text)
            except yaml.YAMLError:
                raise LearningError(f"override {item!r}: the value is not valid YAML") from None
            if key.startswith("env."):
                data["env"] = {**data["env"], key[4:]: value}
            else:
                data[key] = value
        return TrainConfig.from_dict(data, where="override")

    def to_dict(self) -> dict[str, Any]:
        """The config as plain data."""
        out = dataclasses.asdict(self)
        out["env"] = dict(self.env)
        return out

    def to_yaml(self) -> str:
        """The config as YAML."""
        return str(yaml.safe_dump(self.to_dict(), sort_keys=False))
