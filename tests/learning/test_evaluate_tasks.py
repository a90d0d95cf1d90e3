"""modrobot evaluate RUN --tasks: a run zero-shot on another task set (its robots and
targets, the run's observation settings), unseen robots and joint counts included."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from modrobot.cli import main
from modrobot.learning.mlsh.trainer import Trainer
from tests.conftest import EXAMPLES
from tests.learning.test_trainer import tiny_config

PRETRAINED = EXAMPLES / "pretrained"
TASKS = EXAMPLES / "tasks"


def evaluate_json(capsys: pytest.CaptureFixture[str], *args: str) -> dict:
    assert main(["evaluate", *args, "--json", "--episodes", "2"]) == 0
    out = capsys.readouterr().out
    return json.loads(out[: out.rindex("}") + 1])


def test_a_run_is_evaluated_on_a_robot_it_never_saw(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The pretrained SCARA run on the 6 DoF spatial arm: the task set's four tasks, its
    robot and targets, no master (sub-policy 0), results and plots written."""
    data = evaluate_json(
        capsys,
        str(PRETRAINED),
        "--tasks",
        str(TASKS / "arm_6dof.yaml"),
        "--out",
        str(tmp_path / "e"),
    )
    assert [t["task"] for t in data["tasks"]] == [
        "arm6_front",
        "arm6_front_left",
        "arm6_back",
        "arm6_back_left",
    ]
    assert {t["configuration"] for t in data["tasks"]} == {"arm_6dof"}
    assert {t["dof"] for t in data["tasks"]} == {6}
    assert data["tasks"][0]["target"] == [0.2166, 0.0059, 1.1198]
    assert all(t["master"] is None for t in data["tasks"])
    assert all(t["distance_mm_mean"] > 0 for t in data["tasks"])
    written = {p.name for p in (tmp_path / "e").iterdir()}
    assert {"results.json", "trajectories.png", "subpolicies.png"} <= written


def test_master_of_a_trained_task_acts_on_every_task(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """--master 3dof_O: every task acts with that master (other sub-policies than 0 are
    chosen); the same task set's own names keep their masters without it."""
    data = evaluate_json(
        capsys,
        str(PRETRAINED),
        "--tasks",
        str(PRETRAINED / "tasks" / "scara_paper.yaml"),
        "--master",
        "3dof_O",
        "--no-plots",
        "--out",
        str(tmp_path / "m"),
    )
    assert {t["master"] for t in data["tasks"]} == {"3dof_O"}
    own = evaluate_json(
        capsys,
        str(PRETRAINED),
        "--tasks",
        str(PRETRAINED / "tasks" / "scara_paper.yaml"),
        "--no-plots",
        "--out",
        str(tmp_path / "o"),
    )
    assert [t["master"] for t in own["tasks"]] == [t["task"] for t in own["tasks"]]
    assert max(t["distance_mm_mean"] for t in own["tasks"]) < 1.0  # its own tasks: reached


def test_robots_by_absolute_path_and_the_runs_padding(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A task file elsewhere naming its robot by absolute path; its own max_dof (7) gives
    way to the run's padding (6)."""
    tasks = tmp_path / "t.yaml"
    tasks.write_text(
        "name: elsewhere\nmax_dof: 7\nenv: {max_steps: 20}\ntasks:\n"
        f"  - {{name: far, robot: {EXAMPLES / 'scara_4dof.yaml'}, target: [0.3, 0.1, 0.4868]}}\n"
    )
    data = evaluate_json(
        capsys, str(PRETRAINED), "--tasks", str(tasks), "--no-plots", "--out", str(tmp_path / "e")
    )
    assert data["tasks"][0]["dof"] == 4 and data["task_set"] == str(tasks)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--tasks", str(TASKS / "heldout_arms.yaml")], "has 7 joints; .* drives at most 6"),
        (["--tasks", "nowhere.yaml"], "no such task-set file"),
        (["--tasks", str(TASKS / "arm_6dof.yaml"), "--master", "3dof_Q"], "did you mean '3dof_O'"),
        (["--master", "3dof_O"], "--master: only with --tasks"),
    ],
)
def test_what_cannot_be_evaluated_is_one_error_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], args: list[str], message: str
) -> None:
    """More joints than the run's padding, a missing file, an unknown master: one error
    line, exit 2."""
    assert main(["evaluate", str(PRETRAINED), *args, "--out", str(tmp_path / "e")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: ")
    assert re.search(message, err[0])


def test_a_joint_by_joint_run_drives_other_joint_counts(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A tiny joint-by-joint run on the 3 and 4 DoF SCARAs, evaluated on held-out SCARAs of
    2 to 6 joints: every robot gets a result with its own joint count."""
    run = tmp_path / "run"
    env = {"max_steps": 10, "joint_features": True}
    Trainer(tiny_config(sharing="joint", env=env), run, progress=False).train()
    data = evaluate_json(
        capsys,
        str(run),
        "--tasks",
        str(TASKS / "heldout_scara.yaml"),
        "--no-plots",
        "--out",
        str(tmp_path / "e"),
    )
    assert len(data["tasks"]) == 8
    assert {t["dof"] for t in data["tasks"]} >= {2, 6}


def test_another_task_set_acts_as_the_run_trained() -> None:
    """What an action does is the run's, as what it reads: a run trained with relative
    actions of 0.2 rad and observed targets, on a task set of delta steps of 0.05 rad,
    acts with relative steps of 0.2 rad and observes its targets (the episodes' length
    stays the task set's)."""
    from modrobot.learning.envs.taskset import TaskSet
    from modrobot.learning.mlsh.train_config import TrainConfig
    from modrobot.learning.results.transfer import run_observation, taskset_for_run

    base = TrainConfig.from_yaml(EXAMPLES / "mlsh_mixed.yaml")
    env = {**base.env, "action_mode": "relative", "max_delta": 0.2, "max_delta_linear": 0.04}
    env["observe_targets"] = True
    cfg = TrainConfig.from_dict({**base.to_dict(), "env": env})
    settings = run_observation(cfg, 7)
    assert settings.env["action_mode"] == "relative" and settings.env["max_delta"] == 0.2
    raw = TaskSet.from_yaml(TASKS / "arm_6dof.yaml", env=dict(settings.env), max_dof=7)
    ts = taskset_for_run(TASKS / "arm_6dof.yaml", settings, raw.layout.size)
    for task in ts.tasks:
        assert task.config.action_mode == "relative"
        assert (task.config.max_delta, task.config.max_delta_linear) == (0.2, 0.04)
        assert task.config.observe_targets
        assert task.config.max_steps == 200  # the task set's
