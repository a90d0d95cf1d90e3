"""``modrobot evaluate``: a trained run's results as a table beside the paper's, JSON and
plots (learning curves, end-effector trajectories over the logo, sub-policy timelines)."""

from __future__ import annotations

import dataclasses
import json
import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..._files import write_atomic
from ..._marked import FolderKind
from ...errors import LearningError
from ..envs.perturb import Perturbation, perturbation_of
from ..envs.taskset import TaskSet
from ..mlsh.checkpoint import load_checkpoint
from ..mlsh.metrics import read_metrics
from ..mlsh.numpy_policy import NumpyPolicy
from ..mlsh.runs import check_task_files
from ..mlsh.train_config import TrainConfig, saved_settings
from .evaluate import EvalResult, evaluate

if TYPE_CHECKING:
    from ..envs.reach import ReachTask
    from ..mlsh.policy import Hierarchy

LOGO_POINTS = {
    "H": (0.3305805, -0.1326121),
    "O": (0.3325683, 0.0657366),
    "H-right": (0.3305805, -0.0985179),
    "O-left": (0.3355224, 0.0344309),
    "S": (0.3013209, 0.1647450),
}
"""Points of the printed H-ROS logo (base frame, m), as in the original environment."""

LOGO_BOX = ((0.2852485, 0.3883636), (-0.1746508, 0.1701576))


def load_run(
    run_dir: str | Path, checkpoint: str = "best"
) -> tuple[TrainConfig, Hierarchy, dict[str, Any]]:
    """The config, policy and raw state of a run's checkpoint (``best`` or ``last``)."""
    from ..mlsh.policy import Hierarchy

    cfg, state = _run_state(run_dir, checkpoint, arrays=False)
    return cfg, Hierarchy.from_state(state["policy"]), state


def load_run_numpy(
    run_dir: str | Path, checkpoint: str = "best"
) -> tuple[TrainConfig, NumpyPolicy, dict[str, Any]]:
    """As :func:`load_run`, without torch: the policy in NumPy, tensors as arrays (its
    means compiled, as the run's rollouts and evaluations computed them, when it trained
    with ``compiled_policy``)."""
    cfg, state = _run_state(run_dir, checkpoint, arrays=True)
    policy = NumpyPolicy.from_state(state["policy"])
    if cfg.compiled_policy:
        policy = dataclasses.replace(policy, compiled=True)
    return cfg, policy, state


def _run_state(
    run_dir: str | Path, checkpoint: str, arrays: bool
) -> tuple[TrainConfig, dict[str, Any]]:
    run = Path(run_dir)
    if not run.is_dir():
        raise LearningError(f"{run}: no such run folder")
    path = run / ("best.pt" if checkpoint == "best" else "checkpoint.pt")
    if checkpoint == "best" and not path.exists():
        path = run / "checkpoint.pt"
    state = load_checkpoint(path, arrays=arrays)
    check_task_files(run, state, path)  # edited since training: refused, naming the file
    config = saved_settings(state["config"])  # as it ran (older runs' settings)
    tasks = Path(config["tasks"])
    if not tasks.is_absolute():  # the run folder's own copy of the task set
        config["tasks"] = str((run / tasks).resolve())
    return TrainConfig.from_dict(config, where=str(path)), state


def taskset_of(cfg: TrainConfig, perturbed: bool | Perturbation = False) -> TaskSet:
    """The run's task set, nominal or perturbed (``True``: the default model)."""
    return TaskSet.from_yaml(
        cfg.tasks,
        env=dict(cfg.env),
        schedule="fixed",
        perturbation=perturbation_of(perturbed),
    )


def acting_name(policy: NumpyPolicy, task: str) -> str | None:
    """What acts on ``task``, as results name it: the task's own master, ``shared``, the
    unseen rule's name (``ik``), or ``None`` (sub-policy 0 throughout)."""
    from ..mlsh.numpy_policy import SHARED, UNSEEN

    driver = policy.driver(task)
    if driver == UNSEEN:  # the run's rule for tasks no master acts on
        return policy.unseen
    return "shared" if driver == SHARED else driver


SCREEN_MM = 1.0
"""The rule ``screened`` tries the sub-policies that, each held alone, bring every own task
of the run within this distance [mm] (mean final distance over the screening episodes)."""

