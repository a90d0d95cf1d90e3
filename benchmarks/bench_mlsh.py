"""The paper's experiment, reproduced: MLSH and flat PPO on the four SCARA tasks, over
several seeds, then fast adaptation to unseen tasks; writes ``docs/results.md``.

1. For each seed: MLSH with the paper's settings (``examples/mlsh_scara.yaml``) for at
   most ``--minutes`` of wall-clock training; then flat PPO from the same code with the
   same number of environment steps.
2. ``modrobot evaluate`` of every run: 20 episodes per task from random joint states,
   nominal and perturbed.
3. Fast adaptation, from the first seed's MLSH run: sub-policies frozen, fresh masters
   on (a) unseen logo targets, (b) the 5 DoF SCARA, (c) held-out generated robots;
   environment steps until every task's mean final distance is <= 5 mm, against flat
   PPO from scratch on the same tasks.
4. MLSH with joint-by-joint sub-policies (``examples/mlsh_scara_joint.yaml``, every
   seed); fast adaptation from the first seed's run (from a run over the robot family,
   ``examples/mlsh_scara_family.yaml``, for the held-out robots) against flat PPO from
   scratch with the same observation; the resolved-rate controller on that observation
   for reference.

Runs go to ``runs/bench/`` and are reused when already complete, so an interrupted
benchmark continues where it stopped.

Run: ``python benchmarks/bench_mlsh.py [--seeds 0 1 2] [--minutes 10]``
"""

from __future__ import annotations

import argparse
import csv
import json
import shutil
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _report import machine

from modrobot.learning import TaskSet
from modrobot.learning.mlsh.train_config import TrainConfig
from modrobot.learning.mlsh.trainer import Trainer
from modrobot.learning.results.evaluate import LAST_POINTS
from modrobot.learning.results.plots import plot_seed_curves
from modrobot.learning.results.report import evaluate_run

ROOT = Path(__file__).resolve().parent.parent
CONFIG = ROOT / "examples" / "mlsh_scara.yaml"
JOINT_CONFIG = ROOT / "examples" / "mlsh_scara_joint.yaml"
ROBUST_TASKS = ROOT / "examples" / "tasks" / "scara_paper_robust.yaml"
FAMILY_CONFIG = ROOT / "examples" / "mlsh_scara_family.yaml"
FAMILY_EVAL_EPISODES = 10
"""Episodes per task of the periodic evaluations adapting to the held-out robots, whose
targets are random (4 for the fixed targets of the other adaptations)."""
FAMILY_ADAPT = "held-out generated robots"
"""The adaptation whose joint-by-joint source run trains over the family (its other
robots), as the task asks: robots generated from a family, held out of training."""
ADAPT = {
    "new targets (H-right, O-left, S)": ROOT / "examples" / "adapt" / "logo_targets.yaml",
    "new configuration (5 DoF SCARA)": ROOT / "examples" / "adapt" / "scara_5dof_tasks.yaml",
    "held-out generated robots": ROOT / "examples" / "adapt" / "family_heldout.yaml",
}
THRESHOLD_MM = 5.0


def log(text: str) -> None:
    print(time.strftime("%H:%M:%S"), text, flush=True)


PAPER_SIM_MM = (33.69, 60.07)  # the paper's final errors in simulation, min and max


def train(cfg: TrainConfig, run: Path, stop_at_mm: float | None = None) -> dict[str, Any]:
    """Train into ``run`` unless a finished run is there already."""
    summary = run / "summary.json"
    if summary.exists():
        log(f"{run.name}: done before, reused")
        return dict(json.loads(summary.read_text()))
    if run.exists():
        shutil.rmtree(run)

    def stop(row: dict[str, Any]) -> bool:
        value = row.get("eval_worst_mm")
        return stop_at_mm is not None and value not in ("", None) and float(value) <= stop_at_mm

    log(f"{run.name}: training ({cfg.algorithm}, seed {cfg.seed})")
    result = Trainer(cfg, run, progress=False, on_iteration=stop).train()
    log(
        f"{run.name}: {result['env_steps']:,} steps in {result['wall_s']:.0f} s, best worst-task "
        f"{result['best_worst_task_mm']:.3f} mm"
    )
    return result


def metrics(run: Path) -> list[dict[str, Any]]:
    with (run / "metrics.csv").open(newline="") as f:
        return list(csv.DictReader(f))


def steps_to(rows: list[dict[str, Any]], threshold: float) -> int | None:
    """Environment steps at the first evaluation with every task within ``threshold``."""
    for r in rows:
        if r["eval_worst_mm"] not in ("", None) and float(r["eval_worst_mm"]) <= threshold:
            return int(r["env_steps"])
    return None


def evaluated(run: Path, episodes: int) -> dict[str, Any]:
    path = run / "results.json"
    if path.exists() and path.stat().st_mtime > (run / "summary.json").stat().st_mtime:
        data = json.loads(path.read_text())
        if data["tasks"][0]["episodes"] == episodes and "perturbed" in data["tasks"][0]:
            return dict(data)
    log(f"{run.name}: evaluating ({episodes} episodes per task, nominal and perturbed)")
    return dict(evaluate_run(run, episodes=episodes, perturbed=True)["json"])


