"""Fine-tuning a nominal run under the perturbation model (docs/learning.md, "The reality
gap"): the robust task set is the mixed one perturbed, and ``modrobot adapt RUN --tasks
examples/tasks/mixed_train_robust.yaml --fine-tune`` starts from the run."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml

from modrobot.cli import main
from modrobot.learning.envs.perturb import Perturbation
from modrobot.learning.envs.taskset import TaskSet
from tests.conftest import EXAMPLES

ROBUST_TASKS = EXAMPLES / "tasks" / "mixed_train_robust.yaml"


def test_robust_tasks_are_the_mixed_tasks_under_the_default_model() -> None:
    """mixed_train_robust.yaml is mixed_train.yaml with ``perturbation: true`` (the
    default model, every part on) and nothing else changed."""
    plain = yaml.safe_load((EXAMPLES / "tasks" / "mixed_train.yaml").read_text())
    robust = yaml.safe_load(ROBUST_TASKS.read_text())
    assert robust.pop("perturbation") is True
    assert robust.pop("name") == "mixed_train_robust"
    plain.pop("name")
    assert robust == plain
    tasks = TaskSet.from_yaml(ROBUST_TASKS)
    assert {t.perturbation for t in tasks.tasks} == {Perturbation()}
    assert len(tasks.tasks) == 20


def test_fine_tune_under_the_model_starts_from_the_run(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """One iteration of ``adapt --fine-tune`` from the universal run on the perturbed
    tasks: its sub-policies and normalizer load (same observation and action sizes), and
    its first perturbed evaluation ends near the targets (6 mm on the mean over tasks
    here; a fresh policy after the same iteration: 351 mm)."""
    out = tmp_path / "robust"
    code = main(
        [
            "adapt",
            str(EXAMPLES / "pretrained_universal"),
            "--tasks",
            str(ROBUST_TASKS),
            "--fine-tune",
            "--steps",
            "1600",
            "--out",
            str(out),
            "--quiet",
        ]
    )
    assert code == 0
    capsys.readouterr()
    summary = json.loads((out / "summary.json").read_text())
    assert summary["env_steps"] == 1600
    assert summary["final"]["mean_mm"] < 30.0