SCREEN_EPISODES = 4
"""Episodes per own task and sub-policy of the screening (the trainer's periodic
evaluation's count)."""

SCREEN_SEED = 0
"""The screening episodes' seed (not an evaluation's: 12345 by default)."""


@dataclass(frozen=True)
class Screening:
    """Which sub-policies the rule ``screened`` tries, from the run's own tasks.

    Attributes:
        order: The sub-policies it tries, in index order: those whose worst own task is
            within :data:`SCREEN_MM`, or, if none is, the one with the lowest worst.
        worst_mm: Each sub-policy's worst own task held alone [mm], by index.
    """

    order: tuple[int, ...]
    worst_mm: tuple[float, ...]

    def to_json(self) -> dict[str, Any]:
        return {
            "order": list(self.order),
            "worst_mm": [round(v, 4) for v in self.worst_mm],
            "within_mm": SCREEN_MM,
            "episodes": SCREEN_EPISODES,
            "seed": SCREEN_SEED,
        }


def screen_subpolicies(
    policy: NumpyPolicy,
    own: TaskSet,
    *,
    episodes: int = SCREEN_EPISODES,
    seed: int = SCREEN_SEED,
) -> Screening:
    """Each sub-policy of ``policy`` held alone on the run's own tasks ``own`` (no master;
    ``episodes`` per task from ``seed``), and those the rule ``screened`` tries: every one
    whose worst task is within :data:`SCREEN_MM`, else the best one alone."""
    from .evaluate import Evaluator

    alone = dataclasses.replace(policy, masters={}, shared=None)
    evaluator = Evaluator(own, episodes)
    try:
        worst = []
        for k in range(policy.k):
            held = alone.with_unseen("screened", own.layout, screened=(k,))
            worst.append(evaluator.run(held, seed=seed).worst_mm)
    finally:
        evaluator.close()
    order = tuple(k for k, mm in enumerate(worst) if mm <= SCREEN_MM)
    return Screening(order or (min(range(len(worst)), key=worst.__getitem__),), tuple(worst))


def with_rule(
    policy: NumpyPolicy,
    rule: str,
    tasks: TaskSet,
    cfg: TrainConfig,
    where: str = "--unseen",
) -> tuple[NumpyPolicy, Screening | None]:
    """``policy`` acting by the unseen ``rule`` on ``tasks`` (the task set it acts on, its
    padded layout), the one reading of the rule for evaluate, control and the benchmarks:
    for ``screened``, the run's own tasks (``cfg``) screened first
    (:func:`screen_subpolicies`) when some task of ``tasks`` acts by it, returned too."""
    if rule != "screened":
        return policy.with_unseen(rule, tasks.layout, where), None
    from ..mlsh.numpy_policy import UNSEEN

    probe = policy.with_unseen(rule, tasks.layout, where, screened=(0,))
    if all(probe.driver(name) != UNSEEN for name in tasks.task_names):
        return probe, None  # every task has a master (or flat PPO): the rule acts on none
    key = (policy.fingerprint(), cfg.tasks, repr(sorted(dict(cfg.env).items())))
    if key not in _SCREENINGS:  # once per run and process (a benchmark's task sets)
        _SCREENINGS[key] = screen_subpolicies(policy, taskset_of(cfg))
    screening = _SCREENINGS[key]
    return policy.with_unseen(rule, tasks.layout, where, screening.order), screening


_SCREENINGS: dict[tuple[str, str, str], Screening] = {}


