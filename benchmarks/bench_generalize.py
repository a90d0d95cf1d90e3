"""MLSH across configurations: the targets of the mixed-family work, one section each.

Sections (``--only NAME ...`` runs some; each trains what it needs, or reuses a finished
run of an earlier section or invocation from ``runs/bench_generalize/``):

``train``
    Joint-by-joint MLSH over ``examples/tasks/mixed_train.yaml`` (the paper's four tasks,
    8 SCARAs, 8 spatial arms of 2-7 joints), in each ``--variant``: ``base`` (per-task
    masters, world-frame features: ``examples/mlsh_mixed.yaml``) and ``shared_frames``
    (``master: shared``, ``env.joint_frames``); ``frames`` (per-task masters,
    ``env.joint_frames``), ``targets`` (``frames`` with ``env.observe_targets``: the
    error and joint features at the servo targets) and ``shared``. The first variant of
    a seed trains for ``--minutes``; the others for the same environment steps (same
    seed); with ``--steps N`` every run trains for N environment steps (seeds compare
    however busy the machine is). Mean final distance per task. Target: <= 1 mm on every
    training task within 20 minutes.
``zeroshot``
    Each ``train`` run on the held-out robots (``heldout_arms``, ``heldout_scara``: seed
    100 of the families, never trained on) and on ``arm_6dof``, zero-shot (its shared
    master, or sub-policy 0 for per-task runs). Mean final distance per robot. Target:
    <= 5 mm on every robot; aim <= 1 mm.
``adapt``
    Fast adaptation of each ``train`` run to the held-out robots (``--adapt-sets``;
    sub-policies frozen) until its worst task is within 1 mm (``stop_at_mm``), against
    flat PPO from scratch with the same observation (``--ppo-steps``, stopping at 1 mm);
    the step ratio. A run already within 1 mm zero-shot is not adapted: 0 steps. Target:
    <= 1 mm within 20,000 steps, >= 10x.
``arm6``
    ``arm_6dof`` from scratch: flat PPO and joint-by-joint MLSH (the first variant) for
    ``--arm6-steps`` steps (300,000 by default), stopping at the first evaluation with
    every target within ``--arm6-stop-mm`` (0.1 mm; 0: never). Target: <= 1 mm.
``robust``
    Every ``train`` run evaluated nominal, under each component of the perturbation model
    alone (gains, damping, masses, noise, latency) and under all of it, on its own tasks
    (the paper's tasks and the spatial arms among them) and on ``arm_6dof``; then each
    fine-tuned under the model for ``--robust-steps`` (``modrobot adapt RUN --tasks
    examples/tasks/mixed_train_robust.yaml --fine-tune``), nominal and perturbed. Target:
    <= 1 mm on both.
``consistency``
    The masters' sequence consistency of every run the other sections made (as the
    paper reports it).
``peer``
    Flat PPO of this code (``algorithm: ppo`` with ``examples/mlsh_scara_joint.yaml``'s
    joint-by-joint sub-policy and joint features) against stable-baselines3's PPO (its
    64x64 MLP, ``examples/mlsh_scara.yaml``'s settings) on the same environment (the
    paper's tasks, the joint features in the observation) and budget (``--peer-steps``),
    each seed one after the other (``bench_speed.against_sb3``): env steps/s and the final
    distance per task over 20 episodes. Target: faster and closer.

``--quick``: a smoke run (a few iterations, a few episodes; numbers meaningless), into
``runs/bench_generalize_quick/``. ``--markdown docs/results.md``: writes (or replaces)
this benchmark's own section of that file only. Heavy: run under the shared lock,
``flock /tmp/modrobot-heavy.lock python benchmarks/bench_generalize.py ...``.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _report import machine, write_section

from modrobot.learning.mlsh.numpy_policy import UNSEEN_RULES
from modrobot.learning.mlsh.train_config import TrainConfig
from modrobot.learning.mlsh.trainer import Trainer
from modrobot.learning.results.report import evaluate_run

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "examples"
TASKS = EXAMPLES / "tasks"
BASE_CONFIG = EXAMPLES / "mlsh_mixed.yaml"
VARIANTS: dict[str, list[str]] = {
    "base": ["master=per_task", "env.joint_frames=false"],
    "shared": ["master=shared", "env.joint_frames=false"],
    "frames": ["master=per_task", "env.joint_frames=true"],
    "shared_frames": ["master=shared", "env.joint_frames=true"],
    "targets": ["master=per_task", "env.joint_frames=true", "env.observe_targets=true"],
}
"""The configurations compared: overrides of ``examples/mlsh_mixed.yaml``."""
HELDOUT = {
    "heldout_arms": TASKS / "heldout_arms.yaml",
    "heldout_scara": TASKS / "heldout_scara.yaml",
}
ARM6 = TASKS / "arm_6dof.yaml"
SECTIONS = ("train", "zeroshot", "adapt", "arm6", "robust", "consistency", "peer")


def log(text: str) -> None:
    print(time.strftime("%H:%M:%S"), text, flush=True)


def load() -> str:
    """The load average, for every number (the machine is shared)."""
    one, five, fifteen = os.getloadavg()
    return f"{one:.2f} {five:.2f} {fifteen:.2f}"


class Bench:
    """The runs and numbers of one invocation."""

    def __init__(self, args: argparse.Namespace) -> None:
        self.args = args
        self.quick = bool(args.quick)
        self.root = ROOT / "runs" / ("bench_generalize_quick" if self.quick else "bench_generalize")
        self.out: dict[str, Any] = {"machine": machine(), "quick": self.quick, "sections": {}}
        self.evaluated: dict[str, dict[str, Any]] = {}  # run label -> evaluation json
        self.loads: dict[str, str] = {}  # run name -> load average after its training

    # ------------------------------------------------------------------ runs
    def config(self, variant: str, seed: int, **changes: Any) -> TrainConfig:
        cfg = TrainConfig.from_yaml(BASE_CONFIG).with_overrides(VARIANTS[variant])
        data = {**cfg.to_dict(), "seed": seed, "max_minutes": 0.0, **changes}
        if self.quick:
            data.update(num_envs=4, warmup=1, joint_updates=2, eval_every=2, eval_episodes=1)
            data["env"] = {**data["env"], "max_steps": 20}
        return TrainConfig.from_dict(data)

    def train(self, cfg: TrainConfig, run: Path) -> dict[str, Any]:
        """Train into ``run`` (a finished run there is reused)."""
        summary = run / "summary.json"
        if summary.exists():
            log(f"{run.name}: done before, reused")
            return dict(json.loads(summary.read_text()))
        if run.exists():
            shutil.rmtree(run)  # an interrupted run of this benchmark: started again
        log(f"{run.name}: training (load {load()})")
        out = Trainer(cfg, run, progress=False).train()
        out["load_after"] = self.loads[run.name] = load()
        log(
            f"{run.name}: {out['env_steps']} steps in {out['wall_s']} s, best worst task "
            f"{out['best_worst_task_mm']:.3f} mm (load {out['load_after']})"
        )
        return out

    def evaluate(
        self, run: Path, tasks: Path | None = None, perturbed: bool = False, unseen: str = "first"
    ) -> Any:
        """``run`` evaluated (once per invocation) on its own tasks or ``tasks``, a task
        without a master acting by the rule ``unseen``; kept by a label that reads
        ``<run> <tasks>[ perturbed][ unseen <rule>]``."""
        episodes = 1 if self.quick else self.args.episodes
        label = f"{run.name} {tasks.stem if tasks else 'own'}" + (" perturbed" * perturbed)
        label += f" unseen {unseen}" if unseen != "first" else ""
        if label not in self.evaluated:
            self.evaluated[label] = evaluate_run(
                run,
                episodes=episodes,
                tasks=tasks,
                perturbed=perturbed,
                plots=False,
                out_dir=self.root / "eval" / label.replace(" ", "-"),
                unseen=unseen,
            )["json"]
        return self.evaluated[label]

    def train_runs(self) -> dict[str, Path]:
        """The ``train`` section's runs, by label (trained here if not there yet)."""
        runs: dict[str, Path] = {}
        for seed in self.args.seeds:
            steps = 0
            for i, variant in enumerate(self.args.variant):
                run = self.root / f"mixed_{variant}_s{seed}"
                if self.args.steps and not self.quick:  # a fixed budget: seeds compare
                    cfg = self.config(variant, seed, total_steps=self.args.steps, max_minutes=60.0)
                elif i == 0:
                    minutes = 0.5 if self.quick else self.args.minutes
                    cfg = self.config(variant, seed, max_minutes=minutes)
                    if self.quick:
                        cfg = self.config(variant, seed, total_steps=4 * 20 * 4)
                else:  # the same env steps as the first (a time cap as a guard only)
                    cfg = self.config(
                        variant, seed, total_steps=steps, max_minutes=1.15 * self.args.minutes
                    )
                summary = self.train(cfg, run)
                steps = steps or int(summary["env_steps"])
                runs[f"{variant}_s{seed}"] = run
        return runs

    # ------------------------------------------------------------------ sections
    def section_train(self) -> dict[str, Any]:
        rows = {}
        for label, run in self.train_runs().items():
            data = self.evaluate(run)
            summary = json.loads((run / "summary.json").read_text())
            rows[label] = {
                "env_steps": summary["env_steps"],
                "wall_s": summary["wall_s"],
                "load_after": self.loads.get(run.name, "(trained before)"),
                "mean_mm": {t["task"]: t["distance_mm_mean"] for t in data["tasks"]},
            }
        return rows

    def section_zeroshot(self) -> dict[str, Any]:
        rows: dict[str, Any] = {}
        for label, run in self.train_runs().items():
            shared = "master=shared" in VARIANTS[label.rsplit("_s", 1)[0]]
            for rule in self.args.unseen:
                if shared and rule != "first":
                    continue  # its shared master acts on every task: no rule
                key = label if rule == "first" else f"{label} unseen {rule}"
                rows[key] = {}
                for name, path in {**HELDOUT, "arm_6dof": ARM6, "own": None}.items():
                    if name == "own" and rule == "first":
                        continue  # the train section's
                    data = self.evaluate(run, path, unseen=rule)
                    rows[key][name] = {t["task"]: t["distance_mm_mean"] for t in data["tasks"]}
                rows[key]["load"] = load()
        return rows

    def section_adapt(self) -> dict[str, Any]:
        budget = 4 * 20 * 4 if self.quick else self.args.adapt_steps
        ppo_budget = 4 * 20 * 4 if self.quick else self.args.ppo_steps
        rows: dict[str, Any] = {}
        for name in self.args.adapt_sets:
            tasks = HELDOUT[name]
            for label, run in self.train_runs().items():
                shared = "master=shared" in VARIANTS[label.rsplit("_s", 1)[0]]
                rule = "first" if shared else self.args.adapt_unseen  # shared: its master
                zero = self.evaluate(run, tasks, unseen=rule)  # as the zeroshot section
                worst = max(t["distance_mm_mean"] for t in zero["tasks"])
                row: dict[str, Any] = {"zero_shot_worst_mm": worst}
                key = label if rule == "first" else f"{label} unseen {rule}"
                if worst <= 1.0:  # nothing to adapt: 0 steps
                    row |= {"steps_to_mm": 0, "best_worst_mm": worst, "adapted": False}
                else:
                    source = TrainConfig.from_dict(
                        {
                            **json.loads(json.dumps(_saved_config(run))),
                            "tasks": str(_run_tasks(run)),
                        }
                    )
                    cfg = _adapted(source, run, tasks, budget, self.quick)
                    adapted = self.root / f"adapt_{name}_{label}"
                    summary = self.train(cfg, adapted)
                    row |= _steps_to(adapted, 1.0) | {
                        "best_worst_mm": summary["best_worst_task_mm"],
                        "adapted": True,
                        "load_after": self.loads.get(adapted.name, "(trained before)"),
                    }
                rows[f"{name}:{key}"] = row
            for seed in self.args.seeds:
                ppo = self.config(
                    self.args.variant[0],
                    seed,
                    algorithm="ppo",
                    master="per_task",  # flat PPO has no master
                    total_steps=ppo_budget,
                    stop_at_mm=1.0,
                    max_minutes=60.0,
                )
                ppo = TrainConfig.from_dict({**ppo.to_dict(), "tasks": str(tasks)})
                folder = self.root / f"adapt_{name}_ppo_s{seed}"
                summary = self.train(ppo, folder)
                rows[f"{name}:ppo_s{seed}"] = _steps_to(folder, 1.0) | {
                    "best_worst_mm": summary["best_worst_task_mm"],
                    "env_steps": summary["env_steps"],
                    "load_after": self.loads.get(folder.name, "(trained before)"),
                }
        rows["load"] = load()
        return rows

    def section_arm6(self) -> dict[str, Any]:
        steps = 4 * 20 * 4 if self.quick else self.args.arm6_steps
        rows: dict[str, Any] = {}
        for seed in self.args.seeds:
            for variant in ("ppo", self.args.variant[0]):
                algorithm = "ppo" if variant == "ppo" else "mlsh"
                cfg = self.config(
                    self.args.variant[0] if variant == "ppo" else variant,
                    seed,
                    algorithm=algorithm,
                    **({"master": "per_task"} if variant == "ppo" else {}),  # PPO: no master
                    total_steps=steps,
                    stop_at_mm=self.args.arm6_stop_mm,
                )
                cfg = TrainConfig.from_dict({**cfg.to_dict(), "tasks": str(ARM6)})
                stop = self.args.arm6_stop_mm
                run = (
                    self.root / f"arm6_{variant}_s{seed}"
                    if stop == 1.0
                    else (self.root / f"arm6_{variant}_s{seed}_stop{stop:g}")
                )
                summary = self.train(cfg, run)
                data = self.evaluate(run)
                rows[f"{variant}_s{seed}"] = {
                    "env_steps": summary["env_steps"],
                    "wall_s": summary["wall_s"],
                    "load_after": self.loads.get(run.name, "(trained before)"),
                    "mean_mm": {t["task"]: t["distance_mm_mean"] for t in data["tasks"]},
                } | _steps_to(run, 1.0)
        rows["load"] = load()
        rows["stop_at_mm"] = self.args.arm6_stop_mm
        return rows

    def section_robust(self) -> dict[str, Any]:
        """Each ``train`` run nominal, under each component of the perturbation model alone
        and under all of it; then the same run fine-tuned under the model
        (``--robust-steps``, :func:`_fine_tuned`), nominal and perturbed. Own tasks and
        ``arm_6dof``; every evaluation on the same episodes (a seed's perturbed episode is
        its nominal one, perturbed)."""
        episodes = 1 if self.quick else self.args.episodes
        rows: dict[str, Any] = {}
        cache = self.root / "eval"
        for label, run in self.train_runs().items():
            rows[label] = _under(run, ROBUST_CASES, episodes, cache)
        steps = 4 * 20 * 4 if self.quick else self.args.robust_steps
        if steps:
            for label, run in self.train_runs().items():
                tuned = self.root / f"robust_{label}_{steps}"
                summary = self.train(_fine_tuned(run, tuned, steps, self.quick), tuned)
                rows[f"robust_{label}"] = _under(tuned, ("none", "all"), episodes, cache)
                rows[f"robust_{label}"] |= {
                    "env_steps": summary["env_steps"],
                    "wall_s": summary["wall_s"],
                    "load": self.loads.get(tuned.name, rows[f"robust_{label}"]["all:load"]),
                }
        return rows

    def section_peer(self) -> dict[str, Any]:
        """:func:`bench_speed.against_sb3` on the joint-by-joint config, per seed (into
        ``runs/bench_generalize/peer_sS``, trained anew)."""
        from bench_speed import against_sb3

        steps = 3_200 if self.quick else self.args.peer_steps
        rows: dict[str, Any] = {}
        for seed in self.args.seeds:
            work = self.root / f"peer_s{seed}"
            log(f"peer seed {seed}: {steps} steps each (load {load()})")
            out = against_sb3(steps, 2 if self.quick else 20, work, "mlsh_scara_joint.yaml", seed)
            rows[f"s{seed}"] = out | {"load": load()}
        return rows

    def section_consistency(self) -> dict[str, Any]:
        if not self.evaluated:  # alone: the train runs' own evaluations
            for run in self.train_runs().values():
                self.evaluate(run)
        rows = {}
        for label, data in self.evaluated.items():
            if data["algorithm"] != "mlsh":
                continue
            values = [t["sequence_consistency"] for t in data["tasks"]]
            rows[label] = {"mean": round(sum(values) / len(values), 4), "min": min(values)}
        return rows

    def run(self) -> dict[str, Any]:
        for name in self.args.only or SECTIONS:
            log(f"section {name} (load {load()})")
            self.out["sections"][name] = getattr(self, f"section_{name}")()
        self.out["load_at_end"] = load()
        return self.out


