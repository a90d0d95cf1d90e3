"""Training: tiny real runs of `modrobot train`/`evaluate`/`export`; determinism; resume."""

from __future__ import annotations

import itertools
import json
from pathlib import Path

import numpy as np
import pytest
import torch

from modrobot.cli import main
from modrobot.errors import LearningError
from modrobot.learning.mlsh.checkpoint import load_checkpoint
from modrobot.learning.mlsh.train_config import TrainConfig
from modrobot.learning.mlsh.trainer import Trainer
from modrobot.learning.results.export import export_run
from modrobot.learning.results.report import load_run, taskset_of
from tests.conftest import EXAMPLES

TINY = [
    "--set",
    "env.max_steps=10",
    "--num-envs",
    "2",
    "--envs-per-task",
    "1",
    "--warmup",
    "1",
    "--joint-updates",
    "2",
    "--total-steps",
    "120",
    "--epochs",
    "2",
    "--minibatch-size",
    "10",
    "--master-epochs",
    "2",
    "--eval-every",
    "2",
    "--eval-episodes",
    "2",
    "--checkpoint-every",
    "1",
    "--hidden",
    "16",
    "--master-hidden",
    "8",
    "--quiet",
]


def tiny_config(**changes: object) -> TrainConfig:
    cfg = TrainConfig.from_yaml(EXAMPLES / "mlsh_scara.yaml")
    data = {
        **cfg.to_dict(),
        "env": {"max_steps": 10},
        "num_envs": 2,
        "envs_per_task": 1,
        "warmup": 1,
        "joint_updates": 2,
        "total_steps": 120,
        "epochs": 2,
        "minibatch_size": 10,
        "master_epochs": 2,
        "eval_every": 2,
        "eval_episodes": 2,
        "checkpoint_every": 1,
        "hidden": 16,
        "master_hidden": 8,
        "max_minutes": 0.0,
    }
    data.update(changes)
    return TrainConfig.from_dict(data)


def weights(run: Path, name: str = "checkpoint.pt") -> dict[str, torch.Tensor]:
    return load_checkpoint(run / name)["policy"]["subs"]