def evaluate_run(
    run_dir: str | Path,
    *,
    episodes: int = 20,
    checkpoint: str = "best",
    perturbed: bool | Perturbation = False,
    seed: int = 12345,
    plots: bool = True,
    out_dir: str | Path | None = None,
    video: VideoOptions | None = None,
    tasks: str | Path | None = None,
    master: str | None = None,
    unseen: str = "first",
) -> dict[str, Any]:
    """Evaluate a run; writes ``results.json``, ``results.md`` and plots into ``out_dir``
    (default: ``build/eval/<run folder name>`` in the current folder: the run folder, which
    may be a pretrained run in the source tree, is never written), and with ``video`` an
    MP4 of the first episodes of every task (:class:`VideoOptions`).

    The run's task files must be those it was trained on (checked against the hashes its
    checkpoint recorded; older runs: against the task-set fingerprint, with a warning).

    ``tasks``: evaluate on that task set instead, zero-shot (its robots, targets and
    episode settings, the run's observation settings:
    :func:`~modrobot.learning.results.transfer.taskset_for_run`); a task acts with the
    master trained under its name, or with ``master``'s (a trained task) when given, else
    with the run's shared master (``master: shared``), else by the rule ``unseen``
    (:data:`~modrobot.learning.mlsh.numpy_policy.UNSEEN_RULES`: ``first``, sub-policy 0
    throughout; ``ik``, the sub-policy nearest the damped least-squares step;
    ``screened``, the sub-policies that reach the run's own tasks alone, the next whenever
    the end effector stops closing in: :func:`with_rule`, ``results.json``'s
    ``screened``), which also serves the run's own tasks that kept no master. Default ``out_dir``:
    ``build/eval/<run>-<task set name>``.

    ``perturbed``: also evaluate the same episodes perturbed, ``True`` by the default
    reality-gap model, or by a :class:`~modrobot.learning.envs.perturb.Perturbation`
    given (``Perturbation.only("latency")``: one part alone); ``results.json`` lists the
    parts (``perturbation``).

    Returns:
        ``{"json": ..., "markdown": ..., "out": folder, "written": [paths],
        "videos": [paths], "warnings": [text]}``.

    Raises:
        LearningError: No run, a damaged checkpoint, or task files changed since training.
        MissingExtraError: ``video`` without the video extra.
        RenderError, VideoError: A video cannot be rendered or written.
    """
    if episodes < 1:
        raise LearningError(f"--episodes: expected a positive number, got {episodes}")
    run = Path(run_dir)
    out = Path(out_dir) if out_dir is not None else default_out(run)
    if tasks is not None and out_dir is None:
        out = out.with_name(f"{out.name}-{Path(tasks).stem}")
    here, inside = run.resolve(), out.resolve()
    if inside == here or here in inside.parents:
        raise LearningError(
            f"--out {out}: the run folder {run} or inside it; evaluate never writes into a "
            "run: choose another output folder"
        )
    if video is not None:
        video.check(run, episodes, out)
    cfg, policy, state = load_run_numpy(run, checkpoint)  # NumPy only: no torch to load
    if tasks is not None:  # another task set, with the run's observation settings
        from .transfer import masters_for, run_observation, taskset_for_run

        settings = run_observation(cfg, policy.act_dim)

        def task_set(perturbed: bool | Perturbation) -> TaskSet:
            return taskset_for_run(tasks, settings, policy.obs_dim, run=run, perturbed=perturbed)

        nominal_set = task_set(False)
        policy = dataclasses.replace(
            policy, masters=masters_for(policy.masters, nominal_set.task_names, master)
        )
        warnings: list[str] = []
    else:
        if master is not None:
            raise LearningError("--master: only with --tasks (a run's own tasks have theirs)")
        nominal_set = taskset_of(cfg)
        warnings = _check_fits(run, cfg, policy, state, nominal_set)

        def task_set(perturbed: bool | Perturbation) -> TaskSet:
            return taskset_of(cfg, perturbed=perturbed)

    policy, screening = with_rule(policy, unseen, nominal_set, cfg)
    record = 0
    if video is not None:
        record = video.episodes
        for task in nominal_set.tasks:
            video.fps(task)  # a stride that cannot be met: refused before the evaluation
    nominal = evaluate(policy, nominal_set, episodes=episodes, seed=seed, record=record)
    pert, pert_set = None, None
    if perturbed:
        pert_set = task_set(perturbed)
        pert = evaluate(policy, pert_set, episodes=episodes, seed=seed)
        pert.perturbed = True
    data = results_json(nominal, pert, nominal_set, cfg, state)
    model = perturbation_of(perturbed)
    if model is not None:  # the parts of the model the perturbed episodes had
        data["perturbation"] = list(model.components)
    for row in data["tasks"]:  # an entry's own perturbation acts instead (in both columns)
        own = nominal_set.tasks[nominal_set.index(row["task"])].perturbation
        if own is not None:
            row["perturbation"] = list(own.components)
        if pert_set is not None and "perturbed" in row:
            acted = pert_set.tasks[pert_set.index(row["task"])].perturbation
            if acted != model:
                row["perturbed"]["perturbation"] = list(acted.components) if acted else []
    if tasks is not None:
        data["task_set"] = str(tasks)
    if screening is not None:  # the sub-policies the rule screened tries, and why
        data["screened"] = screening.to_json()
    if tasks is not None or unseen != "first":  # own tasks too when a rule acted on some
        for row in data["tasks"]:  # the master that acted (None: sub-policy 0 throughout)
            row["master"] = master if master is not None else acting_name(policy, row["task"])
    md = results_markdown(data)

    def refuse(problem: str) -> LearningError:
        return LearningError(problem)

    # out is replaced as a whole, only when empty or an earlier evaluation (its marker
    # lists every file): as builds and imports (modrobot._marked)
    with EVALUATION.replacing(out, refuse) as tmp:
        names = _write_results(tmp, run, data, md, cfg, policy, nominal, plots)
    written = [out / name for name in names]
    videos = [] if video is None else video.write(nominal, nominal_set)
    return {
        "json": data,
        "markdown": md,
        "out": out,
        "written": written,
        "videos": videos,
        "warnings": warnings,
    }