def _saved_config(run: Path) -> dict[str, Any]:
    import yaml

    return dict(yaml.safe_load((run / "config.yaml").read_text()))


def _run_tasks(run: Path) -> Path:
    return run / _saved_config(run)["tasks"]


def _adapted(source: TrainConfig, run: Path, tasks: Path, steps: int, quick: bool) -> TrainConfig:
    """``modrobot adapt RUN --tasks TASKS --steps N``'s config, stopping at 1 mm."""
    from modrobot.learning.results.report import load_run_numpy
    from modrobot.learning.results.transfer import run_observation, write_taskset_for_run

    _, policy, _ = load_run_numpy(run)
    settings = run_observation(source, policy.act_dim)
    folder = run.parent / f"tasks_for_{run.name}"
    folder.mkdir(parents=True, exist_ok=True)
    copy = write_taskset_for_run(tasks, settings, folder)
    data = {
        **source.to_dict(),
        "tasks": str(copy),
        "env": {"max_steps": 20} if quick else {},
        "init_from": str(run.resolve()),
        "freeze_subpolicies": True,
        "total_steps": steps,
        "max_minutes": 0.0,
        "stop_at_mm": 1.0,
        "eval_every": 1,
    }
    return TrainConfig.from_dict(data)


ROBUST_TASKS = TASKS / "mixed_train_robust.yaml"
ROBUST_CASES = ("none", "gains", "damping", "masses", "noise", "latency", "all")
"""The perturbations of the ``robust`` section: none, each component alone, all."""


