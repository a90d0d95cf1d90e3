"""Evaluation beside the next rollout (overlap_eval) changes no number of a run."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import torch

from modrobot.learning.mlsh.checkpoint import load_checkpoint
from modrobot.learning.mlsh.numpy_policy import NumpyPolicy
from modrobot.learning.mlsh.trainer import Trainer
from modrobot.learning.results.evaluate import EvalResult
from tests.learning.test_trainer import tiny_config


def _run(run: Path, overlap: bool) -> tuple[list[int], list[int]]:
    """Train a tiny run evaluated every iteration; the iterations collected and those
    whose episodes were collected beside an evaluation."""
    cfg = tiny_config(total_steps=200, eval_every=1, overlap_eval=overlap)
    trainer = Trainer(cfg, run, progress=False)
    collected: list[int] = []
    beside: list[int] = []
    collect, evaluate = trainer._collect, trainer._evaluate_beside_rollout

    def counted() -> dict[str, np.ndarray]:
        collected.append(trainer.iteration)
        return collect()

    def counted_eval(acting: NumpyPolicy, screen: bool) -> EvalResult | None:
        beside.append(trainer.iteration)
        return evaluate(acting, screen)

    trainer._collect = counted  # type: ignore[method-assign]
    trainer._evaluate_beside_rollout = counted_eval  # type: ignore[method-assign]
    trainer.train()
    return collected, beside


def test_overlapped_evaluation_gives_the_run_without_it(tmp_path: Path) -> None:
    """Every iteration evaluated (3 iterations a period: prefetches within a period,
    none across), the same metrics, weights and optimizer moments to the bit."""
    assert _run(tmp_path / "plain", False) == (list(range(10)), [])
    collected, beside = _run(tmp_path / "over", True)
    assert sorted(collected) == list(range(10))  # each iteration collected once
    assert beside == [1, 2, 4, 5, 7, 8]  # not before a new period (3, 6, 9), nor at the end
    rows = [(tmp_path / r / "metrics.csv").read_text().splitlines() for r in ("plain", "over")]
    header = rows[0][0].split(",")
    keep = [i for i, k in enumerate(header) if k not in ("wall_s", "steps_per_s")]
    assert len(rows[0]) == len(rows[1]) == 11
    for a, b in zip(rows[0], rows[1], strict=True):
        assert [a.split(",")[i] for i in keep] == [b.split(",")[i] for i in keep]
    plain: dict[str, Any] = load_checkpoint(tmp_path / "plain" / "checkpoint.pt")
    over: dict[str, Any] = load_checkpoint(tmp_path / "over" / "checkpoint.pt")
    for part in ("subs", "critic"):
        for key, value in plain["policy"][part].items():
            assert torch.equal(value, over["policy"][part][key]), (part, key)
    for i, st in plain["sub_opt"]["state"].items():
        assert torch.equal(st["exp_avg_sq"], over["sub_opt"]["state"][i]["exp_avg_sq"])


def test_a_run_from_before_the_setting_resumes_with_no_recorded_change(tmp_path: Path) -> None:
    """A checkpoint whose config has no overlap_eval (older runs) resumes; the setting
    counts as its default there, so only real changes are recorded."""
    from modrobot.learning.mlsh.checkpoint import save_checkpoint

    run = tmp_path / "run"
    Trainer(tiny_config(total_steps=40), run, progress=False).train()
    state = load_checkpoint(run / "checkpoint.pt")
    del state["config"]["overlap_eval"]
    save_checkpoint(run / "checkpoint.pt", state)
    resumed = Trainer(tiny_config(total_steps=80), run, resume=True, progress=False)
    assert resumed.resumes[-1]["changed"] == {"total_steps": [40, 80]}
    off = Trainer(tiny_config(total_steps=80, overlap_eval=False), run, resume=True)
    assert off.resumes[-1]["changed"]["overlap_eval"] == [True, False]