@dataclass(frozen=True)
class VideoOptions:
    """The videos ``modrobot evaluate --video`` writes: per task, its first ``episodes``
    episodes, each an MP4 of the robot and its target marker, one frame every ``stride``
    control steps (``steps // stride`` frames, the pose after steps ``stride``,
    ``2 stride``, ...), played in real time.

    Attributes:
        path: A folder (``<task>.mp4`` in it, ``<task>-ep<e>.mp4`` for several episodes)
            or an ``.mp4`` file (that name for one video, else ``<stem>-<task>...mp4``
            beside it).
        episodes: Episodes per task to record (1 to the episodes evaluated).
        stride: Control steps per frame.
        width: Frame width [pixels] (even).
        height: Frame height [pixels] (even).
    """

    path: Path
    episodes: int = 1
    stride: int = 2
    width: int = 480
    height: int = 360

    def check(self, run: Path, evaluated: int, results: Path) -> None:
        """Refuse settings that cannot be met, before anything is evaluated (``results``:
        the folder of the results, replaced whole, so no place for videos)."""
        from ...kinematics.video import need_video

        if not 1 <= self.episodes <= evaluated:
            raise LearningError(
                f"--video-episodes: expected 1 to {evaluated} (the episodes evaluated per "
                f"task), got {self.episodes}"
            )
        if self.stride < 1:
            raise LearningError(f"--video-stride: expected a positive number, got {self.stride}")
        if not (16 <= self.width <= 4096 and 16 <= self.height <= 4096) or (
            self.width % 2 or self.height % 2
        ):
            raise LearningError(
                f"--video-size: expected an even width and height of 16 to 4096 pixels, got "
                f"{self.width}x{self.height}"
            )
        here, inside = run.resolve(), Path(self.path).resolve()
        if inside == here or here in inside.parents:
            raise LearningError(
                f"--video {self.path}: the run folder {run} or inside it; evaluate never "
                "writes into a run: choose another place"
            )
        there = results.resolve()
        if inside == there or there in inside.parents:
            raise LearningError(
                f"--video {self.path}: the results folder {results} or inside it, which "
                "evaluate replaces whole: choose another place"
            )
        need_video("modrobot evaluate --video")

    def targets(self, names: list[str]) -> list[tuple[str, int, Path]]:
        """``(task, episode, file)`` of every video, in the order written."""
        jobs = [(t, e) for t in names for e in range(self.episodes)]
        single = Path(self.path).suffix.lower() == ".mp4"
        out = []
        for task, e in jobs:
            stem = _file_name(task) + (f"-ep{e}" if self.episodes > 1 else "")
            if not single:
                out.append((task, e, Path(self.path) / f"{stem}.mp4"))
            elif len(jobs) == 1:
                out.append((task, e, Path(self.path)))
            else:
                p = Path(self.path)
                out.append((task, e, p.with_name(f"{p.stem}-{stem}.mp4")))
        return out

    def fps(self, task: ReachTask) -> float:
        """The frame rate of ``task``'s videos [frames/s]: real time.

        Raises:
            LearningError: A stride longer than the episodes, or above 240 frames/s.
        """
        from ...kinematics.video import MAX_FPS

        if self.stride > task.config.max_steps:
            raise LearningError(
                f"--video-stride: expected at most the episode's {task.config.max_steps} "
                f"steps, got {self.stride}"
            )
        control = float(task.model.opt.timestep) * task.config.substeps  # [s]
        if 1.0 / (control * self.stride) > MAX_FPS:
            least = math.ceil(1.0 / (control * MAX_FPS))
            raise LearningError(
                f"--video-stride: {self.stride} gives more than {MAX_FPS:g} frames/s at "
                f"{control:g} s per control step; expected at least {least}"
            )
        return 1.0 / (control * self.stride)

    def write(self, result: EvalResult, taskset: TaskSet) -> list[Path]:
        """Render the recorded episodes of ``result``; returns the files written."""
        from ...kinematics.video import render_video

        written = []
        for task_name, e, path in self.targets(list(result.episodes)):
            episode = result.episodes[task_name][e]
            task = taskset.tasks[taskset.index(task_name)]
            if episode.q is None:
                raise LearningError(f"{task_name}: episode {e} has no recorded joint positions")
            render_video(
                task.assembly,
                path,
                episode.q[self.stride - 1 :: self.stride],
                fps=self.fps(task),
                width=self.width,
                height=self.height,
                target=episode.target,
            )
            written.append(path)
        return written