def _under(run: Path, cases: tuple[str, ...], episodes: int, cache: Path) -> dict[str, Any]:
    """Mean final distance per task [mm] of ``run`` on its own tasks and on ``arm_6dof``
    under each case (``none``, or :meth:`Perturbation.parse`'s text), by
    ``case:own`` / ``case:arm_6dof``, with the load average after each case. Kept in
    ``cache`` (``robust-<run>-<episodes>.json``, made after the run's training): another
    invocation evaluates only the cases missing there."""
    path = cache / f"robust-{run.name}-{episodes}.json"
    fresh = path.exists() and path.stat().st_mtime > (run / "summary.json").stat().st_mtime
    out: dict[str, Any] = json.loads(path.read_text()) if fresh else {}
    missing = tuple(c for c in cases if f"{c}:own" not in out)
    if missing:
        log(f"{run.name}: evaluating under {', '.join(missing)} (load {load()})")
        out |= _evaluate_under(run, missing, episodes)
        cache.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(out, indent=1) + "\n")
    return {k: v for k, v in out.items() if k.split(":")[0] in cases}


def _evaluate_under(run: Path, cases: tuple[str, ...], episodes: int) -> dict[str, Any]:
    """:func:`_under`'s evaluations."""
    import dataclasses

    from modrobot.learning.envs.perturb import Perturbation
    from modrobot.learning.envs.taskset import TaskSet
    from modrobot.learning.results.evaluate import evaluate
    from modrobot.learning.results.report import load_run_numpy
    from modrobot.learning.results.transfer import masters_for, run_observation

    cfg, policy, _ = load_run_numpy(run)
    settings = run_observation(cfg, policy.act_dim)
    out: dict[str, Any] = {}
    for case in cases:
        p = None if case == "none" else Perturbation.parse(case)
        own = TaskSet.from_yaml(cfg.tasks, env=dict(cfg.env), schedule="fixed", perturbation=p)
        raw = TaskSet.from_yaml(
            ARM6, env=dict(settings.env), schedule="fixed", perturbation=p, max_dof=None
        )
        arm6 = TaskSet(
            raw.tasks, descriptor=settings.descriptor, schedule="fixed", max_dof=settings.max_dof
        )
        on_arm6 = dataclasses.replace(
            policy, masters=masters_for(policy.masters, arm6.task_names, None)
        )
        for name, tasks, acting in (("own", own, policy), ("arm_6dof", arm6, on_arm6)):
            result = evaluate(acting, tasks, episodes=episodes, seed=12345)
            out[f"{case}:{name}"] = result.per_task_mm()
        out[f"{case}:load"] = load()
    return out