def aggregate(results: list[dict[str, Any]]) -> dict[str, dict[str, float]]:
    """Per task: mean and std over seeds of the per-seed mean distance; worst episode;
    success rates over every episode; the same under perturbation."""
    out: dict[str, dict[str, float]] = {}
    for task in [t["task"] for t in results[0]["tasks"]]:
        rows = [next(t for t in r["tasks"] if t["task"] == task) for r in results]
        means = np.array([t["distance_mm_mean"] for t in rows])
        pert = np.array([t["perturbed"]["distance_mm_mean"] for t in rows])
        out[task] = {
            "mean": float(means.mean()),
            "std": float(means.std()),
            "worst": float(max(t["distance_mm_max"] for t in rows)),
            "s5": float(np.mean([t["success_5mm"] for t in rows])),
            "s1": float(np.mean([t["success_1mm"] for t in rows])),
            "pert_mean": float(pert.mean()),
            "pert_std": float(pert.std()),
            "consistency": float(np.mean([t["sequence_consistency"] for t in rows])),
            "dof": rows[0]["dof"],
            "sim": rows[0]["reference"].get("paper_sim_mm", float("nan")),
            "real": rows[0]["reference"].get("paper_real_mm", float("nan")),
        }
    return out


SENSITIVITY = {
    "servo gains and damping x0.8-1.2": {
        "mass_scale": (1.0, 1.0),
        "obs_noise": 0.0,
        "action_latency": 0,
    },
    "link masses x0.8-1.2": {
        "kp_scale": (1.0, 1.0),
        "damping_scale": (1.0, 1.0),
        "obs_noise": 0.0,
        "action_latency": 0,
    },
    "observation noise 0.2 mm / 0.2 mrad": {
        "kp_scale": (1.0, 1.0),
        "damping_scale": (1.0, 1.0),
        "mass_scale": (1.0, 1.0),
        "action_latency": 0,
    },
    "one control step of latency": {
        "kp_scale": (1.0, 1.0),
        "damping_scale": (1.0, 1.0),
        "mass_scale": (1.0, 1.0),
        "obs_noise": 0.0,
    },
}


def sensitivity(run: Path, episodes: int = 5) -> dict[str, dict[str, float]]:
    """Mean final distance per task [mm] under each perturbation factor alone."""
    from modrobot.learning.envs.perturb import Perturbation
    from modrobot.learning.envs.taskset import TaskSet
    from modrobot.learning.results.evaluate import evaluate
    from modrobot.learning.results.report import load_run

    cfg, policy, _ = load_run(run)
    out = {}
    for label, kwargs in SENSITIVITY.items():
        ts = TaskSet.from_yaml(
            cfg.tasks, env=dict(cfg.env), schedule="fixed", perturbation=Perturbation(**kwargs)
        )
        out[label] = evaluate(policy, ts, episodes=episodes, seed=777).per_task_mm()
    return out


def resolved_rate(tasks: Path, episodes: int = 10) -> dict[str, float]:
    """Mean final distance [mm] per task of the resolved-rate controller on the joint
    features, no learning: every servo set to its joint's position plus ``ik_step`` (within
    the step limit). Final distance as ``modrobot evaluate``'s (its own episode seeds)."""
    taskset = TaskSet.from_yaml(tasks, env={"joint_features": True}, schedule="fixed")
    lay = taskset.layout
    out = {}
    for index, name in enumerate(taskset.task_names):
        finals = []
        for e in range(episodes):
            obs, _ = taskset.reset(seed=1000 * index + e, options={"task": index})
            task = taskset.task
            cfg = task.config
            limit = np.zeros(taskset.max_dof)
            limit[: task.dof] = [
                cfg.max_delta_linear if j.type == "prismatic" else cfg.max_delta
                for j in task.assembly.joints
            ]
            limit[task.dof :] = 1.0
            points = []
            for _ in range(cfg.max_steps):
                wanted = obs[lay["ik_step"].slice] - obs[lay["servo_error"].slice]
                obs, _, _, _, info = taskset.step(np.clip(wanted / limit, -1.0, 1.0))
                points.append(info["ee_position"])
            tail = np.mean(points[-LAST_POINTS:], axis=0)
            finals.append(1000 * float(np.linalg.norm(tail - info["target"])))
        out[name] = float(np.mean(finals))
    return out


