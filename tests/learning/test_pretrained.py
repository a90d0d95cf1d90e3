"""The pretrained run in examples/pretrained reproduces the results table in seconds."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from modrobot.cli import main
from tests.conftest import EXAMPLES

PRETRAINED = EXAMPLES / "pretrained"


def test_pretrained_run_is_small() -> None:
    """The pretrained run folder stays under 2 MB."""
    size = sum(p.stat().st_size for p in PRETRAINED.rglob("*") if p.is_file())
    assert size <= 2 * 1024 * 1024


def test_pretrained_policy_reaches_every_paper_task(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Evaluated from random joint states, the pretrained hierarchy ends within 1 mm of
    every paper target (the paper: 33.69 to 60.07 mm)."""
    code = main(
        [
            "evaluate",
            str(PRETRAINED),
            "--episodes",
            "3",
            "--out",
            str(tmp_path),
            "--json",
            "--no-plots",
        ]
    )
    assert code == 0
    out = capsys.readouterr()
    assert "warning" not in out.err  # the run's fingerprint and task files match the tasks
    data = json.loads(out.out)
    assert data["algorithm"] == "mlsh"
    for task in data["tasks"]:
        assert task["distance_mm_max"] <= 1.0, task
        assert task["distance_mm_mean"] < task["reference"]["paper_sim_mm"] / 30
    assert (tmp_path / "results.md").is_file()