def _fine_tuned(run: Path, out: Path, steps: int, quick: bool) -> TrainConfig:
    """``modrobot adapt RUN --tasks examples/tasks/mixed_train_robust.yaml --fine-tune
    --steps N``'s config: ``run``'s sub-policies, critic and normalization trained on
    under the perturbation model, fresh masters, on the run's own tasks."""
    from modrobot.learning.results.report import load_run_numpy
    from modrobot.learning.results.transfer import run_observation, write_taskset_for_run

    source = TrainConfig.from_dict(
        {**json.loads(json.dumps(_saved_config(run))), "tasks": str(_run_tasks(run))}
    )
    _, policy, _ = load_run_numpy(run)
    folder = out.parent / f"tasks_for_{out.name}"
    folder.mkdir(parents=True, exist_ok=True)
    copy = write_taskset_for_run(ROBUST_TASKS, run_observation(source, policy.act_dim), folder)
    data = {
        **source.to_dict(),
        "tasks": str(copy),
        "env": {"max_steps": 20} if quick else {},
        "init_from": str(run.resolve()),
        "freeze_subpolicies": False,
        "total_steps": steps,
        "max_minutes": 0.0,
    }
    return TrainConfig.from_dict(data)


def _steps_to(run: Path, mm: float) -> dict[str, Any]:
    """Environment steps at the first evaluation whose worst task is within ``mm``."""
    import csv

    with (run / "metrics.csv").open() as f:
        for row in csv.DictReader(f):
            if row["eval_worst_mm"] and float(row["eval_worst_mm"]) <= mm:
                return {"steps_to_mm": int(row["env_steps"])}
    return {"steps_to_mm": None}