def _file_name(task: str) -> str:
    """A task name as a file name: characters other than letters, digits, ``-``, ``_``
    and ``.`` become ``_``."""
    return re.sub(r"[^A-Za-z0-9_.-]", "_", task).lstrip(".") or "task"


EVALUATION_MARKER = ".modrobot-eval.json"
"""Marker of a folder ``modrobot evaluate`` wrote (see :mod:`modrobot._marked`)."""

EVALUATION_FILES = (
    "results.json",
    "results.md",
    "learning_curve.png",
    "trajectories.png",
    "subpolicies.png",
)


def _legacy_evaluation(folder: Path, files: list[str], folders: list[str]) -> str | None:
    """Why an unmarked folder is not one evaluate wrote before the marker existed: that
    holds ``results.json`` and only :data:`EVALUATION_FILES`."""
    unknown = [f for f in files if f not in EVALUATION_FILES] + folders
    if unknown or "results.json" not in files:
        first = unknown[0] if unknown else files[0]
        return f"it holds {first}, which no evaluation wrote (and no {EVALUATION_MARKER})"
    return None


EVALUATION = FolderKind(
    EVALUATION_MARKER,
    "modrobot-evaluation",
    "evaluation",
    legacy=_legacy_evaluation,
    writes=EVALUATION_FILES,
)


def _write_results(
    out: Path,
    run: Path,
    data: dict[str, Any],
    md: str,
    cfg: Any,
    policy: Any,
    nominal: Any,
    plots: bool,
) -> list[str]:
    """Write the results (and plots) into ``out``; returns the names written."""
    written = [out / "results.json", out / "results.md"]
    write_atomic(written[0], json.dumps(data, indent=2) + "\n")
    write_atomic(written[1], md)
    if plots:
        from .plots import plot_learning_curves, plot_subpolicies, plot_trajectories

        rows = read_metrics(run / "metrics.csv")
        if rows:
            written.append(out / "learning_curve.png")
            plot_learning_curves({cfg.algorithm: rows}, written[-1])
        written.append(out / "trajectories.png")
        plot_trajectories(nominal, written[-1], logo=LOGO_POINTS, box=LOGO_BOX)
        if policy.k > 1:
            written.append(out / "subpolicies.png")
            plot_subpolicies(nominal, written[-1])
    return [p.name for p in written]


def default_out(run: Path) -> Path:
    """Where ``evaluate`` writes without ``--out``: ``build/eval/<run folder name>``."""
    return Path("build") / "eval" / (Path(run).resolve().name or "run")


