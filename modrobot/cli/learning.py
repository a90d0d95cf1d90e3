"""Learning subcommands of the ``modrobot`` command line (registered by
:func:`modrobot.cli.build_parser`).

torch and gymnasium are imported inside the handlers only: ``modrobot build`` imports this
file and must not import them.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from . import command


def register(sub: Any) -> None:
    """Add this module's subcommands to the ``modrobot`` parser's subparsers."""
    p = sub.add_parser("generate", help="sample robots from a family description")
    p.add_argument("family", help="family file (YAML), e.g. examples/families/scara.yaml")
    p.add_argument("-n", type=int, default=8, help="number of robots (default 8)")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("-o", "--out", required=True, metavar="DIR", help="output folder")
    register_training(sub)


def need_learning(what: str, modules: tuple[str, ...] = ("gymnasium", "torch")) -> None:
    """Raise :class:`MissingExtraError` naming the extra when the learning libraries that
    ``what`` needs are not installed."""
    import importlib.util

    from ..errors import MissingExtraError

    for module in modules:  # found, not imported (torch alone takes seconds to import)
        try:
            found = importlib.util.find_spec(module) is not None
        except (ImportError, ValueError):
            found = False
        if not found:
            raise MissingExtraError("learning", module, what)


@command("generate")
def _generate(args: argparse.Namespace) -> int:
    from ..errors import UsageError
    from ..learning.envs.family import MAX_ROBOTS, Family

    if args.n < 1:
        raise UsageError(f"-n: expected a positive number of robots, got {args.n}")
    if args.n > MAX_ROBOTS:
        raise UsageError(f"-n: at most {MAX_ROBOTS:,} robots at a time, got {args.n:,}")
    family = Family.from_yaml(args.family)
    rows = family.generate(args.n, args.seed, args.out)
    low, high = family.dof_range()
    print(
        f"generated {len(rows)} robots of family {family.name!r} ({low}-{high} DoF possible) "
        f"in {args.out}"
    )
    for r in rows:
        print(f"  {r['spec']:<24} {r['dof']} DoF  reach {r['reach']:.3f} m")
    return 0


def register_training(sub: Any) -> None:
    """``train`` and ``evaluate``: their options are parsed by the handlers, so that the
    learning libraries load only when these commands run."""
    p = sub.add_parser("train", help="train MLSH (or flat PPO) on a task set", add_help=False)
    p.add_argument("rest", nargs=argparse.REMAINDER)
    p = sub.add_parser(
        "evaluate", help="evaluate a trained run; table beside the paper's", add_help=False
    )
    p.add_argument("rest", nargs=argparse.REMAINDER)
    p = sub.add_parser("export", help="export a trained hierarchy to TorchScript", add_help=False)
    p.add_argument("rest", nargs=argparse.REMAINDER)


def _resumable() -> tuple[str, ...]:
    from ..learning.mlsh.train_config import RESUMABLE_CHANGES

    return RESUMABLE_CHANGES


def _train_parser() -> argparse.ArgumentParser:
    from . import Parser
    from .train_flags import add_config_flags

    p = Parser(
        prog="modrobot train",
        description="Train MLSH (or flat PPO) on a task set. Every setting of the "
        "config file can be overridden by a flag below or by --set KEY=VALUE.",
    )
    p.add_argument(
        "config",
        nargs="?",
        help="training config (YAML), e.g. examples/mlsh_scara.yaml (not needed with --resume)",
    )
    p.add_argument(
        "--out",
        metavar="RUN_DIR",
        help="run folder (default runs/<config name>); must be missing or empty, unless "
        "--overwrite",
    )
    p.add_argument(
        "--resume",
        metavar="RUN_DIR",
        help="continue the run in RUN_DIR from its last checkpoint, with its own settings "
        "(RUN_DIR/config.yaml); flags may change only "
        + ", ".join("--" + k.replace("_", "-") for k in _resumable()),
    )
    p.add_argument(
        "--overwrite",
        action="store_true",
        help="replace the run in --out (removed first; only a folder holding a modrobot run "
        "and nothing else)",
    )
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a setting (YAML value), e.g. --set env.max_steps=100",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument(
        "--profile",
        action="store_true",
        help="print where the time went at the end: rollout, master update, sub-policy "
        "update, evaluation, checkpoint, other (always kept in summary.json)",
    )
    run = p.add_argument_group("where rollouts run (not settings: a run resumes on either)")
    run.add_argument(
        "--backend",
        choices=["local", "ray"],
        default="local",
        help="local: every environment in this process (default); ray: rollout workers as "
        "Ray actors (needs the ray extra, see docs/scaling.md)",
    )
    run.add_argument(
        "--workers",
        type=int,
        metavar="N",
        help="Ray rollout workers, one CPU each (default: the CPUs Ray reports, at most num_envs)",
    )
    run.add_argument(
        "--address",
        metavar="ADDR",
        help="Ray cluster to join: HOST:PORT of its head, auto, or ray://HOST:PORT "
        "(default: start a local Ray instance)",
    )
    add_config_flags(p)
    return p


@command("train")
def _train(args: argparse.Namespace) -> int:

    parser = _train_parser()
    opts = parser.parse_args(args.rest)
    need_learning("modrobot train", ("gymnasium", "torch", "tensorboard"))
    from ..errors import UsageError
    from ..learning.mlsh.runs import prepare_new_run, resume_settings
    from ..learning.mlsh.train_config import RESUMABLE_CHANGES, TrainConfig
    from .train_flags import overrides_from

    if opts.backend == "local" and (opts.workers is not None or opts.address is not None):
        raise UsageError("--workers and --address need --backend ray")
    if opts.resume:
        if opts.overwrite:
            raise UsageError("--resume and --overwrite: choose one (continue or replace)")
        run_dir = Path(opts.resume)
        if opts.out and Path(opts.out).resolve() != run_dir.resolve():
            raise UsageError("--out and --resume name different folders: a run resumes in place")
        cfg, _changes = resume_settings(
            run_dir,
            config=opts.config,
            flags=overrides_from(opts),
            sets=opts.set,
            resumable=RESUMABLE_CHANGES,
        )
    else:
        if not opts.config:
            raise UsageError("give a training config, or --resume RUN_DIR")
        cfg = TrainConfig.from_yaml(opts.config)
        cfg = TrainConfig.from_dict({**cfg.to_dict(), **overrides_from(opts)}, where="flags")
        cfg = cfg.with_overrides(opts.set)
        run_dir = Path(opts.out or Path("runs") / Path(opts.config).stem)
        prepare_new_run(
            run_dir, overwrite=opts.overwrite, remove=False, inputs=[opts.config, cfg.tasks]
        )
    from ..learning.mlsh.trainer import Trainer
    from ..learning.rollout.collectors import Collector

    collector: Collector | None = None
    if opts.backend == "ray":
        from ..learning.rollout.ray_backend import RayCollector

        collector = RayCollector(cfg, workers=opts.workers, address=opts.address)
    try:
        trainer = Trainer(
            cfg,
            run_dir,
            resume=bool(opts.resume),
            overwrite=opts.overwrite,
            progress=not opts.quiet,
            collector=collector,
        )
        summary = trainer.train()
    finally:
        if collector is not None:
            collector.close()
    print_summary(summary, "trained", run_dir, kept=True)
    if opts.profile:
        print(trainer.profile.table())
    return 0


def print_summary(summary: dict[str, Any], verb: str, run_dir: Any, *, kept: bool) -> None:
    """What a finished training (``verb``: trained, adapted) prints: iterations, steps,
    time, the run folder, the final distance per task and the best evaluated one (with
    where it is kept, when ``kept``)."""
    final = summary.get("final") or {}
    per_task = final.get("per_task_mm", {})
    print(
        f"{verb} {summary['iterations']} iterations, {summary['env_steps']:,} env steps in "
        f"{summary['wall_s']:.0f} s; run folder {run_dir}"
    )
    if per_task:
        print("final distance (mm): " + ", ".join(f"{k} {v:.3f}" for k, v in per_task.items()))
        best = f"best evaluated worst-task distance: {summary['best_worst_task_mm']:.3f} mm"
        print(f"{best} (kept as {Path(run_dir) / 'best.pt'})" if kept else best)


def _evaluate_parser() -> argparse.ArgumentParser:
    from . import Parser

    p = Parser(
        prog="modrobot evaluate",
        description="Evaluate a trained run: final distance per configuration and "
        "target (mean of the last 10 end-effector points), success rates, the "
        "masters' sub-policy sequences; a table beside the paper's, JSON, plots.",
    )
    p.add_argument("run_dir", help="run folder (from modrobot train)")
    p.add_argument("--episodes", type=int, default=20, help="episodes per task (default 20)")
    p.add_argument(
        "--checkpoint",
        default="best",
        choices=["best", "last"],
        help="best evaluated policy (default) or the last checkpoint",
    )
    p.add_argument(
        "--perturbed",
        nargs="?",
        const="all",
        metavar="PARTS",
        help="also evaluate the same episodes under the reality-gap perturbation model: "
        "all of it (no PARTS), or some of its parts joined by commas (gains, damping, "
        "masses, noise, latency)",
    )
    p.add_argument("--seed", type=int, default=12345, help="seed of the evaluation episodes")
    p.add_argument(
        "--tasks",
        metavar="TASKS.yaml",
        help="evaluate zero-shot on this task set (its robots, targets and episodes; the "
        "run's observation settings), robots it was not trained on included",
    )
    p.add_argument(
        "--master",
        metavar="TASK",
        help="with --tasks: act on every task with the master of this trained task "
        "(default: a task's own master where the run has one, else the run's shared "
        "master, master: shared, else sub-policy 0)",
    )
    p.add_argument(
        "--unseen",
        default="first",
        metavar="RULE",
        help="a task no master acts on: first, sub-policy 0 throughout (default); ik, at "
        "each macro step the sub-policy nearest the damped least-squares step; screened, "
        "the sub-policies that reach the run's own tasks alone, the next whenever the end "
        "effector stops closing in",
    )
    p.add_argument("--json", action="store_true", help="print the results as JSON")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    p.add_argument(
        "--out",
        metavar="DIR",
        help="write results and plots here (default: build/eval/<run folder name>, in the "
        "current folder; the run folder is never written)",
    )
    video = p.add_argument_group("videos (the video extra: pip install 'modrobot[video]')")
    video.add_argument(
        "--video",
        metavar="DIR_OR_FILE",
        help="write an MP4 of each task's first episode: DIR/<task>.mp4, or FILE.mp4 "
        "(FILE-<task>.mp4 for several); the robot and its target marker",
    )
    video.add_argument(
        "--video-episodes",
        type=int,
        default=1,
        metavar="K",
        help="videos of the first K episodes of each task (default 1)",
    )
    video.add_argument(
        "--video-stride",
        type=int,
        default=2,
        metavar="N",
        help="one frame every N control steps, played in real time (default 2: 12.5 "
        "frames/s at the default 0.04 s per step)",
    )
    video.add_argument(
        "--video-size",
        default="480x360",
        metavar="WxH",
        help="frame size in pixels, even numbers (default 480x360)",
    )
    return p


def _video_options(opts: argparse.Namespace) -> Any:
    """The :class:`VideoOptions` of ``--video`` (``None`` without it)."""
    import re
    from pathlib import Path

    from ..errors import UsageError

    video_only = ("video_episodes", 1), ("video_stride", 2), ("video_size", "480x360")
    if opts.video is None:
        given = [k for k, default in video_only if getattr(opts, k) != default]
        if given:
            raise UsageError(f"--{given[0].replace('_', '-')} needs --video")
        return None
    size = re.fullmatch(r"\s*([0-9]+)\s*[xX]\s*([0-9]+)\s*", opts.video_size)
    if size is None:
        raise UsageError(f"--video-size: expected WIDTHxHEIGHT in pixels, got {opts.video_size!r}")
    from ..learning.results.report import VideoOptions

    return VideoOptions(
        Path(opts.video),
        episodes=opts.video_episodes,
        stride=opts.video_stride,
        width=int(size.group(1)),
        height=int(size.group(2)),
    )


@command("evaluate")
def _evaluate(args: argparse.Namespace) -> int:
    import json
    import sys

    opts = _evaluate_parser().parse_args(args.rest)
    need_learning("modrobot evaluate", ("gymnasium", "torch", "matplotlib"))
    video = _video_options(opts)
    from ..learning.envs.perturb import Perturbation
    from ..learning.results.report import evaluate_run, results_text

    perturbed = None if opts.perturbed is None else Perturbation.parse(opts.perturbed)

    results = evaluate_run(
        opts.run_dir,
        episodes=opts.episodes,
        checkpoint=opts.checkpoint,
        perturbed=perturbed or False,
        seed=opts.seed,
        plots=not opts.no_plots,
        out_dir=opts.out,
        video=video,
        tasks=opts.tasks,
        master=opts.master,
        unseen=opts.unseen,
    )
    for warning in results["warnings"]:
        print(f"warning: {warning}", file=sys.stderr)
    if opts.json:
        print(json.dumps(results["json"], indent=2))
    else:  # the table for 80 columns; results.md has every column
        print(results_text(results["json"]))
    written = results["written"]
    listing = f"wrote {results['out']}: " + ", ".join(p.name for p in written)
    print(listing, file=sys.stderr if opts.json else sys.stdout)  # stdout: the JSON only
    for path in results["videos"]:
        print(f"wrote video {path}", file=sys.stderr if opts.json else sys.stdout)
    return 0


@command("export")
def _export(args: argparse.Namespace) -> int:
    from . import Parser

    p = Parser(
        prog="modrobot export",
        description="Export a trained hierarchy (masters, "
        "sub-policies, observation normalization) to TorchScript.",
    )
    p.add_argument("run_dir")
    p.add_argument("-o", "--out", help="output file (default RUN_DIR/policy.ts)")
    p.add_argument("--checkpoint", default="best", choices=["best", "last"])
    opts = p.parse_args(args.rest)
    need_learning("modrobot export")
    from pathlib import Path

    from ..learning.results.export import export_run

    out = export_run(
        opts.run_dir, opts.out or Path(opts.run_dir) / "policy.ts", checkpoint=opts.checkpoint
    )
    print(f"wrote {out}")
    return 0