def _spread(values: dict[str, float]) -> str:
    """``mean / worst (n <= 1 mm, n <= 5 mm of N)`` of per-task means [mm]."""
    v = list(values.values())
    if not v:
        return ""
    within = sum(x <= 1.0 for x in v), sum(x <= 5.0 for x in v)
    return f"{sum(v) / len(v):.2f} / {max(v):.2f} ({within[0]}, {within[1]} of {len(v)})"


def _table(head: list[str], rows: list[list[Any]]) -> list[str]:
    out = ["| " + " | ".join(head) + " |", "|" + " --- |" * len(head)]
    out += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return [*out, ""]


def _heading(out: dict[str, Any], title: str) -> list[str]:
    """A block's title and its machine line."""
    return [
        f"## {title}",
        "",
        f"Machine: {out['machine']}; load average at the end {out['load_at_end']}"
        + (" (a --quick smoke run: the numbers mean nothing)." if out["quick"] else "."),
    ]


def arm6_markdown(out: dict[str, Any]) -> str:
    """The ``arm6`` section's part of docs/results.md (its own block, so that an
    invocation without the section leaves it)."""
    sec = out["sections"]["arm6"]
    stop = sec.get("stop_at_mm", 1.0)
    lines = [
        *_heading(out, "arm_6dof from scratch (benchmarks/bench_generalize.py --only arm6)"),
        f"Each run stops at its first periodic evaluation with every target within {stop:g} "
        "mm (--arm6-stop-mm), or at its budget; steps to 1 mm: its first periodic evaluation "
        "with every target within 1 mm; final: best.pt over the evaluation episodes, mean "
        "over targets / worst target [mm] (targets <= 1 mm, <= 5 mm of all).",
        "",
    ]
    arm6 = {k: r for k, r in sec.items() if isinstance(r, dict)}
    rows = [
        [
            k,
            "not reached" if r.get("steps_to_mm") is None else r["steps_to_mm"],
            r["env_steps"],
            r.get("wall_s", "-"),
            _spread(r["mean_mm"]),
            r.get("load_after", "-"),
        ]
        for k, r in arm6.items()
    ]
    head = ["run", "steps to 1 mm", "env steps", "wall [s]", "final [mm]", "load after"]
    lines += _table(head, rows)
    return "\n".join(lines)


