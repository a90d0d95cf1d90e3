"""``modrobot adapt`` (fast adaptation of a trained hierarchy to other robots or targets)
and ``modrobot control`` (a run's policy on one robot and target).

``adapt`` starts a new run from a trained one (``init_from``): its sub-policies (frozen,
unless ``--fine-tune``), critic and observation normalization, fresh masters (a run with
``master: shared``: its shared master, which goes on learning), on the task set given,
with the trained run's observation settings (padding, descriptor, joint features). The
output folder is a run as ``train`` writes it (config, checkpoints, metrics, its own copy
of the tasks), which ``evaluate`` and ``adapt`` take in turn.
"""

from __future__ import annotations

import argparse
from typing import Any

from . import command
from .learning import need_learning, print_summary


def register(sub: Any) -> None:
    """``adapt`` and ``control``: their options are parsed by the handlers (the learning
    libraries load only when these commands run)."""
    p = sub.add_parser(
        "adapt",
        help="adapt a trained hierarchy to a task set (frozen sub-policies, new masters)",
        add_help=False,
    )
    p.add_argument("rest", nargs=argparse.REMAINDER)
    p = sub.add_parser(
        "control", help="run a trained policy on one robot and target", add_help=False
    )
    p.add_argument("rest", nargs=argparse.REMAINDER)


def _adapt_parser() -> argparse.ArgumentParser:
    from . import Parser

    p = Parser(
        prog="modrobot adapt",
        description="Fast adaptation: a new run that starts from RUN's sub-policies, critic "
        "and observation normalization, with fresh masters (or RUN's shared master), on "
        "the tasks of TASKS.yaml "
        "(RUN's observation settings: padding, descriptor, joint features). The sub-"
        "policies stay frozen unless --fine-tune. The output is a run folder, as train's.",
    )
    p.add_argument("run_dir", nargs="?", help="trained run folder (not needed with --resume)")
    p.add_argument("--tasks", metavar="TASKS.yaml", help="task set to adapt to")
    p.add_argument(
        "--steps", type=int, metavar="N", help="environment steps of the adaptation (total)"
    )
    p.add_argument("--out", metavar="DIR", help="the adapted run's folder (missing or empty)")
    p.add_argument(
        "--fine-tune",
        action="store_true",
        help="train the sub-policies (and the normalization) too, instead of freezing them",
    )
    p.add_argument("--seed", type=int, help="seed (default: the trained run's)")
    p.add_argument(
        "--obs-std-floor",
        type=float,
        help="the observation normalizer's standard deviation floor given to the trained "
        "statistics (default: that of new runs, 0.5; 0: as trained)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument(
        "--resume",
        action="store_true",
        help="continue the adapted run in --out from its last checkpoint (--steps may extend it)",
    )
    return p