def _check_fits(
    run: Path,
    cfg: TrainConfig,
    policy: Hierarchy | NumpyPolicy,
    state: dict[str, Any],
    tasks: TaskSet,
) -> list[str]:
    """Refuse a task set the policy cannot act on; warn when its fingerprint differs
    from the run's while its files are unchanged (modules or modrobot changed)."""
    where = Path(cfg.tasks)
    names = state.get("task_names")
    if names is not None and list(names) != list(tasks.task_names):
        raise LearningError(
            f"{where}: changed since training: tasks {', '.join(tasks.task_names)}, the run "
            f"was trained on {', '.join(names)}"
        )
    if (policy.obs_dim, policy.act_dim) != (int(tasks.layout.size), int(tasks.max_dof)):
        raise LearningError(
            f"{where}: changed since training: the policy takes {policy.obs_dim} observations "
            f"and {policy.act_dim} joints, the task set now gives {int(tasks.layout.size)} and "
            f"{int(tasks.max_dof)}"
        )
    recorded = state.get("fingerprint")
    now = tasks.fingerprint()
    older = not state.get("fingerprint_perturbations")  # its hash without perturbations
    if recorded is None or recorded == now:
        return []
    if older and recorded == tasks.fingerprint(perturbations=False):
        return []
    trained = TaskSet.from_yaml(cfg.tasks, env=dict(cfg.env), schedule="fixed")
    if not older and recorded == trained.fingerprint():
        return []  # trained under the set's own perturbation, which ``tasks`` leaves out
    if state.get("task_files"):
        why = "its task files are unchanged: the catalog's modules or modrobot changed"
    else:
        why = "the run does not record its task files (an older run): the task files, "
        why += "the catalog's modules or modrobot changed"
    made = state.get("versions", {}).get("modrobot")
    made_with = f" (trained with modrobot {made})" if made else ""
    return [
        f"{run}: the task set's fingerprint differs from the one trained on ({recorded}, now "
        f"{now}); {why} since training{made_with}; the results may not be comparable"
    ]


def results_json(
    nominal: EvalResult,
    pert: EvalResult | None,
    taskset: TaskSet,
    cfg: TrainConfig,
    state: dict[str, Any],
) -> dict[str, Any]:
    """Per task: configuration, target, distances (mm), success rates, sequences."""
    tasks = []
    pert_rows = {r["task"]: r for r in pert.task_table()} if pert else {}
    for row in nominal.task_table():
        task = taskset.tasks[taskset.index(row["task"])]
        entry = {
            "task": row["task"],
            "configuration": task.assembly.name,
            "dof": task.dof,
            "target": row["target"],
            "episodes": row["episodes"],
            "distance_mm_mean": round(row["distance_mm_mean"], 4),
            "distance_mm_std": round(row["distance_mm_std"], 4),
            "distance_mm_max": round(row["distance_mm_max"], 4),
            "success_5mm": row["success_5mm"],
            "success_1mm": row["success_1mm"],
            "subpolicy_sequence": row["sequence"],
            "sequence_consistency": round(row["sequence_consistency"], 4),
            "reference": task.reference,
        }
        if row["task"] in pert_rows:
            p = pert_rows[row["task"]]
            entry["perturbed"] = {
                k: round(p[k], 4) if isinstance(p[k], float) else p[k]
                for k in (
                    "distance_mm_mean",
                    "distance_mm_std",
                    "distance_mm_max",
                    "success_5mm",
                    "success_1mm",
                )
            }
        tasks.append(entry)
    return {
        "algorithm": cfg.algorithm,
        "iteration": int(state.get("iteration", 0)),
        "env_steps": int(state.get("env_steps", 0)),
        "train_wall_s": round(float(state.get("wall", 0.0)), 1),
        "seed": cfg.seed,
        "tasks": tasks,
    }