def peer_markdown(out: dict[str, Any]) -> str:
    """The ``peer`` section's part of docs/results.md (its own block)."""
    sec = out["sections"]["peer"]
    lines = [
        *_heading(out, "Against stable-baselines3 (benchmarks/bench_generalize.py --only peer)"),
        "This code's flat PPO with joint-by-joint sub-policies against stable-baselines3's "
        "PPO (64x64 MLP) on the paper's tasks with joint features, the same env steps; "
        "final distance: mean over 20 deterministic episodes per task, mean over tasks / "
        "worst task [mm].",
        "",
    ]
    rows = []
    for seed, r in sec.items():
        ours, theirs = list(r["ours_mm"].values()), list(r["sb3_mm"].values())
        rows.append(
            [
                seed, r["steps"], f"{r['ours']:,.0f}", f"{r['sb3']:,.0f}",
                f"{r['ours'] / r['sb3']:.2f}",
                f"{sum(ours) / len(ours):.4f} / {max(ours):.4f}",
                f"{sum(theirs) / len(theirs):.2f} / {max(theirs):.2f}", r["load"],
            ]
        )  # fmt: skip
    head = ["seed", "env steps", "ours [steps/s]", "sb3 [steps/s]", "ratio", "ours [mm]"]
    lines += _table([*head, "sb3 [mm]", "load after"], rows)
    return "\n".join(lines)


