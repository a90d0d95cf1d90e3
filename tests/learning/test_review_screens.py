"""Review checks of the screened evaluations and the unseen rule screened: a screen
never hides an evaluation that would stop the run (under the stopping distance, or at
the rows' rounding), and screened on a flat policy acts on nothing (as every rule
does)."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from types import SimpleNamespace

import pytest

from modrobot.errors import LearningError
from modrobot.learning.mlsh.trainer import Trainer, _eval_fields
from modrobot.learning.results.report import load_run_numpy, taskset_of, with_rule
from tests.conftest import EXAMPLES
from tests.learning.test_trainer import tiny_config


def test_a_screen_under_the_stopping_distance_is_refused() -> None:
    """A screen at 1 mm leaves out an evaluation whose worst task is 1.5 mm on average
    (one episode beyond eval_episodes x 1 mm), which stop_at_mm 2 would stop at: the
    config is refused, naming both settings; a screen at or beyond the stop is taken."""
    with pytest.raises(LearningError, match=r"eval_screen_mm: expected 0 or at least stop_at_mm"):
        tiny_config(stop_at_mm=2.0, eval_screen_mm=1.0)
    assert tiny_config(stop_at_mm=2.0, eval_screen_mm=2.0).eval_screen_mm == 2.0
    assert tiny_config(stop_at_mm=0.1, eval_screen_mm=1.0).stop_at_mm == 0.1
    assert tiny_config(stop_at_mm=2.0, eval_screen_mm=0.0).stop_at_mm == 2.0


def test_screened_on_a_flat_policy_acts_on_nothing() -> None:
    """A policy of one sub-policy (flat PPO) has no master and no rule to act by: the rule
    screened, like first and ik, acts on none of its tasks and screens nothing, instead of
    asking for sub-policies to try."""
    cfg, policy, _ = load_run_numpy(EXAMPLES / "pretrained_universal")
    flat = dataclasses.replace(policy, k=1, masters={}, shared=None)
    tasks = taskset_of(cfg)
    acting, screening = with_rule(flat, "screened", tasks, cfg)
    assert screening is None
    assert all(acting.driver(name) is None for name in tasks.task_names)


def test_a_screen_keeps_an_evaluation_within_the_distance_as_its_row_rounds(
    tmp_path: Path,
) -> None:
    """A row's distance is rounded to 4 decimals, and the run stops on the row: a task
    whose one episode of four ended at 4.00016 mm and the others at 0 reads 1.0 mm, which
    stop_at_mm 1 stops at, so a screen at 1 mm must keep it; one at 4.0004 mm (1.0001 mm)
    it leaves out."""
    cfg = tiny_config(eval_episodes=4, eval_screen_mm=1.0, stop_at_mm=1.0)
    trainer = Trainer(cfg, tmp_path / "run", progress=False)
    name = trainer.task_names[0]
    full = object()
    trainer._evaluator = SimpleNamespace(run=lambda acting, seed: full)  # type: ignore[assignment]
    for first, kept in ((4.00016, True), (4.0004, False)):
        row = SimpleNamespace(worst_mm=(first + 0.0 + 0.0 + 0.0) / 4, mean_mm=0.0)
        reads: dict[str, object] = {}
        _eval_fields(reads, row)  # type: ignore[arg-type]
        assert (float(reads["eval_worst_mm"]) <= cfg.stop_at_mm) == kept  # type: ignore[arg-type]
        screen = SimpleNamespace(per_task_mm=lambda first=first: {name: first})
        trainer._screens[name] = SimpleNamespace(run=lambda acting, seed, s=screen: s)  # type: ignore[assignment]
        got = trainer._run_evaluation(None, screen=True)  # type: ignore[arg-type]
        assert (got is full) == kept
