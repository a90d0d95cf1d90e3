"""Review checks of the screened evaluations and the unseen rule screened: a screen
never hides an evaluation that would stop the run, and screened on a flat policy acts
on nothing (as every rule does)."""

from __future__ import annotations

import dataclasses

import pytest

from modrobot.errors import LearningError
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