def robust_markdown(out: dict[str, Any]) -> str:
    """The ``robust`` section's part of docs/results.md (its own block, so that an
    invocation without the section leaves it): each perturbation component alone, then
    the runs fine-tuned under the model, nominal and perturbed."""
    sec = out["sections"]["robust"]
    lines = [
        *_heading(out, "Robust and precise at once (benchmarks/bench_generalize.py --only robust)"),
        "Cells: mean final distance over tasks / worst task [mm] (tasks <= 1 mm, tasks "
        "<= 5 mm of all); every case on the same episodes (seed 12345).",
        "",
        "Each part of the perturbation model alone (own tasks; arm_6dof below):",
        "",
    ]
    cases = [c for c in ROBUST_CASES if any(f"{c}:own" in r for r in sec.values())]
    plain = {k: r for k, r in sec.items() if not k.startswith("robust_")}
    rows = [[k, *(_spread(r[f"{c}:own"]) for c in cases), r["all:load"]] for k, r in plain.items()]
    rows += [
        [f"{k} (arm_6dof)", *(_spread(r[f"{c}:arm_6dof"]) for c in cases), r["all:load"]]
        for k, r in plain.items()
    ]
    lines += _table(["run", *cases, "load after"], rows)
    tuned = {k: r for k, r in sec.items() if k.startswith("robust_")}
    if tuned:
        lines += ["Fine-tuned under the perturbation model (nominal and perturbed):", ""]
        rows = [
            [
                k,
                r["env_steps"],
                r["wall_s"],
                *(_spread(r[f"{c}:{t}"]) for t in ("own", "arm_6dof") for c in ("none", "all")),
                r["load"],
            ]
            for k, r in tuned.items()
        ]
        head = ["run", "fine-tune steps", "wall [s]", "own nominal", "own perturbed"]
        lines += _table([*head, "arm_6dof nominal", "arm_6dof perturbed", "load after"], rows)
    return "\n".join(lines)


def _consistency_markdown(sec: dict[str, Any]) -> list[str]:
    """The masters' sequence consistency, a row per run (and rule, perturbation) and a
    column per task set: ``mean / lowest task`` [%]."""
    runs: dict[str, dict[str, str]] = {}
    for label, r in sec.items():
        run, _, where = label.partition(" ")
        tasks, _, flags = (where or "own").partition(" ")
        row = run.removeprefix("mixed_") + (f" {flags.removeprefix('unseen ')}" if flags else "")
        runs.setdefault(row, {})[tasks] = f"{100 * r['mean']:.0f} / {100 * r['min']:.0f}"
    columns = list(dict.fromkeys(c for cells in runs.values() for c in cells))
    rows = [[run, *(cells.get(c, "-") for c in columns)] for run, cells in runs.items()]
    return [
        "Masters' sequence consistency, mean over tasks / lowest task [%] (rows `... ik`, "
        "`... screened`: that unseen rule; sub-policy 0 throughout, the rule first, reads "
        "100):",
        "",
        *_table(["run", *columns], rows),
    ]


