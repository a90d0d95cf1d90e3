"""Review check of task entries with their own perturbation: the task set's fingerprint,
which a resume compares, does not read any task's perturbation."""

from __future__ import annotations

from pathlib import Path

import pytest

from modrobot.learning.envs.taskset import TaskSet
from tests.learning.test_perturb_per_task import ROBOT, TARGET, task_file


@pytest.mark.xfail(
    strict=True,
    reason="TaskSet.fingerprint reads no perturbation (the set's neither); adding it "
    "changes the recorded hash of every perturbed run, whose resume would be refused",
)
def test_the_fingerprint_tells_a_perturbed_entry_from_a_nominal_one(tmp_path: Path) -> None:
    """The same task nominal and under the default model are different task sets: a
    resume given a config whose task file perturbs an entry the run's did not must see
    the change (``modrobot train CONFIG --resume RUN``)."""
    entry = f"{{name: a, robot: {ROBOT}, target: {TARGET}"
    for sub in ("n", "p"):
        (tmp_path / sub).mkdir()
    nominal = TaskSet.from_yaml(task_file(tmp_path / "n", [entry + "}"]))
    perturbed = TaskSet.from_yaml(task_file(tmp_path / "p", [entry + ", perturbation: true}"]))
    assert nominal.tasks[0].perturbation != perturbed.tasks[0].perturbation
    assert nominal.fingerprint() != perturbed.fingerprint()
