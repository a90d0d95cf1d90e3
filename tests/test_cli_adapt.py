"""modrobot adapt (a run adapted from a trained one: frozen or fine-tuned sub-policies,
fresh masters, a run folder evaluate and adapt accept) and modrobot control."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import torch

from modrobot.cli import main
from modrobot.learning.mlsh.checkpoint import load_checkpoint
from modrobot.learning.mlsh.trainer import Trainer
from tests.conftest import EXAMPLES
from tests.learning.test_trainer import tiny_config

TARGETS = "[0.2166, 0.0059, 1.1198], [-0.2215, 0.0255, 1.1017]"


@pytest.fixture(scope="module")
def source(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A tiny joint-by-joint run on the paper's SCARA tasks (padded to 6 joints)."""
    run = tmp_path_factory.mktemp("source") / "run"
    env = {"max_steps": 10, "joint_features": True}
    Trainer(tiny_config(sharing="joint", env=env, obs_std_floor=0.0), run, progress=False).train()
    return run


def arm_tasks(folder: Path) -> Path:
    """Two targets of the spatial 6 DoF arm, 10-step episodes, padded to 7 (not 6)."""
    path = folder / "arm.yaml"
    a, b = TARGETS.split("], [")
    path.write_text(
        "name: arm\nmax_dof: 7\nenv: {max_steps: 10, init_range: 0.5}\ntasks:\n"
        f"  - {{name: a, robot: {EXAMPLES / 'arm_6dof.yaml'}, target: {a}]}}\n"
        f"  - {{name: b, robot: {EXAMPLES / 'arm_6dof.yaml'}, target: [{b}}}\n"
    )
    return path


def subs(run: Path) -> dict[str, torch.Tensor]:
    return load_checkpoint(run / "checkpoint.pt")["policy"]["subs"]


