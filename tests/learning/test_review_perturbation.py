"""Review checks of task entries with their own perturbation: a bad setting is the
entry's error; the task set's fingerprint, which a resume compares, does not read any
task's perturbation."""

from __future__ import annotations

from pathlib import Path

import pytest

from modrobot.errors import LearningError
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


@pytest.mark.parametrize(
    ("value", "message"),
    [
        ("{obs_noise: abc}", r"perturbation.obs_noise: expected a number >= 0 \[m\], got 'abc'"),
        ("{kp_scale: [1]}", r"perturbation.kp_scale: expected \[low, high\].*got \(1,\)"),
        ("{mass_scale: ab}", r"perturbation.mass_scale: expected \[low, high\].*got 'ab'"),
        ("{action_latency: 1.5}", r"perturbation.action_latency: expected .* >= 0, got 1.5"),
        ("{action_latency: -1}", r"perturbation.action_latency: expected .* >= 0, got -1"),
    ],
)
def test_a_bad_setting_of_an_entry_s_perturbation_says_where_and_what(
    tmp_path: Path, value: str, message: str
) -> None:
    """A mapping's setting of the wrong kind is the entry's error (its file and index,
    the setting, what was expected, what was found; the set's: its file), not a TypeError
    or a latency of 1.5 steps that fails later in the batch's buffers."""
    path = task_file(tmp_path, [f"{{robot: {ROBOT}, target: {TARGET}, perturbation: {value}}}"])
    with pytest.raises(LearningError, match=message) as info:
        TaskSet.from_yaml(path)
    assert f"{path}: tasks[0]" in str(info.value)
    path = task_file(
        tmp_path, [f"{{robot: {ROBOT}, target: {TARGET}}}"], f"perturbation: {value}\n"
    )
    with pytest.raises(LearningError, match=message) as info:
        TaskSet.from_yaml(path)  # the set's own: its file too
    assert str(info.value).startswith(f"{path}: perturbation.")