def adapt_config(
    tasks: Path,
    seed: int,
    init_from: Path | None,
    budget: int,
    freeze: bool = True,
    config: Path = CONFIG,
    eval_episodes: int = 4,
) -> TrainConfig:
    """An adaptation run of ``config``'s settings on ``tasks``: MLSH from ``init_from``'s
    sub-policies, or (``init_from=None``) flat PPO from scratch with a plain MLP."""
    base = TrainConfig.from_yaml(config).to_dict()
    base.update(
        tasks=str(tasks),
        seed=seed,
        total_steps=budget,
        max_minutes=0.0,
        eval_every=2,
        eval_episodes=eval_episodes,
        checkpoint_every=20,
    )
    if init_from is not None:  # MLSH adaptation: fresh masters, sub-policies (not) frozen
        base.update(
            init_from=str(init_from), freeze_subpolicies=freeze, warmup=0, joint_updates=100_000
        )
    else:  # flat PPO from scratch
        base.update(algorithm="ppo", sharing="residual")
    return TrainConfig.from_dict(base)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--minutes", type=float, default=10.0, help="training budget per run")
    parser.add_argument("--episodes", type=int, default=20, help="evaluation episodes per task")
    parser.add_argument("--out", type=Path, default=ROOT / "runs" / "bench")
    parser.add_argument(
        "--adapt-budget",
        type=int,
        default=400_000,
        help="env steps allowed to reach 5 mm in each adaptation run",
    )
    parser.add_argument("--skip-adapt", action="store_true")
    parser.add_argument(
        "--skip-robust", action="store_true", help="skip the run trained under perturbations"
    )
    parser.add_argument(
        "--skip-joint", action="store_true", help="skip the joint-by-joint sub-policies"
    )
    parser.add_argument(
        "--family-minutes",
        type=float,
        default=20.0,
        help="training budget of the joint-by-joint run over the robot family",
    )
    parser.add_argument("--markdown", type=Path, default=ROOT / "docs" / "results.md")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    base = TrainConfig.from_yaml(CONFIG)

    runs: dict[str, list[Path]] = {"mlsh": [], "ppo": []}
    info: dict[str, list[dict[str, Any]]] = {"mlsh": [], "ppo": []}
    for seed in args.seeds:
        cfg = TrainConfig.from_dict({**base.to_dict(), "seed": seed, "max_minutes": args.minutes})
        mlsh_run = args.out / f"mlsh_s{seed}"
        mlsh = train(cfg, mlsh_run)
        ppo_cfg = TrainConfig.from_dict(
            {**cfg.to_dict(), "algorithm": "ppo", "total_steps": int(mlsh["env_steps"])}
        )
        ppo_run = args.out / f"ppo_s{seed}"
        ppo = train(ppo_cfg, ppo_run)
        runs["mlsh"].append(mlsh_run)
        runs["ppo"].append(ppo_run)
        info["mlsh"].append(mlsh)
        info["ppo"].append(ppo)
    results = {alg: [evaluated(r, args.episodes) for r in rs] for alg, rs in runs.items()}
    table = {alg: aggregate(res) for alg, res in results.items()}

    img = args.markdown.parent / "img"
    img.mkdir(exist_ok=True)
    plot_seed_curves(
        {"MLSH": [metrics(r) for r in runs["mlsh"]], "flat PPO": [metrics(r) for r in runs["ppo"]]},
        img / "learning_curves.png",
        title="MLSH and flat PPO on the paper's four SCARA tasks",
        reference=PAPER_SIM_MM,
        reference_label="paper, simulation",
    )
    first = runs["mlsh"][0]
    for name in ("trajectories.png", "subpolicies.png"):
        if (first / name).exists():
            shutil.copyfile(first / name, img / name)

    adaptation = []
    if not args.skip_adapt:
        for label, tasks in ADAPT.items():
            key = tasks.stem
            mlsh_rows = metrics_of(
                train(
                    adapt_config(tasks, 0, first, args.adapt_budget),
                    args.out / f"adapt_{key}",
                    THRESHOLD_MM,
                ),
                args.out / f"adapt_{key}",
            )
            ppo_rows = metrics_of(
                train(
                    adapt_config(tasks, 0, None, args.adapt_budget),
                    args.out / f"scratch_{key}",
                    THRESHOLD_MM,
                ),
                args.out / f"scratch_{key}",
            )
            tuned_rows = metrics_of(
                train(
                    adapt_config(tasks, 0, first, args.adapt_budget, freeze=False),
                    args.out / f"finetune_{key}",
                    THRESHOLD_MM,
                ),
                args.out / f"finetune_{key}",
            )
            adaptation.append(
                {
                    "label": label,
                    "tasks": str(tasks.relative_to(ROOT)),
                    "tuned_steps": steps_to(tuned_rows, THRESHOLD_MM),
                    "tuned_best": best_worst(tuned_rows),
                    "mlsh_steps": steps_to(mlsh_rows, THRESHOLD_MM),
                    "ppo_steps": steps_to(ppo_rows, THRESHOLD_MM),
                    "mlsh_best": best_worst(mlsh_rows),
                    "ppo_best": best_worst(ppo_rows),
                    "budget": args.adapt_budget,
                }
            )
    robust = None
    if not args.skip_robust:
        cfg = TrainConfig.from_dict(
            {
                **base.to_dict(),
                "seed": args.seeds[0],
                "max_minutes": args.minutes,
                "tasks": str(ROBUST_TASKS),
            }
        )
        robust_run = args.out / f"robust_s{args.seeds[0]}"
        robust = {
            "summary": train(cfg, robust_run),
            "results": evaluated(robust_run, args.episodes),
        }
    joint = None if args.skip_joint else joint_experiment(args, adaptation)
    log("sensitivity of the first seed's MLSH policy to each perturbation factor")
    sens = sensitivity(first)
    write_markdown(args, table, info, adaptation, sens, robust, results["mlsh"][0], joint)
    (args.out / "bench.json").write_text(
        json.dumps(
            {
                "table": table,
                "runs": info,
                "adaptation": adaptation,
                "sensitivity": sens,
                "joint": joint and {k: joint[k] for k in JOINT_JSON},
            },
            indent=2,
        )
        + "\n"
    )
    log(f"wrote {args.markdown}")
    return 0


