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
    that ended 1.00004 mm away on average reads 1.0 mm, which stop_at_mm 1 stops at, so
    a screen at 1 mm must keep it; one at 1.0001 mm it leaves out."""
    cfg = tiny_config(eval_episodes=4, eval_screen_mm=1.0, stop_at_mm=1.0)
    trainer = Trainer(cfg, tmp_path / "run", progress=False)
    name = trainer.task_names[0]
    full = object()
    trainer._evaluator = SimpleNamespace(run=lambda acting, seed: full)  # type: ignore[assignment]
    for first, kept in ((1.00004, True), (1.0001, False)):
        row = SimpleNamespace(worst_mm=first, mean_mm=0.0)
        reads: dict[str, object] = {}
        _eval_fields(reads, row)  # type: ignore[arg-type]
        assert (float(reads["eval_worst_mm"]) <= cfg.stop_at_mm) == kept  # type: ignore[arg-type]
        screen = SimpleNamespace(per_task_mm=lambda first=first: {name: first})
        for episodes in (1, 4):  # its first episode, then all
            fake = SimpleNamespace(run=lambda acting, seed, s=screen: s)
            trainer._screens[(name, episodes)] = fake  # type: ignore[assignment]
        got = trainer._run_evaluation(None, screen=True)  # type: ignore[arg-type]
        assert (got is full) == kept


def _screened(trainer: Trainer, name: str, means: dict[int, float]) -> list[int]:
    """Give ``trainer`` screens of task ``name`` whose runs read ``means`` (by episodes)
    and a full evaluation; returns the list the screens' runs are recorded in."""
    ran: list[int] = []
    for episodes, mm in means.items():

        def run(acting: object, seed: int, episodes: int = episodes, mm: float = mm) -> object:
            ran.append(episodes)
            return SimpleNamespace(per_task_mm=lambda: {name: mm})

        trainer._screens[(name, episodes)] = SimpleNamespace(run=run)  # type: ignore[assignment]
    return ran


def test_a_task_whose_first_episode_passes_but_not_its_mean_is_screened_out(
    tmp_path: Path,
) -> None:
    """At 1 mm over 4 episodes, a first episode at 2 mm (within 4 x 1 mm) lets the
    screen run all the task's episodes; a mean of 1.5 mm leaves the evaluation out, 0.9
    mm keeps it (the full evaluation then runs)."""
    trainer = Trainer(tiny_config(eval_episodes=4, eval_screen_mm=1.0), tmp_path / "run")
    name = trainer.task_names[0]
    full = object()
    trainer._evaluator = SimpleNamespace(run=lambda acting, seed: full)  # type: ignore[assignment]
    for mean, kept in ((1.5, False), (0.9, True)):
        ran = _screened(trainer, name, {1: 2.0, 4: mean})
        got = trainer._run_evaluation(None, screen=True)  # type: ignore[arg-type]
        assert ran == [1, 4] and (got is full) == kept
    ran = _screened(trainer, name, {1: 4.1, 4: 0.0})  # beyond 4 mm: out at once
    assert trainer._run_evaluation(None, screen=True) is None  # type: ignore[arg-type]
    assert ran == [1]


def test_after_an_evaluation_within_the_distance_the_first_episode_screens_alone(
    tmp_path: Path,
) -> None:
    """Once the last evaluation was within the distance, the screen reads the farthest
    task's first episode only, and the full evaluation follows."""
    trainer = Trainer(tiny_config(eval_episodes=4, eval_screen_mm=1.0), tmp_path / "run")
    names = trainer.task_names
    full = object()
    trainer._evaluator = SimpleNamespace(run=lambda acting, seed: full)  # type: ignore[assignment]
    for last, screened in ((0.8, [1]), (1.2, [1, 4])):
        per_task = dict.fromkeys(names, 0.1) | {names[-1]: last}  # the last task the farthest
        trainer.last_eval = SimpleNamespace(per_task_mm=lambda p=per_task: p)  # type: ignore[assignment]
        ran = _screened(trainer, names[-1], {1: 2.0, 4: 0.9})
        assert trainer._run_evaluation(None, screen=True) is full  # type: ignore[arg-type]
        assert ran == screened