def results_markdown(data: dict[str, Any]) -> str:
    """The results table (beside the reference numbers when the task set has them)."""
    tasks = data["tasks"]
    refs = sorted({k for t in tasks for k in t["reference"]})
    has_pert = any("perturbed" in t for t in tasks)
    head = ["configuration", "target", "final distance [mm]", "worst [mm]", "<= 5 mm", "<= 1 mm"]
    if has_pert:
        head += ["perturbed [mm]"]
    head += [r.replace("_mm", " [mm]").replace("_", " ") for r in refs]
    if data["algorithm"] == "mlsh":
        head += ["sub-policies (first macro steps)", "consistency"]
    lines = [
        f"# Results: {data['algorithm']}, {data['env_steps']:,} env steps "
        f"({data['train_wall_s'] / 60:.1f} min), seed {data['seed']}",
        "",
        "Final distance: distance from the target of the mean of the last 10 end-effector "
        "positions, mean ± std over episodes starting from random joint states.",
        "",
        "| " + " | ".join(head) + " |",
        "| " + " | ".join(["---"] * 2 + ["---:"] * (len(head) - 2)) + " |",
    ]
    for t in tasks:
        cells = [
            f"{t['configuration']} ({t['dof']} DoF)",
            t["task"],
            f"{t['distance_mm_mean']:.3f} ± {t['distance_mm_std']:.3f}",
            f"{t['distance_mm_max']:.3f}",
            f"{100 * t['success_5mm']:.0f} %",
            f"{100 * t['success_1mm']:.0f} %",
        ]
        if has_pert:
            p = t.get("perturbed", {})
            cells.append(
                f"{p.get('distance_mm_mean', float('nan')):.3f} ± "
                f"{p.get('distance_mm_std', float('nan')):.3f}"
            )
        cells += [f"{t['reference'][r]:.2f}" if r in t["reference"] else "-" for r in refs]
        if data["algorithm"] == "mlsh":
            seq = "".join(str(k) for k in t["subpolicy_sequence"][:12])
            cells += [f"`{seq}`", f"{100 * t['sequence_consistency']:.0f} %"]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def results_text(data: dict[str, Any], width: int = 80) -> str:
    """The results table for a terminal: at most ``width`` columns (the full table, with
    every reference and the sub-policy sequences, is ``results.md``)."""
    tasks = data["tasks"]
    has_pert = any("perturbed" in t for t in tasks)
    mlsh = data["algorithm"] == "mlsh"
    head = ["robot", "task", "mean", "± std", "worst", "<=5mm", "<=1mm"]
    if has_pert:
        head.append("perturb.")
    has_ref = any("paper_sim_mm" in t["reference"] for t in tasks)
    if has_ref:
        head.append("paper")
    if mlsh:
        head.append("consist.")
    rows = []
    for t in tasks:
        row = [
            f"{t['configuration']} ({t['dof']})",
            t["task"],
            f"{t['distance_mm_mean']:.3f}",
            f"{t['distance_mm_std']:.3f}",
            f"{t['distance_mm_max']:.3f}",
            f"{100 * t['success_5mm']:.0f} %",
            f"{100 * t['success_1mm']:.0f} %",
        ]
        if has_pert:
            pert = t.get("perturbed", {}).get("distance_mm_mean")
            row.append("-" if pert is None else f"{pert:.3f}")
        if has_ref:
            sim = t["reference"].get("paper_sim_mm")
            row.append("-" if sim is None else f"{sim:.2f}")
        if mlsh:
            row.append(f"{100 * t['sequence_consistency']:.0f} %")
        rows.append(row)
    widths = [max(len(r[i]) for r in [head, *rows]) for i in range(len(head))]
    spare = width - (sum(widths) + 2 * (len(widths) - 1))
    while spare < 0 and max(widths[:2]) > 7:  # the longer name gives way, cut with "…"
        widths[0 if widths[0] >= widths[1] else 1] -= 1
        spare += 1

    def cell(text: str, i: int) -> str:
        text = text if len(text) <= widths[i] else text[: widths[i] - 1] + "…"
        return text.ljust(widths[i]) if i < 2 else text.rjust(widths[i])

    def line(row: list[str]) -> str:
        return "  ".join(cell(c, i) for i, c in enumerate(row)).rstrip()

    episodes = max((int(t.get("episodes", 0)) for t in tasks), default=0)
    lines = [
        f"{data['algorithm']}, {data['env_steps']:,} env steps "
        f"({data['train_wall_s'] / 60:.1f} min), seed {data['seed']}",
        f"final distance [mm], {episodes} episodes per task"
        + ("; paper: the paper's simulation" if has_ref else ""),
        "",
        line(head),
        line(["-" * w for w in widths]),
        *(line(r) for r in rows),
    ]
    return "\n".join(lines) + "\n"