def markdown(out: dict[str, Any]) -> str:
    """This benchmark's section of docs/results.md: a table per section run."""
    lines = [
        "## Across configurations (benchmarks/bench_generalize.py)",
        "",
        f"Machine: {out['machine']}; load average at the end {out['load_at_end']}"
        + (" (a --quick smoke run: the numbers mean nothing)." if out["quick"] else "."),
        "Each run evaluated at its best.pt (its best periodic evaluation). Distances: mean "
        "final distance per task [mm] over the evaluation episodes; a cell reads mean over "
        "tasks / worst task (tasks <= 1 mm, tasks <= 5 mm of all).",
        "",
    ]
    sec = out["sections"]
    if "train" in sec:
        lines += ["Training over mixed_train (its own tasks):", ""]
        rows = [
            [k, r["env_steps"], r["wall_s"], _spread(r["mean_mm"]), r["load_after"]]
            for k, r in sec["train"].items()
        ]
        lines += _table(["run", "env steps", "wall [s]", "final [mm]", "load after"], rows)
    if "zeroshot" in sec:
        lines += ["Zero-shot on robots never trained on (mean per robot or target):", ""]
        names = ("heldout_arms", "heldout_scara", "arm_6dof")
        rows = [
            [k, *(_spread(r[n]) for n in names), _spread(r.get("own", {})) or "-", r["load"]]
            for k, r in sec["zeroshot"].items()
        ]
        lines += _table(["run", *names, "own (other rules)", "load"], rows)
    if "adapt" in sec:
        lines += [
            "Fast adaptation to the held-out robots (environment steps until the worst task "
            "<= 1 mm; 0: within 1 mm zero-shot, not adapted) against flat PPO from scratch "
            "with the same observation:",
            "",
        ]
        rows = []
        for k, r in sec["adapt"].items():
            if k == "load":
                continue
            name, run = k.split(":")
            zero = r.get("zero_shot_worst_mm")
            rows.append(
                [
                    name,
                    run.replace(" unseen ", ", unseen "),
                    "-" if zero is None else f"{zero:.2f}",
                    "not reached" if r["steps_to_mm"] is None else r["steps_to_mm"],
                    f"{r['best_worst_mm']:.2f}",
                    r.get("load_after", "-"),
                ]
            )
        head = ["set", "run", "zero-shot worst [mm]", "steps to 1 mm", "best worst [mm]"]
        lines += _table([*head, "load after"], rows)
    if "consistency" in sec:
        lines += _consistency_markdown(sec["consistency"])
    return "\n".join(lines)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--only", nargs="+", choices=SECTIONS, help="these sections only")
    p.add_argument("--quick", action="store_true", help="a small smoke run")
    p.add_argument("--seeds", nargs="+", type=int, default=[0])
    p.add_argument(
        "--variant", nargs="+", choices=tuple(VARIANTS), default=["base", "shared_frames"]
    )
    p.add_argument("--minutes", type=float, default=20.0, help="training of each first variant")
    p.add_argument(
        "--steps",
        type=int,
        default=0,
        help="train every variant for these env steps instead (seeds compare on a busy machine)",
    )
    p.add_argument("--episodes", type=int, default=10, help="evaluation episodes per task")
    p.add_argument(
        "--unseen",
        nargs="+",
        default=["first"],
        choices=UNSEEN_RULES,
        help="zeroshot: the rules of the tasks without a master (first: sub-policy 0)",
    )
    p.add_argument(
        "--adapt-unseen",
        default="first",
        choices=UNSEEN_RULES,
        help="adapt: the rule of the per-task runs' zero-shot (a run within 1 mm by it is "
        "not adapted)",
    )
    p.add_argument(
        "--adapt-steps", type=int, default=20_000, help="adapt: each adaptation's budget"
    )
    p.add_argument(
        "--ppo-steps",
        type=int,
        default=100_000,
        help="adapt: flat PPO from scratch's budget (it stops at 1 mm)",
    )
    p.add_argument(
        "--adapt-sets",
        nargs="+",
        choices=tuple(HELDOUT),
        default=["heldout_arms"],
        help="adapt: the held-out sets adapted to",
    )
    p.add_argument("--arm6-steps", type=int, default=300_000)
    p.add_argument(
        "--arm6-stop-mm",
        type=float,
        default=0.1,
        help="arm6: stop a run at its first evaluation with every target within this [mm] "
        "(0: never; below 1 mm: a margin, the final distance is on other episodes)",
    )
    p.add_argument(
        "--robust-steps",
        type=int,
        default=40_000,
        help="robust: fine-tune each train run under the perturbation model (0: none)",
    )
    p.add_argument(
        "--peer-steps",
        type=int,
        default=160_000,
        help="peer: env steps of each PPO (this code's and stable-baselines3's)",
    )
    p.add_argument("--markdown", type=Path, help="write this benchmark's section there")
    p.add_argument("--json", type=Path, help="write the numbers there")
    args = p.parse_args()
    out = Bench(args).run()
    text = json.dumps(out, indent=1)
    print(text)
    if args.json:
        args.json.write_text(text + "\n")
    if args.markdown:
        if set(out["sections"]) - {"robust", "arm6", "peer"}:
            write_section(args.markdown, "bench_generalize", markdown(out))
        if "arm6" in out["sections"]:
            write_section(args.markdown, "bench_generalize_arm6", arm6_markdown(out))
        if "robust" in out["sections"]:
            write_section(args.markdown, "bench_generalize_robust", robust_markdown(out))
        if "peer" in out["sections"]:
            write_section(args.markdown, "bench_generalize_peer", peer_markdown(out))


if __name__ == "__main__":
    main()
