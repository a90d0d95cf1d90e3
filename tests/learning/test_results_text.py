"""`modrobot evaluate`'s terminal table: 80 columns whatever the names, every number of
results.json in it."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import pytest

from modrobot.cli import main
from modrobot.learning.results.report import results_text
from tests.conftest import EXAMPLES

PRETRAINED = EXAMPLES / "pretrained"


def _data(algorithm: str = "mlsh") -> dict:
    task = {
        "task": "3dof_O",
        "configuration": "scara_3dof",
        "dof": 3,
        "episodes": 20,
        "distance_mm_mean": 0.0117,
        "distance_mm_std": 0.0021,
        "distance_mm_max": 0.0187,
        "success_5mm": 1.0,
        "success_1mm": 0.95,
        "sequence_consistency": 0.98,
        "reference": {"paper_sim_mm": 33.69, "paper_real_mm": 31.06},
    }
    other = copy.deepcopy(task) | {"task": "4dof_H", "configuration": "scara_4dof", "dof": 4}
    other["reference"] = {}
    return {
        "algorithm": algorithm,
        "env_steps": 910_400,
        "train_wall_s": 600.7,
        "seed": 0,
        "tasks": [task, other],
    }


def test_the_table_holds_every_number_in_its_row() -> None:
    text = results_text(_data())
    rows = {line.split()[2]: line.split() for line in text.splitlines() if "dof_" in line}
    expected = ["0.012", "0.002", "0.019", "100", "%", "95", "%", "33.69", "98", "%"]
    assert rows["3dof_O"][3:] == expected
    assert rows["4dof_H"][10] == "-"  # no reference for that task
    assert "paper: the paper's simulation" in text


def test_flat_ppo_has_no_consistency_and_no_reference_no_paper_column() -> None:
    data = _data("ppo")
    for t in data["tasks"]:
        t["reference"] = {}
    text = results_text(data)
    assert "consist." not in text and "paper" not in text


@pytest.mark.parametrize("length", [3, 40, 120])
def test_long_names_are_cut_to_80_columns_with_an_ellipsis(length: int) -> None:
    data = _data()
    for t in data["tasks"]:
        t["configuration"] = "r" * length
        t["task"] = "t" * length
    data["tasks"][0]["perturbed"] = {"distance_mm_mean": 1.25}
    lines = results_text(data).splitlines()
    assert max(map(len, lines)) <= 80, lines
    assert "1.250" in "\n".join(lines)  # the perturbed column is kept
    text = "\n".join(lines)
    assert "r" * min(length, 6) in text and "t" * min(length, 6) in text
    assert ("r" * length in text) == (length == 3)  # a long name is cut ...
    assert ("…" in text) == (length > 3)  # ... with an ellipsis


def test_evaluate_prints_the_table_within_80_columns(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "ev"
    assert (
        main(["evaluate", str(PRETRAINED), "--no-plots", "--episodes", "2", "--out", str(out)]) == 0
    )
    printed = capsys.readouterr().out
    table = [line for line in printed.splitlines() if not line.startswith("wrote ")]
    assert max(map(len, table)) <= 80, table
    for t in json.loads((out / "results.json").read_text())["tasks"]:
        assert f"{t['distance_mm_mean']:.3f}" in printed and t["task"] in printed
    assert "paper sim [mm]" in (out / "results.md").read_text()  # the file keeps every column
