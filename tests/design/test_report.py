"""The design output folder: specs that build, IK per goal, report, pictures."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from modrobot import Assembly
from modrobot.design import search
from modrobot.design.report import MARKER, robot_name, write_report
from modrobot.design.task import parse_task
from modrobot.errors import DesignError, RenderError

TASK: dict[str, Any] = {
    "name": "two goals",
    "inventory": [
        {"module": "fixed_base", "params": {"height": 0.1}},
        {"module": "revolute", "count": 2, "params": {"axis": {"choice": [[0, 0, 1], [0, 1, 0]]}}},
        {"module": "link", "count": 2, "params": {"length": {"choice": [0.15, 0.25]}}},
        {"module": "tool_flange", "params": {"length": 0.05}},
    ],
    "goals": [[0.2017, 0.0853, 0.52], [0.1712, -0.2667, 0.3832]],  # two poses of one design
    "constraints": {"collisions": False},
    "objective": {"mass": 1.0, "modules": 0.05},
}


@pytest.fixture(scope="module")
def result() -> Any:
    return search(parse_task(TASK), top=3)


@pytest.fixture(scope="module")
def written(result: Any, tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    out = tmp_path_factory.mktemp("design") / "out"
    try:
        return write_report(result, out)
    except RenderError:  # no OpenGL here: everything but the pictures
        return write_report(result, out, pictures=False)


def test_the_folder_holds_specs_ik_report_and_training(written: dict[str, Any]) -> None:
    """Three designs (spec + IK), report.json/.md, a task set and a training config."""
    out: Path = written["out"]
    names = {p.name for p in out.iterdir()}
    for k in (1, 2, 3):
        assert {f"design_{k}.yaml", f"design_{k}.ik.json"} <= names
    assert {"report.json", "report.md", "tasks.yaml", "train.yaml", MARKER} <= names


def test_every_spec_builds(written: dict[str, Any], tmp_path: Path) -> None:
    """The designs written are specs ``modrobot build`` accepts."""
    from modrobot.cli import main

    for k in (1, 2, 3):
        spec = written["out"] / f"design_{k}.yaml"
        assert main(["build", str(spec), "-o", str(tmp_path / f"b{k}")]) == 0
        assert Assembly.from_yaml(spec).name == robot_name("two goals", k) == f"two_goals_{k}"


def test_the_ik_solutions_reach_the_goals_in_the_full_build(
    written: dict[str, Any], result: Any
) -> None:
    """The best design's IK solutions put the full build's tool on each goal."""
    import numpy as np

    asm = Assembly.from_yaml(written["out"] / "design_1.yaml")
    ik = json.loads((written["out"] / "design_1.ik.json").read_text())
    assert ik["joints"] == list(asm.joint_names)
    kin = asm.kinematics()
    for goal, entry in zip(result.task.goals, ik["goals"], strict=True):
        assert entry["reached"] and entry["q"] is not None
        tip = kin.position(np.array(entry["q"]))
        assert np.linalg.norm(tip - np.array(goal.position)) <= goal.tolerance * 1.01


def test_the_report_gives_every_constraints_margin(written: dict[str, Any], result: Any) -> None:
    """report.json lists each design's margins (those of its evaluation); report.md
    shows them in tables no wider than 80 columns."""
    data = json.loads((written["out"] / "report.json").read_text())
    assert data["exact"] is True and data["feasible"] is True
    assert data["evaluations"] == result.evaluations
    for design, ev in zip(data["designs"], result.best, strict=True):
        assert design["margins"] == pytest.approx(dict(ev.margins))
        assert {"reach[0]", "reach[1]"} <= set(design["margins"])
    md = (written["out"] / "report.md").read_text()
    assert max(len(line) for line in md.splitlines()) <= 80
    for name in data["designs"][0]["margins"]:
        assert name in md


def test_pictures_show_the_best_design_at_each_goal(written: dict[str, Any]) -> None:
    """One PNG per goal (when OpenGL works here), linked from report.md."""
    pictures = sorted(p.name for p in written["out"].glob("design_1_goal_*.png"))
    if not pictures:
        pytest.skip(f"no pictures here: {written['warnings']}")
    assert pictures == ["design_1_goal_0.png", "design_1_goal_1.png"]
    md = (written["out"] / "report.md").read_text()
    assert all(f"({p})" in md for p in pictures)
    assert (written["out"] / pictures[0]).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_the_task_set_targets_the_goals(written: dict[str, Any], result: Any) -> None:
    """tasks.yaml: the best design at each goal, in its base frame."""
    import yaml

    tasks = yaml.safe_load((written["out"] / "tasks.yaml").read_text())
    targets = [t["target"] for t in tasks["tasks"]]
    assert targets == [pytest.approx(list(g.position)) for g in result.task.goals]
    assert all(t["robot"] == "design_1.yaml" for t in tasks["tasks"])


def test_a_folder_not_written_by_design_is_refused(result: Any, tmp_path: Path) -> None:
    """An output folder holding someone's file is left alone, with an error naming it."""
    (tmp_path / "notes.txt").write_text("mine")
    with pytest.raises(DesignError, match=r"not a modrobot design folder.*notes\.txt"):
        write_report(result, tmp_path, pictures=False)
    assert (tmp_path / "notes.txt").read_text() == "mine"