@command("adapt")
def _adapt(args: argparse.Namespace) -> int:
    import tempfile
    from pathlib import Path

    opts = _adapt_parser().parse_args(args.rest)
    need_learning("modrobot adapt", ("gymnasium", "torch", "tensorboard"))
    from ..errors import UsageError
    from ..learning.mlsh.runs import prepare_new_run, resume_settings
    from ..learning.mlsh.train_config import RESUMABLE_CHANGES, TrainConfig
    from ..learning.mlsh.trainer import Trainer
    from ..learning.results.report import load_run_numpy
    from ..learning.results.transfer import (
        run_observation,
        taskset_for_run,
        write_taskset_for_run,
    )

    if not opts.out:
        raise UsageError("--out DIR: where the adapted run goes (or continues, with --resume)")
    out = Path(opts.out)
    if opts.steps is not None and opts.steps < 1:
        raise UsageError(f"--steps: expected a positive number, got {opts.steps}")
    if opts.resume:
        given = [f for f in ("seed", "obs_std_floor") if getattr(opts, f) is not None]
        given += ["fine_tune"] if opts.fine_tune else []
        if given:
            raise UsageError(
                f"--resume: --{given[0].replace('_', '-')} not allowed: an adapted run "
                f"continues with its own settings ({out / 'config.yaml'}); only --steps may "
                "change"
            )
        flags = {} if opts.steps is None else {"total_steps": opts.steps}
        cfg, _ = resume_settings(
            out, config=None, flags=flags, sets=[], resumable=RESUMABLE_CHANGES
        )
        if opts.run_dir and str(Path(opts.run_dir).resolve()) != cfg.init_from:
            raise UsageError(
                f"--resume: {out} was adapted from {cfg.init_from or 'no run'}, not from "
                f"{opts.run_dir}"
            )
        if opts.tasks and Path(opts.tasks).name != Path(cfg.tasks).name:
            raise UsageError(
                f"--resume: {out} adapts to {Path(cfg.tasks).name}, not to {opts.tasks}"
            )
        summary = Trainer(cfg, out, resume=True, progress=not opts.quiet).train()
        print_summary(summary, "adapted", out, kept=False)
        return 0
    missing = [f for f, v in (("RUN", opts.run_dir), ("--tasks", opts.tasks)) if not v]
    missing += ["--steps"] if opts.steps is None else []
    if missing:
        raise UsageError(f"adapt needs {', '.join(missing)} (or --resume --out DIR)")
    run = Path(opts.run_dir)
    if not (run / "config.yaml").is_file():
        raise UsageError(f"{run}: no run folder there (no config.yaml; train one first)")
    source = TrainConfig.from_yaml(run / "config.yaml", saved=True)
    _, policy, _ = load_run_numpy(run)  # its padding, and a damaged run refused here
    settings = run_observation(source, policy.act_dim)
    # more joints than the run's padding, another observation size: refused before training
    taskset_for_run(opts.tasks, settings, policy.obs_dim, run=run)
    prepare_new_run(out, overwrite=False, remove=False, inputs=[opts.tasks, str(run)])
    with tempfile.TemporaryDirectory(prefix="modrobot-adapt-") as tmp:
        tasks = write_taskset_for_run(opts.tasks, settings, tmp)
        data = {
            **source.to_dict(),
            "tasks": str(tasks),
            "env": {},  # the task set's episodes; the observation settings are in it
            "init_from": str(run.resolve()),
            "freeze_subpolicies": not opts.fine_tune,
            "total_steps": int(opts.steps),
            "max_minutes": 0.0,
            "stop_at_mm": 0.0,
            "obs_std_floor": (
                TrainConfig.obs_std_floor if opts.obs_std_floor is None else opts.obs_std_floor
            ),
        }
        if opts.seed is not None:
            data["seed"] = opts.seed
        cfg = TrainConfig.from_dict(data, where="adapt")
        summary = Trainer(cfg, out, progress=not opts.quiet).train()
    print_summary(summary, "adapted", out, kept=False)
    return 0


def _control_parser() -> argparse.ArgumentParser:
    from . import Parser

    p = Parser(
        prog="modrobot control",
        description="Run RUN's policy on the robot SPEC, from its home pose, towards one "
        "target; print the final distance (mean of the last 10 end-effector points), "
        "optionally render the robot (PNG: the final pose; MP4: the whole episode).",
    )
    p.add_argument("run_dir", help="trained run folder")
    p.add_argument("spec", help="robot spec (YAML)")
    p.add_argument(
        "--target", nargs=3, type=float, required=True, metavar=("X", "Y", "Z"), help="[m]"
    )
    p.add_argument(
        "--master",
        metavar="TASK",
        help="act with the master of this trained task (default: the run's shared master, "
        "master: shared, else sub-policy 0 throughout)",
    )
    p.add_argument(
        "--unseen",
        default="first",
        metavar="RULE",
        help="without a master to act (no --master, no shared master): first, sub-policy 0 "
        "throughout (default); ik, at each macro step the sub-policy nearest the damped "
        "least-squares step; screened, the sub-policies that reach the run's own tasks "
        "alone, the next whenever the end effector stops closing in",
    )
    p.add_argument("--steps", type=int, help="control steps (default: the run's episode length)")
    p.add_argument(
        "--render",
        metavar="FILE.png|FILE.mp4",
        help="write the robot at its final pose (PNG) or the episode (MP4, the video extra)",
    )
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    return p


