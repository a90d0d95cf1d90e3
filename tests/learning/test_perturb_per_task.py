"""A task entry's own ``perturbation`` (task sets mixing nominal and perturbed tasks):
parsed per entry, the set's otherwise; the batched rollouts of such a set equal the
per-environment ones to the bit."""

from __future__ import annotations

from pathlib import Path

import pytest

from modrobot.errors import LearningError
from modrobot.learning.envs.perturb import Perturbation
from modrobot.learning.envs.taskset import TaskSet
from modrobot.learning.mlsh.train_config import TrainConfig
from tests.conftest import EXAMPLES
from tests.learning.test_reach_batch import check, run_config

ROBOT = (EXAMPLES / "scara_3dof.yaml").resolve()
ROBOT4 = (EXAMPLES / "scara_4dof.yaml").resolve()
TARGET = "[0.3325683, 0.0657366, 0.3746]"
TARGET4 = "[0.3325683, 0.0657366, 0.4868]"


def task_file(tmp_path: Path, entries: list[str], head: str = "") -> Path:
    path = tmp_path / "mixed.yaml"
    body = "\n".join(f"  - {e}" for e in entries)
    path.write_text(f"{head}env: {{max_steps: 12}}\ntasks:\n{body}\n")
    return path


def test_an_entry_s_perturbation_wins_over_the_set_s(tmp_path: Path) -> None:
    """``true``: the default model; ``latency``: that part alone; a mapping: those
    settings; ``false``: nominal in a perturbed set; no key: the set's."""
    entries = [
        f"{{name: a, robot: {ROBOT}, target: {TARGET}}}",
        f"{{name: b, robot: {ROBOT}, target: {TARGET}, perturbation: true}}",
        f"{{name: c, robot: {ROBOT}, target: {TARGET}, perturbation: latency}}",
        f"{{name: d, robot: {ROBOT}, target: {TARGET}, perturbation: {{obs_noise: 0.001}}}}",
        f"{{name: e, robot: {ROBOT}, target: {TARGET}, perturbation: false}}",
    ]
    ts = TaskSet.from_yaml(task_file(tmp_path, entries))
    got = {n: t.perturbation for n, t in zip(ts.task_names, ts.tasks, strict=True)}
    assert got["a"] is None and got["e"] is None
    assert got["b"] == Perturbation()
    assert got["c"] == Perturbation.only("latency")
    assert got["d"] == Perturbation(obs_noise=0.001)
    perturbed = TaskSet.from_yaml(task_file(tmp_path, entries, "perturbation: true\n"))
    assert perturbed.tasks[0].perturbation == Perturbation()  # the set's
    assert perturbed.tasks[4].perturbation is None  # its own: false


@pytest.mark.parametrize(
    ("value", "message"),
    [("latncy", "did you mean 'latency'"), ("[1, 2]", "expected true, false, a mapping")],
)
def test_a_bad_entry_perturbation_says_where(tmp_path: Path, value: str, message: str) -> None:
    path = task_file(tmp_path, [f"{{robot: {ROBOT}, target: {TARGET}, perturbation: {value}}}"])
    with pytest.raises(LearningError, match=message) as info:
        TaskSet.from_yaml(path)
    assert "tasks[0]" in str(info.value)


def test_the_example_mixed_set_is_mixed_train_twice() -> None:
    """examples/tasks/mixed_train_mixed.yaml: mixed_train's 20 tasks (same names, robots
    and targets), nominal, then the same 20 under the default model (names ending _p)."""
    mixed = TaskSet.from_yaml(EXAMPLES / "tasks" / "mixed_train_mixed.yaml")
    plain = TaskSet.from_yaml(EXAMPLES / "tasks" / "mixed_train.yaml")
    n = len(plain.tasks)
    assert len(mixed.tasks) == 2 * n and mixed.task_names[:n] == plain.task_names
    for i, name in enumerate(plain.task_names):
        p = mixed.task_names[n + i]
        assert p.replace("_p", "", 1) == name or p == f"{name}_p", (p, name)
        assert mixed.tasks[i].perturbation is None
        assert mixed.tasks[n + i].perturbation == Perturbation()
        assert mixed.tasks[n + i].assembly.key == plain.tasks[i].assembly.key


def test_a_mixed_set_rolls_out_as_per_env(tmp_path: Path) -> None:
    """Nominal and perturbed tasks of the same robots in one set, the environments on
    both at once: the batches keep them apart (the perturbation is part of a batch's
    key), and whole rollouts equal the per-environment path's to the bit."""
    entries = [
        f"{{name: a, robot: {ROBOT}, target: {TARGET}}}",
        f"{{name: a_p, robot: {ROBOT}, target: {TARGET}, perturbation: true}}",
        f"{{name: b, robot: {ROBOT4}, target: {TARGET4}}}",
        f"{{name: b_p, robot: {ROBOT4}, target: {TARGET4}, perturbation: true}}",
    ]
    path = task_file(tmp_path, entries, "max_dof: 4\n")
    cfg = run_config(EXAMPLES / "mlsh_scara.yaml", tasks=str(path))
    check(TrainConfig.from_dict({**cfg.to_dict(), "env": {**cfg.env, "joint_features": True}}))