JOINT_JSON = (
    "summary",
    "per_seed",
    "adaptation",
    "family_summary",
    "resolved_rate",
    "sensitivity",
)
"""What ``bench.json`` keeps of the joint-by-joint experiment."""


def joint_experiment(args: argparse.Namespace, adaptation: list[dict[str, Any]]) -> dict[str, Any]:
    """MLSH with joint-by-joint sub-policies (``examples/mlsh_scara_joint.yaml``, first
    seed, same budget), then fast adaptation from it against flat PPO from scratch with
    the same observation (joint features included)."""
    seed = args.seeds[0]
    per_seed = []
    base = TrainConfig.from_yaml(JOINT_CONFIG).to_dict()
    for s in args.seeds:
        cfg = TrainConfig.from_dict({**base, "seed": s, "max_minutes": args.minutes})
        seed_run = args.out / f"jointmlsh_s{s}"
        summary, results = train(cfg, seed_run), evaluated(seed_run, args.episodes)
        per_seed.append(
            {
                "seed": s,
                "summary": summary,
                "results": results,
                "worst_mm": max(t["distance_mm_mean"] for t in results["tasks"]),
                "worst_episode_mm": max(t["distance_mm_max"] for t in results["tasks"]),
                "steps_to": {level: steps_to(metrics(seed_run), level) for level in (1.0, 0.1)},
            }
        )
    run = args.out / f"jointmlsh_s{seed}"
    out: dict[str, Any] = {"summary": per_seed[0]["summary"], "results": per_seed[0]["results"]}
    out["sensitivity"] = sensitivity(run)
    robust_cfg = TrainConfig.from_dict(
        {**base, "seed": seed, "max_minutes": args.minutes, "tasks": str(ROBUST_TASKS)}
    )
    robust_run = args.out / f"jrobust_s{seed}"
    out["robust"] = {
        "summary": train(robust_cfg, robust_run),
        "results": evaluated(robust_run, args.episodes),
    }
    out["seeds"] = list(args.seeds)
    out["episodes"] = args.episodes
    out["per_seed"] = [{k: v for k, v in p.items() if k != "results"} for p in per_seed]
    out["steps_to"] = {
        level: {
            "joint": [p["steps_to"][level] for p in per_seed],
            "standard": [steps_to(metrics(args.out / f"mlsh_s{s}"), level) for s in args.seeds],
        }
        for level in (1.0, 0.1)
    }
    fcfg = TrainConfig.from_dict(
        {
            **TrainConfig.from_yaml(FAMILY_CONFIG).to_dict(),
            "seed": seed,
            "max_minutes": args.family_minutes,
        }
    )
    family_run = args.out / f"familymlsh_s{seed}"
    out["family_summary"] = train(fcfg, family_run)
    rows = []
    for label, tasks in ADAPT.items():
        key = tasks.stem
        frozen = args.out / f"jadapt_{key}"
        scratch = args.out / f"jscratch_{key}"
        budget = args.adapt_budget
        family = label == FAMILY_ADAPT
        source, config = (family_run, FAMILY_CONFIG) if family else (run, JOINT_CONFIG)
        episodes = FAMILY_EVAL_EPISODES if family else 4
        train(
            adapt_config(tasks, 0, source, budget, config=config, eval_episodes=episodes),
            frozen,
            THRESHOLD_MM,
        )
        train(
            adapt_config(tasks, 0, None, budget, config=JOINT_CONFIG, eval_episodes=episodes),
            scratch,
            THRESHOLD_MM,
        )
        before = next((a for a in adaptation if a["label"] == label), None)
        final = evaluated(frozen, args.episodes)["tasks"]
        rows.append(
            {
                "label": label,
                "tasks": str(tasks.relative_to(ROOT)),
                "source": str(config.relative_to(ROOT)),
                "frozen_steps": steps_to(metrics(frozen), THRESHOLD_MM),
                "frozen_best": best_worst(metrics(frozen)),
                "ppo_steps": steps_to(metrics(scratch), THRESHOLD_MM),
                "ppo_best": best_worst(metrics(scratch)),
                "plain_ppo_steps": before["ppo_steps"] if before else None,
                "plain_ppo_best": before["ppo_best"] if before else float("nan"),
                "budget": budget,
                "eval_episodes": episodes,
                "frozen_final": [
                    {k: t[k] for k in ("task", "dof", "distance_mm_mean", "success_5mm")}
                    for t in final
                ],
            }
        )
    out["adaptation"] = rows
    log("resolved-rate controller on the joint features (reference)")
    out["resolved_rate"] = {
        "paper": resolved_rate(ROOT / "examples" / "tasks" / "scara_paper.yaml", args.episodes),
        **{label: resolved_rate(tasks, args.episodes) for label, tasks in ADAPT.items()},
    }
    return out


