"""The universal run in examples/pretrained_universal: one hierarchy over the mixed family,
reaching robots it never saw zero-shot within its README's numbers; the held-out sets it
is measured on hold no training robot and at least 20 robots."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from modrobot import Assembly
from modrobot.cli import main
from modrobot.kinematics.ik import solve_ik
from modrobot.learning import Family
from modrobot.learning.envs.taskset import TaskSet
from tests.conftest import EXAMPLES

UNIVERSAL = EXAMPLES / "pretrained_universal"
TASKS = EXAMPLES / "tasks"
HELDOUT = ("heldout_arms", "heldout_scara")


def body(asm: Assembly) -> tuple[object, ...]:
    """What the robot is, without its name: its instances' modules, parameters, joints."""
    return tuple(i.key() for i in asm.instances)


def readme_bound_mm() -> float:
    """The bound the README promises for every held-out arm's mean distance [mm]."""
    text = (UNIVERSAL / "README.md").read_text(encoding="utf-8")
    found = re.search(r"every robot within ([0-9.]+) mm", text)
    assert found, "the README states its bound as 'every robot within X mm'"
    return float(found.group(1))


def test_universal_run_is_small_and_complete() -> None:
    """The folder holds best.pt, config.yaml, summary.json, README.md, under 5 MB."""
    names = {p.name for p in UNIVERSAL.iterdir()}
    assert {"best.pt", "config.yaml", "summary.json", "README.md"} <= names
    size = sum(p.stat().st_size for p in UNIVERSAL.rglob("*") if p.is_file())
    assert size <= 5 * 1024 * 1024
    summary = json.loads((UNIVERSAL / "summary.json").read_text(encoding="utf-8"))
    assert summary["env_steps"] == 80_000  # the README's budget


def test_universal_run_reaches_held_out_arms_zero_shot(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """evaluate --tasks heldout_arms: every held-out arm (3 to 7 joints, never trained
    on) ends within the README's bound (its mean over the episodes), 10 of 12 within 1
    mm, acting with sub-policy 0 (the run
    has per-task masters, none for these robots), without a warning."""
    bound = readme_bound_mm()
    code = main(
        [
            "evaluate",
            str(UNIVERSAL),
            "--tasks",
            str(TASKS / "heldout_arms.yaml"),
            "--episodes",
            "3",
            "--no-plots",
            "--json",
            "--out",
            str(tmp_path),
        ]
    )
    assert code == 0
    out = capsys.readouterr()
    assert "warning" not in out.err.lower()
    data = json.loads(out.out)
    assert len(data["tasks"]) == 12
    assert {t["dof"] for t in data["tasks"]} >= {3, 7}
    for task in data["tasks"]:
        assert task["master"] is None, task
        assert task["distance_mm_mean"] <= bound, task
    assert sum(t["distance_mm_mean"] <= 1.0 for t in data["tasks"]) >= 10


def test_held_out_sets_hold_20_robots_none_of_them_trained_on() -> None:
    """heldout_arms and heldout_scara: at least 20 robots, each unlike every robot of
    mixed_train (modules, parameters and joints compared, names aside); the comparison
    can fail (the training family's seed under another name is equal)."""
    train = TaskSet.from_yaml(TASKS / "mixed_train.yaml")
    seen = {body(t.assembly) for t in train.tasks}
    robots = [
        t.assembly for name in HELDOUT for t in TaskSet.from_yaml(TASKS / f"{name}.yaml").tasks
    ]
    assert len(robots) >= 20
    assert len({body(a) for a in robots}) == len(robots)  # no robot twice
    assert not {body(a) for a in robots} & seen
    again = Family.from_yaml(EXAMPLES / "families" / "arm.yaml").sample(2, seed=0)
    assert body(again[0]) in seen  # the same draw, another name: recognised


@pytest.mark.parametrize("name", HELDOUT)
def test_held_out_targets_are_reachable_from_the_start_region(name: str) -> None:
    """Every held-out robot's target is reached by inverse kinematics from home, within
    1.5 rad of it (the episodes start within 0.5 rad of home)."""
    ts = TaskSet.from_yaml(TASKS / f"{name}.yaml")
    for task in ts.tasks:
        assert task.config.init_range == 0.5 and task.config.init == "random"
        kin = task.assembly.kinematics()
        home = np.asarray(task.assembly.home)
        task.reset(seed=1)
        result = solve_ik(kin, task.target, home, tol=1e-4)
        assert result.success, task.name
        assert np.max(np.abs(result.q - home)) < 1.5, task.name
