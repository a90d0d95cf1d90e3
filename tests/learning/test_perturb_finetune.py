"""examples/mlsh_mixed_robust.yaml: the universal run fine-tuned under the perturbation
model, as examples/mlsh_mixed.yaml is configured, on the same tasks perturbed."""

from __future__ import annotations

import yaml

from modrobot.learning.envs.perturb import Perturbation
from modrobot.learning.envs.taskset import TaskSet
from modrobot.learning.mlsh.train_config import TrainConfig
from tests.conftest import EXAMPLES

ROBUST = EXAMPLES / "mlsh_mixed_robust.yaml"


def test_robust_config_is_the_mixed_config_fine_tuned_from_the_universal_run() -> None:
    """Only the tasks (perturbed), the start (pretrained_universal, sub-policies not
    frozen) and the budget (40,000 steps) differ from examples/mlsh_mixed.yaml."""
    mixed = TrainConfig.from_yaml(EXAMPLES / "mlsh_mixed.yaml").to_dict()
    robust = TrainConfig.from_yaml(ROBUST).to_dict()
    changed = {k for k in mixed if mixed[k] != robust[k]}
    assert changed == {"tasks", "init_from", "total_steps"}
    assert robust["init_from"] == str((EXAMPLES / "pretrained_universal").resolve())
    assert robust["total_steps"] == 40_000 and not robust["freeze_subpolicies"]


def test_robust_tasks_are_the_mixed_tasks_under_the_default_model() -> None:
    """mixed_train_robust.yaml is mixed_train.yaml with ``perturbation: true`` (the
    default model, every part on) and nothing else changed."""
    plain = yaml.safe_load((EXAMPLES / "tasks" / "mixed_train.yaml").read_text())
    robust = yaml.safe_load((EXAMPLES / "tasks" / "mixed_train_robust.yaml").read_text())
    assert robust.pop("perturbation") is True
    assert robust.pop("name") == "mixed_train_robust"
    plain.pop("name")
    assert robust == plain
    tasks = TaskSet.from_yaml(EXAMPLES / "tasks" / "mixed_train_robust.yaml")
    assert {t.perturbation for t in tasks.tasks} == {Perturbation()}
    assert len(tasks.tasks) == 20


def test_robust_config_starts_from_the_universal_run(tmp_path) -> None:
    """One iteration of the fine-tune: the universal run's sub-policies and normalizer
    load into the perturbed task set's policy (same observation and action sizes) and
    its first perturbed evaluation ends near the targets (6 mm on the mean over tasks
    here; a fresh policy after the same iteration: 351 mm)."""
    from modrobot.learning.mlsh.trainer import Trainer

    cfg = TrainConfig.from_yaml(ROBUST).with_overrides(["total_steps=1600", "eval_every=1"])
    summary = Trainer(cfg, tmp_path / "run", progress=False).train()
    assert summary["env_steps"] == 1600
    assert summary["final"]["mean_mm"] < 30.0