def metrics_of(_summary: dict[str, Any], run: Path) -> list[dict[str, Any]]:
    return metrics(run)


def best_worst(rows: list[dict[str, Any]]) -> float:
    values = [float(r["eval_worst_mm"]) for r in rows if r["eval_worst_mm"] not in ("", None)]
    return min(values) if values else float("nan")


def _steps_text(steps: int | None, best: float, budget: int) -> str:
    return f"{steps:,}" if steps is not None else f"not within {budget:,} (best {best:.1f} mm)"


def write_markdown(
    args: argparse.Namespace,
    table: dict[str, Any],
    info: dict[str, list[dict[str, Any]]],
    adaptation: list[dict[str, Any]],
    sens: dict[str, dict[str, float]] | None = None,
    robust: dict[str, Any] | None = None,
    standard: dict[str, Any] | None = None,
    joint: dict[str, Any] | None = None,
) -> None:
    seeds = " ".join(str(s) for s in args.seeds)
    lines = [
        "# Results: the paper's experiment, reproduced and surpassed",
        "",
        f"Measured on {machine()}, {time.strftime('%Y-%m-%d')}, with",
        "",
        "```console",
        f"$ python benchmarks/bench_mlsh.py --seeds {seeds} --minutes {args.minutes:g} "
        f"--family-minutes {args.family_minutes:g}",
        "```",
        "",
        "which trains, for each seed, MLSH with the paper's settings "
        "(`examples/mlsh_scara.yaml`: K = 4 sub-policies, macro duration N = 5, warm-up "
        f"W = 20, joint updates U = 200; at most {args.minutes:g} minutes of wall-clock "
        "training) and then the flat PPO baseline from the same code with the same number "
        "of environment steps, and evaluates every run with `modrobot evaluate RUN "
        f"--episodes {args.episodes} --perturbed`. One run of MLSH is the same as "
        f"`modrobot train examples/mlsh_scara.yaml --seed S`.",
        "",
        "Final distance: the distance from the target of the mean of the last 10 "
        "end-effector positions of an episode (the paper's measure), in mm. Episodes start "
        f"from random joint states (uniform within 0.5 rad of the home pose); {args.episodes}"
        " episodes per task and seed. Mean ± std across seeds of each seed's mean; worst: "
        "the worst single episode of all seeds.",
        "",
        "| configuration | target | MLSH [mm] | MLSH worst | MLSH <= 1 mm | flat PPO [mm] | "
        "PPO worst | paper, simulation | paper, real robot |",
        "| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for task, m in table["mlsh"].items():
        p = table["ppo"][task]
        lines.append(
            f"| {m['dof']} DoF SCARA | {task.split('_')[1]} | {m['mean']:.3f} ± {m['std']:.3f} "
            f"| {m['worst']:.3f} | {100 * m['s1']:.0f} % | {p['mean']:.3f} ± {p['std']:.3f} | "
            f"{p['worst']:.3f} | {m['sim']:.2f} | {m['real']:.2f} |"
        )
    lines += [
        "",
        "Under the reality-gap perturbation (actuator gains and damping x0.8-1.2, link masses "
        "x0.8-1.2, 0.2 mm / 0.2 mrad observation noise, one control step of latency):",
        "",
        "| configuration | target | MLSH perturbed [mm] | flat PPO perturbed [mm] |",
        "| --- | --- | ---: | ---: |",
    ]
    for task, m in table["mlsh"].items():
        p = table["ppo"][task]
        lines.append(
            f"| {m['dof']} DoF SCARA | {task.split('_')[1]} | "
            f"{m['pert_mean']:.3f} ± {m['pert_std']:.3f} | "
            f"{p['pert_mean']:.3f} ± {p['pert_std']:.3f} |"
        )
    if sens:
        tasks = list(next(iter(sens.values())))
        lines += [
            "",
            "Each factor alone (first seed's MLSH policy, 5 episodes per task), mean final "
            "distance [mm]:",
            "",
            "| perturbation | " + " | ".join(tasks) + " |",
            "| --- | " + " | ".join("---:" for _ in tasks) + " |",
        ]
        for label, per_task in sens.items():
            cells = " | ".join(f"{per_task[t]:.3f}" for t in tasks)
            lines.append(f"| {label} | {cells} |")
    if robust is not None and standard is not None:
        lines += [
            "",
            "Trained under the perturbations (domain randomization, "
            "`examples/tasks/scara_paper_robust.yaml`, first seed, same budget), against the "
            "first seed's standard MLSH run; mean final distance [mm]:",
            "",
            "| configuration | target | standard, nominal | standard, perturbed | "
            "robust, nominal | robust, perturbed |",
            "| --- | --- | ---: | ---: | ---: | ---: |",
        ]
        for s_row, r_row in zip(standard["tasks"], robust["results"]["tasks"], strict=True):
            lines.append(
                f"| {s_row['dof']} DoF SCARA | {s_row['task'].split('_')[1]} | "
                f"{s_row['distance_mm_mean']:.3f} | {s_row['perturbed']['distance_mm_mean']:.3f} | "
                f"{r_row['distance_mm_mean']:.3f} | {r_row['perturbed']['distance_mm_mean']:.3f} |"
            )
        r_pert = max(r["perturbed"]["distance_mm_mean"] for r in robust["results"]["tasks"])
        r_nom = max(r["distance_mm_mean"] for r in robust["results"]["tasks"])
        s_pert = min(r["perturbed"]["distance_mm_mean"] for r in standard["tasks"])
        lines += [
            "",
            f"Training under the perturbations closes the gap: on perturbed robots the robust "
            f"policy ends within {r_pert:.2f} mm of every target, where the standard policy "
            f"misses by {s_pert:.0f} mm or more. It pays on the nominal robot (up to "
            f"{r_nom:.2f} mm): it has learned to act through a step of latency and noise "
            "that the nominal robot does not have.",
        ]
    lines += [
        "",
        "| run | env steps | wall-clock training | best evaluated worst task |",
        "| --- | ---: | ---: | ---: |",
    ]
    for alg in ("mlsh", "ppo"):
        for seed, s in zip(args.seeds, info[alg], strict=True):
            lines.append(
                f"| {alg} seed {seed} | {s['env_steps']:,} | {s['wall_s'] / 60:.1f} min "
                f"| {s['best_worst_task_mm']:.3f} mm |"
            )
    consistency = np.mean([m["consistency"] for m in table["mlsh"].values()])
    lines += [
        "",
        "![learning curves](img/learning_curves.png)",
        "",
        "End-effector paths of the first seed's MLSH policy over the logo (top view):",
        "",
        "![trajectories](img/trajectories.png)",
        "",
        "The sub-policy the master runs, over each evaluation episode (first seed):",
        "",
        "![sub-policies](img/subpolicies.png)",
        "",
        f"The paper's claim that a given configuration and target get the same sequence of "
        f"sub-policies: across episodes from different initial states, the masters make the "
        f"most common choice at a macro step {100 * consistency:.0f} % of the time on "
        "average (`sequence_consistency` in `results.json`).",
    ]
    if adaptation:
        lines += [
            "",
            "## Fast adaptation",
            "",
            "From the first seed's MLSH run, with its sub-policies frozen, fresh masters learn "
            "unseen tasks (`freeze_subpolicies: true`, `init_from`); flat PPO learns the same "
            "tasks from scratch; a third variant starts from the trained sub-policies with "
            "fresh masters and keeps training them (`freeze_subpolicies: false`). "
            "Environment steps until every task's mean final distance "
            f"(4 evaluation episodes) is within {THRESHOLD_MM:g} mm (evaluated every 2 "
            "iterations, 3,200 steps):",
            "",
            "| unseen tasks | task set | MLSH, frozen sub-policies | flat PPO from scratch | "
            "fewer steps (frozen) | MLSH, sub-policies fine-tuned |",
            "| --- | --- | ---: | ---: | ---: | ---: |",
        ]
        for a in adaptation:
            ratio = (
                f"{a['ppo_steps'] / a['mlsh_steps']:.1f}x"
                if a["mlsh_steps"] and a["ppo_steps"]
                else "-"
            )
            mlsh = _steps_text(a["mlsh_steps"], a["mlsh_best"], a["budget"])
            ppo = _steps_text(a["ppo_steps"], a["ppo_best"], a["budget"])
            tuned = _steps_text(a["tuned_steps"], a["tuned_best"], a["budget"])
            lines.append(f"| {a['label']} | `{a['tasks']}` | {mlsh} | {ppo} | {ratio} | {tuned} |")
        lines += [
            "",
            "Frozen sub-policies carry over to new targets on the configurations they were "
            "trained on. They do not carry over to robots with more joints: trained on 3 and "
            "4 DoF arms, they never drove joint slots 5 and 6, so their input weights and "
            "observation statistics for those slots are untrained and a master that can only "
            "choose among them cannot make up for it. Fine-tuning the sub-policies fixes the "
            "5 DoF SCARA (faster than PPO from scratch); the held-out family robots (4 to 6 "
            "joint modules with other zero positions, and random targets) are "
            "not learned to 5 mm by any of the three within the budget. Sub-policies that "
            "act joint by joint (next section) carry over to more joints.",
        ]
    if joint is not None and standard is not None:
        lines += joint_markdown(joint, standard)
    lines += [
        "",
        "## How this differs from the paper's setup",
        "",
        "- Actions are bounded increments of the joint targets (0.05 rad per 0.04 s), not "
        "absolute targets, and the reward is `-d - 0.1 log(d + 1e-4)`, "
        "not `-rmse` plus a bonus (see `docs/learning.md`).",
        "- The sub-policies share their hidden layers and a base output layer, each adding "
        "a residual output layer and its own standard deviation (`sharing: residual`); the "
        "original MLSH gives each its own network (`sharing: none`).",
        "- The simulator is MuJoCo (0.002 s steps, position servos kp 50 and kv 14), not "
        "Gazebo; masses are the original's placeholder values on primitive shapes.",
    ]
    args.markdown.write_text("\n".join(lines) + "\n", encoding="utf-8")


def _small(mm: float) -> str:
    return f"{mm:.4f}" if mm >= 1e-4 else "< 0.0001"


def joint_markdown(joint: dict[str, Any], standard: dict[str, Any]) -> list[str]:
    s = joint["summary"]
    lines = [
        "",
        "## Joint-by-joint sub-policies",
        "",
        "Sub-policies that act joint by joint (`sharing: joint`, "
        "`examples/mlsh_scara_joint.yaml`): one network computes each joint's action from "
        "that joint's own features (velocity, servo error, its column of the end "
        "effector's Jacobian, that column dotted with the end-effector error, and its "
        "share of the damped least-squares step onto the target, `ik_step`; "
        "`env.joint_features`) and the end effector's error and velocity, with the "
        "joints' features averaged as context. The same weights serve every joint slot; "
        "the action is odd in the errors and velocities, so it is zero at rest on any "
        "target of any arm. The last column is the resolved-rate controller on the same "
        "observation, for reference: no learning, every servo set to its joint's position "
        "plus `ik_step` (within the step limit). "
        f"First seed, same budget ({s['env_steps']:,} env steps in "
        f"{s['wall_s'] / 60:.1f} min); mean final distance [mm] against the first seed's "
        "standard MLSH run:",
        "",
        "| configuration | target | standard MLSH | joint-by-joint MLSH | joint-by-joint worst "
        "| joint-by-joint <= 1 mm | standard, perturbed | joint-by-joint, perturbed "
        "| resolved-rate controller |",
        "| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    rates = joint["resolved_rate"]
    for s_row, j_row in zip(standard["tasks"], joint["results"]["tasks"], strict=True):
        lines.append(
            f"| {s_row['dof']} DoF SCARA | {s_row['task'].split('_')[1]} | "
            f"{s_row['distance_mm_mean']:.4f} | {j_row['distance_mm_mean']:.4f} | "
            f"{j_row['distance_mm_max']:.4f} | {100 * j_row['success_1mm']:.0f} % | "
            f"{s_row['perturbed']['distance_mm_mean']:.2f} | "
            f"{j_row['perturbed']['distance_mm_mean']:.2f} | "
            f"{_small(rates['paper'][s_row['task']])} |"
        )
    j_pert = [r["perturbed"]["distance_mm_mean"] for r in joint["results"]["tasks"]]
    s_pert = [r["perturbed"]["distance_mm_mean"] for r in standard["tasks"]]
    robust = joint["robust"]["results"]["tasks"]
    r_pert = [r["perturbed"]["distance_mm_mean"] for r in robust]
    lines += [
        "",
        "Under the reality-gap perturbation the joint-by-joint policy ends "
        f"{min(j_pert):.1f}-{max(j_pert):.1f} mm from the targets, against "
        f"{min(s_pert):.1f}-{max(s_pert):.1f} mm for the standard policy; trained without "
        "perturbations, it acts with a gain fit for exact observations (one factor at a "
        "time, as above, worst task: "
        + ", ".join(
            f"{label} {max(per_task.values()):.2f} mm"
            for label, per_task in joint["sensitivity"].items()
        )
        + "). Trained under "
        "them (`examples/tasks/scara_paper_robust.yaml`, first seed, same budget: "
        f"{joint['robust']['summary']['env_steps']:,} env steps) it ends "
        f"{min(r_pert):.2f}-{max(r_pert):.2f} mm from them; mean final distance [mm]:",
        "",
        "| configuration | target | joint-by-joint, perturbed | robust joint-by-joint, "
        "nominal | robust joint-by-joint, perturbed | robust, perturbed worst episode |",
        "| --- | --- | ---: | ---: | ---: | ---: |",
    ]
    for j_row, r_row in zip(joint["results"]["tasks"], robust, strict=True):
        lines.append(
            f"| {j_row['dof']} DoF SCARA | {j_row['task'].split('_')[1]} | "
            f"{j_row['perturbed']['distance_mm_mean']:.2f} | "
            f"{r_row['distance_mm_mean']:.3f} | {r_row['perturbed']['distance_mm_mean']:.3f} | "
            f"{r_row['perturbed']['distance_mm_max']:.3f} |"
        )
    r_nominal = [r["distance_mm_mean"] for r in robust]
    if max(r_nominal) > max(r_pert):
        lines += [
            "",
            f"On the nominal robot the robust policy ends {min(r_nominal):.1f}-"
            f"{max(r_nominal):.1f} mm from the targets, further than on perturbed ones: it "
            "acts for the step of latency that the nominal robot lacks.",
        ]
    seeds = " ".join(map(str, joint["seeds"]))

    def listed(values: list[int | None]) -> str:
        return ", ".join(f"{v:,}" if v else "never" for v in values)

    lines += [
        "",
        f"Every seed ({seeds}), same budget each; env steps until every task is within the "
        "distance at a periodic evaluation:",
        "",
        "| seed | env steps | worst task, mean final [mm] | worst episode [mm] "
        "| within 1 mm after | within 0.1 mm after |",
        "| ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for p in joint["per_seed"]:
        lines.append(
            f"| {p['seed']} | {p['summary']['env_steps']:,} | {p['worst_mm']:.4f} | "
            f"{p['worst_episode_mm']:.4f} | {listed([p['steps_to'][1.0]])} | "
            f"{listed([p['steps_to'][0.1]])} |"
        )
    for level, steps in joint["steps_to"].items():
        lines += [
            "",
            f"Within {level:g} mm after {listed(steps['joint'])} env steps (seeds {seeds}); "
            f"standard MLSH: {listed(steps['standard'])}.",
        ]
    lines += [
        "",
        f"Fast adaptation, as above (env steps until every task is within "
        f"{THRESHOLD_MM:g} mm): sub-policies frozen, fresh masters, against flat PPO from "
        "scratch with the same observation (joint features included), and, from the table "
        "above, flat PPO from scratch without them. The sub-policies come from this run, "
        "except for the held-out generated robots: there from the same settings trained "
        "over the family (`examples/mlsh_scara_family.yaml`: the paper's four tasks and 8 "
        "other robots of the family, "
        f"{joint['family_summary']['env_steps']:,} env steps in "
        f"{joint['family_summary']['wall_s'] / 60:.1f} min, best worst task "
        f"{joint['family_summary']['best_worst_task_mm']:.3f} mm), as the held-out robots are "
        "the family's:",
        "",
        "| unseen tasks | sub-policies from | joint-by-joint MLSH, frozen | flat PPO, joint "
        "features | fewer steps | flat PPO, standard observation | fewer steps | "
        "resolved-rate controller, worst task |",
        "| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for a in joint["adaptation"]:
        b = a["budget"]

        def ratio(other: int | None, mine: int | None = a["frozen_steps"], b: int = b) -> str:
            if not mine:
                return "-"
            return f"{other / mine:.1f}x" if other else f"> {b / mine:.0f}x"

        lines.append(
            f"| {a['label']} | `{a['source']}` | "
            f"{_steps_text(a['frozen_steps'], a['frozen_best'], b)} | "
            f"{_steps_text(a['ppo_steps'], a['ppo_best'], b)} | {ratio(a['ppo_steps'])} | "
            f"{_steps_text(a['plain_ppo_steps'], a['plain_ppo_best'], b)} | "
            f"{ratio(a['plain_ppo_steps'])} | "
            f"{_small(max(rates[a['label']].values()))} mm |"
        )
    family = next((a for a in joint["adaptation"] if a["label"] == FAMILY_ADAPT), None)
    if family is not None:
        per_robot = "; ".join(
            f"{t['task']} ({t['dof']} DoF) {t['distance_mm_mean']:.2f} mm, "
            f"{100 * t['success_5mm']:.0f} % within {THRESHOLD_MM:g} mm"
            for t in family["frozen_final"]
        )
        lines += [
            "",
            "The held-out robots reach random targets, so their periodic evaluations run "
            f"{family['eval_episodes']} episodes per robot (4 elsewhere). Their frozen "
            "sub-policies with the masters learnt in those steps, evaluated afterwards on "
            f"{joint['episodes']} episodes per robot "
            f"(`modrobot evaluate`), mean final distance: {per_robot}.",
        ]
    if family is not None and family["frozen_steps"] is None:
        lines += [
            "",
            f"On the held-out robots nothing reaches {THRESHOLD_MM:g} mm within the budget; "
            f"the frozen sub-policies come closest ({family['frozen_best']:.1f} mm against "
            f"{family['ppo_best']:.1f} and {family['plain_ppo_best']:.1f} mm). Their source "
            "run has not mastered its own family robots in its budget either (best worst task "
            f"{joint['family_summary']['best_worst_task_mm']:.1f} mm): a longer training over "
            "the family is the next step.",
        ]
    return lines


if __name__ == "__main__":
    sys.exit(main())