def test_train_evaluate_export_smoke(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """The CLI trains a tiny MLSH run, evaluates it (table, JSON, plots) and exports it.
    evaluate writes into build/eval/<run name> (never into the run), and lists what it
    wrote."""
    monkeypatch.chdir(tmp_path)
    run = tmp_path / "run"
    assert main(["train", str(EXAMPLES / "mlsh_scara.yaml"), "--out", str(run), *TINY]) == 0
    for name in ("config.yaml", "metrics.csv", "checkpoint.pt", "best.pt", "summary.json"):
        assert (run / name).is_file(), name
    assert any((run / "tb").iterdir())
    before = sorted(p.name for p in run.iterdir())
    capsys.readouterr()
    assert main(["evaluate", str(run), "--episodes", "2", "--json", "--perturbed"]) == 0
    captured = capsys.readouterr()
    data = json.loads(captured.out)
    assert [t["task"] for t in data["tasks"]] == ["3dof_O", "3dof_H", "4dof_O", "4dof_H"]
    for t in data["tasks"]:
        for key in (
            "configuration",
            "target",
            "distance_mm_mean",
            "distance_mm_std",
            "distance_mm_max",
            "success_5mm",
            "success_1mm",
        ):
            assert key in t
        assert t["distance_mm_max"] >= t["distance_mm_mean"] >= 0
        assert "perturbed" in t and t["reference"]["paper_sim_mm"] > 0
    out = tmp_path / "build" / "eval" / "run"
    written = (
        "results.md",
        "results.json",
        "learning_curve.png",
        "trajectories.png",
        "subpolicies.png",
    )
    for name in written:
        assert (out / name).stat().st_size > 0, name
        assert name in captured.err  # the list of what was written (stderr: --json on stdout)
    assert sorted(p.name for p in run.iterdir()) == before
    assert "paper sim [mm]" in (out / "results.md").read_text()
    capsys.readouterr()
    assert main(["evaluate", str(run), "--episodes", "1", "--no-plots", "--out", "mine"]) == 0
    listing = capsys.readouterr().out
    assert "wrote mine" in listing and "results.md" in listing
    assert "learning_curve.png" not in listing
    assert main(["export", str(run)]) == 0
    assert (run / "policy.ts").is_file()


def test_final_evaluation_reaches_the_last_csv_row_and_the_bar(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The evaluation at the end of a run is in the last metrics.csv row and in the
    progress bar's last update (here 3 iterations, evaluated every 2)."""
    import csv

    from modrobot.learning.mlsh import progress as progress_mod

    seen: list[int | None] = []
    monkeypatch.setattr(
        progress_mod.Progress,
        "update",
        lambda self, row, ev: seen.append(ev.iteration if ev is not None else None),
    )
    run = tmp_path / "run"
    summary = Trainer(tiny_config(total_steps=60), run, progress=False).train()
    with (run / "metrics.csv").open(newline="") as f:
        rows = list(csv.DictReader(f))
    assert [r["iteration"] for r in rows] == ["1", "2", "3"]
    assert rows[1]["eval_worst_mm"] != ""
    assert rows[-1]["eval_worst_mm"] != "" and rows[-1]["eval_mean_mm"] != ""
    assert float(rows[-1]["eval_worst_mm"]) == pytest.approx(summary["final"]["worst_mm"], abs=1e-3)
    assert summary["final"]["iteration"] == 3
    assert seen == [None, 2, 3]


def test_progress_bar_fits_80_columns() -> None:
    """At 80 columns the bar, the iteration count and the ETA stay; the metrics follow,
    cut to the width."""
    import io
    import re

    from rich.console import Console

    from modrobot.learning.mlsh.progress import Progress as _Progress
    from modrobot.learning.results.evaluate import Episode, EvalResult

    names = ["3dof_O", "3dof_H", "4dof_O", "4dof_H", "5dof_O", "5dof_H"]
    ev = EvalResult(
        {n: [Episode(n, np.zeros((1, 3)), np.zeros(3), np.zeros(1, int), 0.0123)] for n in names},
        iteration=12,
    )
    row = {"iteration": 12, "steps_per_s": 12345.0, "phase": "joint", "train_distance_mm": 12.3}
    for width in (80, 120):
        console = Console(width=width, record=True, file=io.StringIO(), color_system=None)
        bar = _Progress(40, 0, enabled=True, console=console)
        bar.update(row, ev)
        bar.close()
        text = console.export_text()
        last = text.rstrip("\n").split("\n")
        frame = "\n".join(last[-3:])
        assert "12/40" in frame, text
        assert "━" in frame, text
        assert re.search(r"(\d+:\d\d:\d\d|-:--:--)\s*$", frame.split("\n")[-2]) or re.search(
            r"\d+:\d\d:\d\d.*(\d+:\d\d:\d\d|-:--:--)", frame
        ), text
        assert "eval" in frame and "steps/s" in frame, text
        assert all(len(line) <= width for line in text.split("\n")), text


def test_subpolicies_plot_has_a_key_and_no_overlapping_panels(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """subpolicies.png: a colour key naming each sub-policy, and no panel's tick labels
    inside the next panel."""
    from modrobot.learning.results import plots
    from modrobot.learning.results.evaluate import Episode, EvalResult

    rng = np.random.default_rng(0)
    names = ["3dof_O", "3dof_H", "4dof_O", "4dof_H"]
    ev = EvalResult(
        {
            n: [
                Episode(n, np.zeros((200, 3)), np.zeros(3), rng.integers(0, 4, 200), 0.001)
                for _ in range(6)
            ]
            for n in names
        }
    )
    figures = []
    real_save = plots._save
    monkeypatch.setattr(
        plots, "_save", lambda fig, path: (figures.append(fig), real_save(fig, path))
    )
    plots.plot_subpolicies(ev, tmp_path / "subpolicies.png")
    (fig,) = figures
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    canvas = FigureCanvasAgg(fig)  # the saved figure is closed: draw it again
    canvas.draw()
    renderer = canvas.get_renderer()
    texts = [t.get_text() for leg in fig.legends for t in leg.get_texts()]
    texts += [
        t.get_text() for ax in fig.axes if ax.get_legend() for t in ax.get_legend().get_texts()
    ]
    assert texts == [f"sub-policy {k}" for k in range(4)], texts
    panels = [ax for ax in fig.axes if ax.images]
    assert len(panels) == 4
    for upper, lower in itertools.pairwise(panels):
        assert upper.get_tightbbox(renderer).y0 >= lower.get_window_extent(renderer).y1 - 0.5
    assert (tmp_path / "subpolicies.png").stat().st_size > 0


def test_same_seed_same_result(tmp_path: Path) -> None:
    """Two runs with the same seed end with identical weights; another seed differs."""
    a = Trainer(tiny_config(), tmp_path / "a", progress=False)
    a.train()
    b = Trainer(tiny_config(), tmp_path / "b", progress=False)
    b.train()
    c = Trainer(tiny_config(seed=1), tmp_path / "c", progress=False)
    c.train()
    wa, wb, wc = weights(tmp_path / "a"), weights(tmp_path / "b"), weights(tmp_path / "c")
    for key in wa:
        torch.testing.assert_close(wa[key], wb[key], rtol=0, atol=0)
    assert any(not torch.equal(wa[k], wc[k]) for k in wa)


@pytest.mark.parametrize("at", [3, 2])
def test_resume_continues_as_if_uninterrupted(tmp_path: Path, at: int) -> None:
    """A run killed after iteration 3 (no evaluation), or 2 (an evaluation that collected
    the next batch beside it, which the kill throws away), and resumed ends exactly as an
    uninterrupted one, metrics included."""
    whole = Trainer(tiny_config(total_steps=120), tmp_path / "whole", progress=False)
    whole.train()

    def kill(row: dict) -> None:
        if row["iteration"] == at:
            raise KeyboardInterrupt

    part = Trainer(
        tiny_config(total_steps=120), tmp_path / "part", progress=False, on_iteration=kill
    )
    with pytest.raises(KeyboardInterrupt):
        part.train()
    resumed = Trainer(tiny_config(total_steps=120), tmp_path / "part", resume=True, progress=False)
    resumed.train()
    ww, wp = weights(tmp_path / "whole"), weights(tmp_path / "part")
    for key in ww:
        torch.testing.assert_close(ww[key], wp[key], rtol=0, atol=0)
    rows_w = (tmp_path / "whole" / "metrics.csv").read_text().splitlines()
    rows_p = (tmp_path / "part" / "metrics.csv").read_text().splitlines()
    assert len(rows_w) == len(rows_p)
    col = rows_w[0].split(",").index("train_distance_mm")
    assert [r.split(",")[col] for r in rows_w] == [r.split(",")[col] for r in rows_p]


def test_a_run_acting_compiled_collects_so_and_resumes_as_if_uninterrupted(
    tmp_path: Path,
) -> None:
    """With ``compiled_policy`` the rollouts act with the compiled sub-policies, critic and
    masters (a batch is the compiled actors' to the bit); a run killed after iteration 2
    (an evaluation, the next batch collected beside it) and resumed ends exactly as an
    uninterrupted one, and resuming it with the NumPy policy is refused."""
    from modrobot.learning.rollout.numpy_actor import NumpyActor, NumpyMaster

    cfg = tiny_config(compiled_policy=True)
    probe = Trainer(cfg, tmp_path / "probe", progress=False)
    probe._new_period()
    actor, masters = probe._actors()
    assert actor.compiled and all(m is not None and m.compiled for m in masters)
    pol = probe.policy
    by_hand = probe.collector.collect(
        probe._env_tasks(),
        NumpyActor(pol.subs, pol.critic, compiled=True),
        [NumpyMaster(w.master, compiled=True) for w in probe.workers],  # type: ignore[arg-type]
        pol.normalizer,
        probe.iteration,
    )
    got = probe._collect()
    assert got.keys() == by_hand.keys()
    for key in got:
        assert np.array_equal(got[key], by_hand[key]), key
    probe.collector.close()

    whole = Trainer(cfg, tmp_path / "whole", progress=False)
    whole.train()

    def kill(row: dict) -> None:
        if row["iteration"] == 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        Trainer(cfg, tmp_path / "part", progress=False, on_iteration=kill).train()
    with pytest.raises(LearningError, match="compiled_policy: True -> False"):
        Trainer(tiny_config(compiled_policy=False), tmp_path / "part", resume=True, progress=False)
    Trainer(cfg, tmp_path / "part", resume=True, progress=False).train()
    ww, wp = weights(tmp_path / "whole"), weights(tmp_path / "part")
    for key in ww:
        torch.testing.assert_close(ww[key], wp[key], rtol=0, atol=0)
    rows_w = (tmp_path / "whole" / "metrics.csv").read_text().splitlines()
    rows_p = (tmp_path / "part" / "metrics.csv").read_text().splitlines()
    col = rows_w[0].split(",").index("train_distance_mm")
    assert [r.split(",")[col] for r in rows_w] == [r.split(",")[col] for r in rows_p]


def test_corrupt_and_mismatched_checkpoints_are_clear_errors(tmp_path: Path) -> None:
    """A truncated checkpoint, another task set, and changed settings are refused."""
    run = tmp_path / "run"
    Trainer(tiny_config(total_steps=20), run, progress=False).train()
    with pytest.raises(LearningError, match="settings differ"):
        Trainer(tiny_config(hidden=32), run, resume=True, progress=False)
    with pytest.raises(LearningError, match="another task set"):
        Trainer(tiny_config(env={"max_steps": 12}), run, resume=True, progress=False)
    data = (run / "checkpoint.pt").read_bytes()
    (run / "checkpoint.pt").write_bytes(data[: len(data) // 2])
    with pytest.raises(LearningError, match="corrupt"):
        Trainer(tiny_config(), run, resume=True, progress=False)
    with pytest.raises(LearningError, match="no checkpoint"):
        Trainer(tiny_config(), tmp_path / "empty", resume=True, progress=False)
    assert not (tmp_path / "empty").exists()  # nothing created


def test_flat_ppo_in_environment_slices_learns_as_in_one(tmp_path: Path) -> None:
    """A flat PPO run collecting in 2 slices (on threads) ends with the weights and
    metrics of one collecting in 1, to the bit; the run's collector has the slices."""
    runs = {}
    for slices in (1, 2):
        trainer = Trainer(
            tiny_config(algorithm="ppo", collect_slices=slices),
            tmp_path / str(slices),
            progress=False,
        )
        assert len(getattr(trainer.collector, "slices", [])) == slices
        trainer.train()
        runs[slices] = tmp_path / str(slices)
    one, two = weights(runs[1]), weights(runs[2])
    for key in one:
        torch.testing.assert_close(one[key], two[key], rtol=0, atol=0)
    rows = [(runs[s] / "metrics.csv").read_text().splitlines() for s in (1, 2)]
    col = rows[0][0].split(",").index("train_distance_mm")
    assert [r.split(",")[col] for r in rows[0]] == [r.split(",")[col] for r in rows[1]]


def test_flat_ppo_baseline_runs_from_the_same_code(tmp_path: Path) -> None:
    """algorithm=ppo trains one policy without masters."""
    Trainer(tiny_config(algorithm="ppo"), tmp_path / "ppo", progress=False).train()
    state = load_checkpoint(tmp_path / "ppo" / "checkpoint.pt")
    assert state["policy"]["k"] == 1 and not state["policy"]["masters"]


@pytest.mark.parametrize("sharing", ["residual", "joint"])
def test_export_gives_the_same_actions(tmp_path: Path, sharing: str) -> None:
    """The TorchScript export acts exactly as the trained hierarchy, master included (for
    joint-by-joint sub-policies too)."""
    run = tmp_path / "run"
    env = {"max_steps": 10, "joint_features": sharing == "joint"}
    Trainer(tiny_config(total_steps=60, sharing=sharing, env=env), run, progress=False).train()
    cfg, policy, _ = load_run(run, "last")
    path = export_run(run, tmp_path / "policy.ts", checkpoint="last")
    extra = {"modrobot.json": ""}
    scripted = torch.jit.load(str(path), _extra_files=extra)
    ts = taskset_of(cfg)
    meta = json.loads(extra["modrobot.json"])
    assert meta["tasks"] == ts.task_names and meta["unseen"] == "first"
    want = ts.tasks[0].config
    assert meta["env"]["action_mode"] == want.action_mode == "delta"
    assert meta["env"]["max_delta"] == want.max_delta
    assert meta["env"]["joint_features"] == (sharing == "joint")
    assert meta["env"]["observe_targets"] is False
    assert meta["env"]["control_period_s"] == pytest.approx(0.04)
    # a tiny run has not trained every task's master: those act with sub-policy 0
    assert meta["without_master"] == [t for t in ts.task_names if t not in policy.masters]
    for task in range(len(ts.tasks)):
        obs, info = ts.reset(seed=task, options={"task": task})
        current = np.zeros(1, dtype=np.int64)
        cur_s = 0
        master = [policy.masters.get(ts.task_names[task])]
        for step in range(12):
            om = info["obs_mask"][None].astype(np.float32)
            am = info["action_mask"][None].astype(np.float32)
            a, current = policy.act(obs[None], om, am, master, current, step)
            a_s, cur_s = scripted(
                torch.as_tensor(obs),
                torch.as_tensor(om[0]),
                torch.as_tensor(am[0]),
                task,
                step,
                cur_s,
            )
            np.testing.assert_allclose(a_s.numpy(), a[0], atol=1e-5)
            assert cur_s == int(current[0])
            obs, _, _, _, info = ts.step(a[0])


def test_config_rejects_unknown_and_bad_settings() -> None:
    """Unknown settings suggest the nearest; bad values say what was expected."""
    with pytest.raises(LearningError, match="did you mean 'warmup'"):
        TrainConfig.from_dict({"warmpu": 3})
    with pytest.raises(LearningError, match=r"num_envs .* multiple"):
        TrainConfig(num_envs=5, envs_per_task=2)
    with pytest.raises(LearningError, match="KEY=VALUE"):
        TrainConfig().with_overrides(["seed"])


def test_joint_subpolicies_carry_over_to_more_joints(tmp_path: Path) -> None:
    """Joint-by-joint sub-policies trained on the 3 and 4 DoF SCARA start a 5 DoF run
    (same padding): the 5th joint gets actions from the trained weights; without joint
    features the config is refused."""
    source = tmp_path / "source"
    env = {"max_steps": 10, "joint_features": True}
    Trainer(tiny_config(sharing="joint", env=env), source, progress=False).train()
    cfg = tiny_config(
        sharing="joint",
        env=env,
        tasks=str(EXAMPLES / "adapt" / "scara_5dof_tasks.yaml"),
        init_from=str(source),
        freeze_subpolicies=True,
        total_steps=40,
    )
    run = tmp_path / "adapt"
    Trainer(cfg, run, progress=False).train()
    _, policy, _ = load_run(run, "last")
    best = source / "best.pt"  # what init_from starts from, when there is one
    trained = load_checkpoint(best if best.exists() else source / "checkpoint.pt")["policy"]["subs"]
    for name, value in policy.subs.state_dict().items():
        torch.testing.assert_close(value, trained[name])
    ts = taskset_of(cfg)
    obs, info = ts.reset(seed=0)
    om = info["obs_mask"][None].astype(np.float32)
    am = info["action_mask"][None].astype(np.float32)
    a, _ = policy.act(obs[None], om, am, [None], np.zeros(1, dtype=np.int64), 0)
    assert a[0, 4] != 0.0 and a[0, 5] == 0.0
    with pytest.raises(LearningError, match="joint_features"):
        Trainer(tiny_config(sharing="joint"), tmp_path / "bad", progress=False)


def test_the_run_folder_is_written_by_train_not_by_the_constructor(tmp_path: Path) -> None:
    """A Trainer checks its folder when made and writes it when it trains; saving a
    checkpoint leaves the policy's stored masters as they were."""
    run = tmp_path / "run"
    trainer = Trainer(tiny_config(total_steps=20), run, progress=False)
    assert not run.exists()
    trainer.train()
    assert {"config.yaml", "metrics.csv", "checkpoint.pt", "tasks"} <= {
        p.name for p in run.iterdir()
    }
    stored = dict(trainer.policy.masters)
    trainer._save("checkpoint.pt")
    assert trainer.policy.masters == stored
    resumed = Trainer(tiny_config(total_steps=40), run, resume=True, progress=False)
    (run / "config.yaml").unlink()  # written again by train(), not by the constructor
    resumed.train()
    assert (run / "config.yaml").is_file()


@pytest.mark.parametrize(
    ("line", "message"),
    [
        ("gamma: abc", r"cfg\.yaml:3: gamma: expected a number, got 'abc'"),
        ("clip: [1]", r"cfg\.yaml:3: clip: expected a number"),
        ("hidden: true", r"cfg\.yaml:3: hidden: expected an integer, got true"),
        ("num_envs: 0", r"cfg\.yaml:3: num_envs: expected a positive integer, got 0"),
        ("gamma: 2", r"cfg\.yaml:3: gamma: expected a number in \[0, 1\], got 2\.0"),
        ("env: 3", r"cfg\.yaml:3: env: expected a mapping"),
        ("sharing: 1", r"cfg\.yaml:3: sharing: expected a string, got 1"),
    ],
)
def test_config_file_errors_name_the_file_line_and_key(
    tmp_path: Path, line: str, message: str
) -> None:
    """A value of the wrong kind or out of range in a config file is an error that names
    the file, the key's line and the key (not a TypeError from a comparison)."""
    path = tmp_path / "cfg.yaml"
    path.write_text(f"algorithm: mlsh\nseed: 1\n{line}\n")
    with pytest.raises(LearningError, match=message):
        TrainConfig.from_yaml(path)


def test_config_reads_yaml_1_2_exponents_as_numbers(tmp_path: Path) -> None:
    """``3e-4`` (a string to YAML 1.1) is read as the number it is for a number setting,
    and stays a string error for a string setting."""
    path = tmp_path / "cfg.yaml"
    path.write_text("sub_lr: 3e-4\nmaster_lr: -2E+1\n")
    with pytest.raises(LearningError, match=r"cfg\.yaml:2: master_lr: expected a positive"):
        TrainConfig.from_yaml(path)
    path.write_text("sub_lr: 3e-4\n")
    assert TrainConfig.from_yaml(path).sub_lr == 3e-4


@pytest.mark.parametrize(
    ("value", "message"),
    [
        ("abc", r"env\.substeps \(line 1\): expected an integer, got 'abc'"),
        ("2.5", r"env\.substeps \(line 1\): expected an integer, got 2\.5"),
        ("true", r"env\.substeps \(line 1\): expected an integer, got true"),
    ],
)
def test_env_settings_of_the_wrong_kind_name_the_key(value: str, message: str) -> None:
    """An env setting of the wrong kind is an error naming the setting (not a TypeError
    from a comparison); a YAML 1.2 exponent is a number; ``init_range: null`` is allowed."""
    from modrobot._yaml import load_yaml
    from modrobot.learning.envs.config import ReachConfig

    with pytest.raises(LearningError, match=message):
        ReachConfig.from_dict(load_yaml(f"substeps: {value}\n"))
    config = ReachConfig.from_dict(load_yaml("max_delta: 3e-2\ninit_range: null\n"))
    assert config.max_delta == 0.03 and config.init_range is None