def test_adapt_freezes_the_subpolicies_and_writes_a_run(
    source: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The adapted run: the source's sub-policies unchanged, its padding (6, not the task
    file's 7), the floor on the trained statistics, masters for the new tasks; evaluate
    and adapt take it, and --resume extends it."""
    tasks = arm_tasks(tmp_path)
    out = tmp_path / "adapted"
    args = ["adapt", str(source), "--tasks", str(tasks), "--steps", "40", "--out", str(out)]
    assert main([*args, "--quiet"]) == 0
    assert "adapted" in capsys.readouterr().out
    state = load_checkpoint(out / "checkpoint.pt")
    trained = load_checkpoint(source / "best.pt")["policy"]["subs"]
    for name, value in state["policy"]["subs"].items():
        torch.testing.assert_close(value, trained[name])
    assert state["policy"]["act_dim"] == 6
    assert state["config"]["freeze_subpolicies"] is True
    assert state["config"]["init_from"] == str(source.resolve())
    assert state["policy"]["normalizer"]["std_floor"] == 0.5
    assert set(state["policy"]["masters"]) <= {"a", "b"} and state["policy"]["masters"]
    assert (out / "tasks" / "arm.yaml").is_file()
    ev = tmp_path / "ev"
    assert (
        main(["evaluate", str(out), "--episodes", "1", "--no-plots", "--json", "--out", str(ev)])
        == 0
    )
    text = capsys.readouterr().out
    assert [t["task"] for t in json.loads(text[: text.rindex("}") + 1])["tasks"]] == ["a", "b"]
    again = tmp_path / "again"
    assert (
        main(
            [
                "adapt",
                str(out),
                "--tasks",
                str(tasks),
                "--steps",
                "20",
                "--out",
                str(again),
                "--quiet",
            ]
        )
        == 0
    )
    steps = state["env_steps"]
    assert (
        main(["adapt", "--resume", "--out", str(out), "--steps", str(steps + 40), "--quiet"]) == 0
    )
    assert load_checkpoint(out / "checkpoint.pt")["env_steps"] > steps
    capsys.readouterr()
    # as the first command line, with --resume: the same run and tasks, or refused
    same = ["adapt", str(source), "--tasks", str(tasks), "--out", str(out), "--resume"]
    assert main([*same, "--steps", str(steps + 80), "--quiet"]) == 0
    assert main(["adapt", str(again), *same[2:], "--steps", str(steps + 120)]) == 2
    assert "was adapted from" in capsys.readouterr().err


def test_fine_tune_trains_the_subpolicies(source: Path, tmp_path: Path) -> None:
    """--fine-tune: the sub-policies move away from the source's."""
    out = tmp_path / "tuned"
    args = ["adapt", str(source), "--tasks", str(arm_tasks(tmp_path)), "--steps", "60"]
    assert main([*args, "--out", str(out), "--fine-tune", "--quiet", "--seed", "3"]) == 0
    state = load_checkpoint(out / "checkpoint.pt")
    assert state["config"]["freeze_subpolicies"] is False and state["config"]["seed"] == 3
    trained = load_checkpoint(source / "best.pt")["policy"]["subs"]
    assert any(not torch.equal(v, trained[k]) for k, v in state["policy"]["subs"].items())


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--tasks", "T"], "adapt needs --steps"),
        (["--steps", "10"], "adapt needs --tasks"),
        (
            ["--tasks", str(EXAMPLES / "tasks" / "heldout_arms.yaml"), "--steps", "10"],
            "has 7 joints",
        ),
        (["--tasks", "T", "--steps", "0"], "--steps: expected a positive number"),
    ],
)
def test_adapt_errors_are_one_line(
    source: Path,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    extra: list[str],
    message: str,
) -> None:
    """Missing flags, a robot with more joints than the run's padding: one error line,
    nothing written."""
    out = tmp_path / "out"
    assert main(["adapt", str(source), *extra, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error:") and message in err[0]
    assert not out.exists()


def test_resume_takes_no_other_settings(
    source: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """adapt --resume with --fine-tune or --seed (even 0): refused, naming the flag."""
    assert main(["adapt", "--resume", "--out", str(tmp_path), "--fine-tune"]) == 2
    assert "--fine-tune not allowed" in capsys.readouterr().err
    assert main(["adapt", "--resume", "--out", str(tmp_path), "--seed", "0"]) == 2
    assert "--seed not allowed" in capsys.readouterr().err


def test_control_runs_one_robot_and_renders(
    source: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """control: a final distance for the robot and target (JSON), a PNG of the final pose;
    a robot with more joints than the padding and a wrong --render suffix: one line."""
    png = tmp_path / "c.png"
    target = ["--target", "0.2", "0.0", "1.1"]
    spec = str(EXAMPLES / "arm_6dof.yaml")
    assert (
        main(
            ["control", str(source), spec, *target, "--json", "--render", str(png), "--steps", "12"]
        )
        == 0
    )
    out = capsys.readouterr().out
    data = json.loads(out[: out.rindex("}") + 1])
    assert data["dof"] == 6 and data["steps"] == 12 and data["final_distance_mm"] > 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert main(["control", str(source), spec, *target, "--render", str(tmp_path / "c.gif")]) == 2
    assert "expected a .png or .mp4" in capsys.readouterr().err
    seven = tmp_path / "seven.yaml"
    text = (EXAMPLES / "arm_6dof.yaml").read_text()
    seven.write_text(
        text.replace(
            "  - {module: tool_flange",
            "  - {module: revolute, id: extra, axis: [0, 1, 0]}\n  - {module: tool_flange",
        )
    )
    assert main(["control", str(source), str(seven), *target]) == 2
    assert "has 7 joints" in capsys.readouterr().err


@pytest.mark.parametrize("bad", ["inf", "nan"])
def test_control_refuses_a_target_that_is_not_finite(
    bad: str, capsys: pytest.CaptureFixture[str]
) -> None:
    """A non-finite --target is one error line naming the flag, before any run is read."""
    spec = str(EXAMPLES / "scara_4dof.yaml")
    assert main(["control", "no_such_run", spec, "--target", "0.3", "0", bad]) == 2
    err = capsys.readouterr().err
    assert "error: --target: expected finite numbers" in err and "Traceback" not in err