def test_an_earlier_design_folder_is_replaced(result: Any, tmp_path: Path) -> None:
    """Writing twice into the same folder replaces the earlier output."""
    out = tmp_path / "again"
    write_report(result, out, pictures=False)
    write_report(result, out, pictures=False)
    assert (out / "report.json").is_file()


def test_no_feasible_design_still_writes_a_report(tmp_path: Path) -> None:
    """Nothing reaches the goal: the report says why, and no training files are written."""
    task = parse_task({**TASK, "goals": [[2.0, 0.0, 0.5]]})
    res = search(task)
    written = write_report(res, tmp_path / "none", pictures=False)
    data = json.loads((written["out"] / "report.json").read_text())
    assert data["feasible"] is False and data["tightest"] == "reach[0]"
    assert "reach[0]" in (written["out"] / "report.md").read_text()
    assert not (written["out"] / "train.yaml").exists()


def test_the_training_files_load(written: dict[str, Any]) -> None:
    """train.yaml is a training config over tasks.yaml, which loads as a task set."""
    pytest.importorskip("gymnasium")
    from modrobot.learning.envs.taskset import TaskSet
    from modrobot.learning.mlsh.train_config import TrainConfig

    cfg = TrainConfig.from_yaml(written["out"] / "train.yaml")
    assert cfg.algorithm == "ppo" and Path(cfg.tasks).name == "tasks.yaml"
    assert TaskSet.from_yaml(cfg.tasks) is not None


def test_training_targets_are_in_the_base_frame(tmp_path: Path) -> None:
    """A base moved in the world: tasks.yaml's targets are the goals in the base frame."""
    import yaml

    moved = {
        **TASK,
        "base": {"position": [1.0, 0.0, 0.2]},
        "goals": [[1.2017, 0.0853, 0.72], [1.1712, -0.2667, 0.5832]],
    }
    res = search(parse_task(moved), top=1)
    assert res.feasible
    written = write_report(res, tmp_path / "moved", pictures=False)
    tasks = yaml.safe_load((written["out"] / "tasks.yaml").read_text())
    targets = [t["target"] for t in tasks["tasks"]]
    assert targets[0] == pytest.approx([0.2017, 0.0853, 0.52])
    assert targets[1] == pytest.approx([0.1712, -0.2667, 0.3832])


def _red_pixels(png: Path) -> int:
    image = pytest.importorskip("PIL.Image")
    import numpy as np

    rgb = np.asarray(image.open(png).convert("RGB")).astype(int)
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    return int(np.count_nonzero((r > g + 60) & (r > b + 60)))


def test_pictures_show_the_obstacles(result: Any, written: dict[str, Any], tmp_path: Path) -> None:
    """The obstacles of the task are drawn (red) in the picture at each goal: the
    picture of the same design with a ball beside the goal has hundreds more red pixels
    than without it."""
    import dataclasses

    import numpy as np

    from modrobot.design.task import Obstacle

    if not list(written["out"].glob("design_1_goal_*.png")):
        pytest.skip(f"no pictures here: {written['warnings']}")
    pose = np.eye(4)
    pose[:3, 3] = np.asarray(result.task.goals[0].position) + np.array([0.0, 0.0, 0.12])
    task = dataclasses.replace(result.task, obstacles=(Obstacle("sphere", (0.04,), pose),))
    with_ball = write_report(dataclasses.replace(result, task=task), tmp_path / "out")
    before = _red_pixels(written["out"] / "design_1_goal_0.png")
    assert _red_pixels(with_ball["out"] / "design_1_goal_0.png") > before + 500