@command("control")
def _control(args: argparse.Namespace) -> int:
    import json
    import math
    from pathlib import Path

    from . import load_assembly

    opts = _control_parser().parse_args(args.rest)
    need_learning("modrobot control")
    from ..errors import UsageError
    from ..learning.envs.config import ReachConfig
    from ..learning.envs.reach import ReachTask
    from ..learning.envs.taskset import TaskSet
    from ..learning.results.evaluate import evaluate
    from ..learning.results.report import acting_name, load_run_numpy, with_rule
    from ..learning.results.transfer import masters_for, run_env, run_observation

    render = Path(opts.render) if opts.render else None
    if render is not None and render.suffix.lower() not in (".png", ".mp4"):
        raise UsageError(f"--render {render}: expected a .png or .mp4 file")
    if opts.steps is not None and opts.steps < 1:
        raise UsageError(f"--steps: expected a positive number, got {opts.steps}")
    if not all(math.isfinite(v) for v in opts.target):
        raise UsageError(f"--target: expected finite numbers (x y z in m), got {opts.target}")
    if render is not None and render.suffix.lower() == ".mp4":
        from ..kinematics.video import need_video

        need_video("modrobot control --render FILE.mp4")
    cfg, policy, _ = load_run_numpy(opts.run_dir)
    settings = run_observation(cfg, policy.act_dim)
    env = {**run_env(cfg), **dict(settings.env), "init": "home"}
    if opts.steps is not None:
        env["max_steps"] = opts.steps
    asm = load_assembly(argparse.Namespace(spec=opts.spec, catalog=args.catalog))
    if asm.dof > settings.max_dof:
        raise UsageError(
            f"{opts.spec}: robot {asm.name} has {asm.dof} joints; {opts.run_dir} drives at "
            f"most {settings.max_dof} (its padding, max_dof)"
        )
    task = ReachTask(
        asm, target=list(opts.target), config=ReachConfig.from_dict(env), name="control"
    )
    ts = TaskSet([task], descriptor=settings.descriptor, schedule="fixed", max_dof=settings.max_dof)
    if int(ts.layout.size) != policy.obs_dim:
        raise UsageError(
            f"{opts.spec}: its observations have {int(ts.layout.size)} entries with the run's "
            f"settings; the policy takes {policy.obs_dim}"
        )
    import dataclasses

    policy = dataclasses.replace(
        policy,
        masters=masters_for(policy.masters, ["control"], opts.master) if opts.master else {},
    )
    policy = with_rule(policy, opts.unseen, ts, cfg)[0]
    result = evaluate(policy, ts, episodes=1, seed=0, record=1)
    episode = result.episodes["control"][0]
    distance_mm = 1000 * episode.final_distance
    if render is not None:
        q = episode.q if episode.q is not None else [asm.home]
        if render.suffix.lower() == ".png":
            from ..kinematics.render import render_png

            render_png(asm, render, q[-1], frame=list(q))
        else:
            from ..kinematics.video import render_video

            control = float(task.model.opt.timestep) * task.config.substeps  # [s]
            stride = max(1, round(1 / (25 * control)))  # about 25 frames/s, real time
            render_video(
                asm,
                render,
                q[stride - 1 :: stride],
                fps=1.0 / (control * stride),
                target=episode.target,
            )
    if opts.json:
        print(
            json.dumps(
                {
                    "robot": asm.name,
                    "dof": asm.dof,
                    "target": list(opts.target),
                    "final_distance_mm": round(distance_mm, 4),
                    "final_position": [round(float(v), 6) for v in episode.ee[-1]],
                    "steps": int(episode.ee.shape[0]),
                    "master": opts.master or acting_name(policy, "control"),
                },
                indent=2,
            )
        )
    else:
        print(
            f"{asm.name} ({asm.dof} DoF), {episode.ee.shape[0]} steps: final distance "
            f"{distance_mm:.3f} mm from ({', '.join(f'{v:g}' for v in opts.target)})"
        )
    if render is not None:
        print(f"wrote {render}")
    return 0
