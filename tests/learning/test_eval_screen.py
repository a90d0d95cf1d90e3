"""Screened periodic evaluations (eval_screen_mm): the same run, the same evaluations
within the distance, the others left out."""

from __future__ import annotations

import csv
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import torch

from modrobot.errors import LearningError
from modrobot.learning.mlsh.checkpoint import load_checkpoint
from modrobot.learning.mlsh.numpy_policy import NumpyPolicy
from modrobot.learning.mlsh.trainer import SLICED, SLICED_WHOLE, Trainer
from modrobot.learning.results.evaluate import Evaluator
from modrobot.learning.rollout.collectors import physics_threads
from tests.learning.test_trainer import tiny_config


def _run(run: Path, **changes: Any) -> list[dict[str, str]]:
    cfg = tiny_config(total_steps=200, eval_every=1, eval_episodes=3, **changes)
    Trainer(cfg, run, progress=False).train()
    with (run / "metrics.csv").open(newline="") as f:
        return list(csv.DictReader(f))


def _learnt(run: Path) -> dict[str, Any]:
    state: dict[str, Any] = load_checkpoint(run / "checkpoint.pt")
    critic = {"critic." + k: v for k, v in state["policy"]["critic"].items()}
    return {**state["policy"]["subs"], **critic}


@pytest.mark.parametrize("compiled", [True, False], ids=["compiled", "numpy"])
@pytest.mark.parametrize("overlap", [True, False])
def test_a_screen_runs_the_full_evaluations_episodes_of_one_task(
    tmp_path: Path, overlap: bool, compiled: bool
) -> None:
    """The screen of a task is the full evaluation's episodes of it, to the bit: its
    first one, then the others; a screen that passes (the task within the distance on
    average) gives the full evaluation (the screen's episodes of that task, the other
    tasks' evaluated after it), one that fails nothing. Only an evaluation of at least
    SLICED episodes runs in slices (``overlap`` off, 2 cores), SLICED_WHOLE acting with
    the compiled means (``compiled_policy``)."""
    trainer = Trainer(
        tiny_config(eval_episodes=3, compiled_policy=compiled), tmp_path / "run", progress=False
    )
    acting = NumpyPolicy.from_hierarchy(trainer.policy, trainer._current_masters())
    acting = replace(acting, compiled=compiled)  # as the trainer acts (_evaluate_now)
    full = Evaluator(trainer._proto, 3).run(acting, seed=10_000)
    for name, eps in full.episodes.items():
        one = Evaluator(trainer._proto, 3, tasks=[name]).run(acting, seed=10_000)
        for a, b in zip(one.episodes[name], eps, strict=True):
            assert a.final_distance == b.final_distance
            assert np.array_equal(a.ee, b.ee)
    first = full.per_task_mm()[trainer.task_names[0]]  # no evaluation yet: the first task
    assert first < full.worst_mm  # another task is farther: the screen reads the first
    for screen, passes in ((first * 1.001, True), (first * 0.999, False)):
        cfg = tiny_config(
            eval_episodes=3, eval_screen_mm=screen, overlap_eval=overlap, compiled_policy=compiled
        )
        on = Trainer(cfg, tmp_path / "on")
        got = on._run_evaluation(acting, screen=True)
        assert (got is not None) == passes
        if got is not None:  # the screened task's episodes and the others', in order
            assert list(got.episodes) == list(full.episodes)
            for name, eps in full.episodes.items():
                for a, b in zip(got.episodes[name], eps, strict=True):
                    assert a.final_distance == b.final_distance
                    assert np.array_equal(a.ee, b.ee) and np.array_equal(
                        a.subpolicies, b.subpolicies
                    )
            assert list(on._others) == [trainer.task_names[0]]
        name = trainer.task_names[0]
        # 2 slices for 12 episodes and more (the full evaluation's here; 2 and more with
        # the compiled means), when nothing runs beside them, and 2 cores; the screen's
        # first stage two episodes when they run side by side
        sliced = 2 if physics_threads() >= 2 and not overlap else 0
        first = 2 if sliced and compiled else 1
        assert list(on._screens) == [(name, 0, first), (name, first, 3)]
        assert len(on._evaluator._parts) == sliced and len(trainer.task_names) * 3 >= SLICED
        least = SLICED_WHOLE if compiled else SLICED
        parts = [e for e in [*on._screens.values(), *on._others.values()] if e._parts]
        want = [e for e in [*on._screens.values(), *on._others.values()] if len(e.pairs) >= least]
        assert parts == (want if sliced else [])
        assert any(len(e.pairs) == 1 for e in on._screens.values())  # never sliced


def test_a_screened_run_learns_the_same_and_keeps_every_evaluation_within(
    tmp_path: Path,
) -> None:
    """Screened at the plain run's farthest evaluation, every evaluation is kept; just
    under its nearest, some are left out. Both: the same weights and rows, the kept
    evaluations with the plain run's numbers, the final one full."""
    plain = _run(tmp_path / "plain")
    distances = sorted(float(r["eval_worst_mm"]) for r in plain)
    assert len(distances) == 10 and distances[0] < distances[-1]
    ours = _learnt(tmp_path / "plain")
    for name, screen, all_kept in (
        ("far", distances[-1], True),
        ("near", distances[0] * 0.95, False),
    ):
        screened = _run(tmp_path / name, eval_screen_mm=screen)
        assert len(screened) == len(plain)
        kept = 0
        for a, b in zip(plain, screened, strict=True):
            for key in a:
                if key not in ("wall_s", "steps_per_s", "eval_worst_mm", "eval_mean_mm"):
                    assert a[key] == b[key], key
            if float(a["eval_worst_mm"]) <= screen:  # within: never screened out
                assert b["eval_worst_mm"] != ""
            if b["eval_worst_mm"] != "":
                kept += 1
                assert (b["eval_worst_mm"], b["eval_mean_mm"]) == (
                    a["eval_worst_mm"],
                    a["eval_mean_mm"],
                )
        assert screened[-1]["eval_worst_mm"] == plain[-1]["eval_worst_mm"]  # the final: full
        assert kept == len(plain) if all_kept else 1 <= kept < len(plain), (name, kept)
        theirs = _learnt(tmp_path / name)
        for key, value in ours.items():
            assert torch.equal(value, theirs[key]), (name, key)


def test_a_screen_no_run_can_pass_leaves_only_the_final_evaluation(tmp_path: Path) -> None:
    rows = _run(tmp_path / "run", eval_screen_mm=1e-9)
    assert [r["eval_worst_mm"] != "" for r in rows] == [False] * 9 + [True]
    assert (tmp_path / "run" / "best.pt").is_file()  # the final evaluation's


def test_a_negative_screen_distance_is_refused() -> None:
    with pytest.raises(LearningError, match="eval_screen_mm: expected a distance >= 0"):
        tiny_config(eval_screen_mm=-1.0)


def test_a_run_from_before_the_setting_resumes_and_may_screen(tmp_path: Path) -> None:
    """A checkpoint whose config has no eval_screen_mm resumes unscreened with no
    recorded change; the screen may be turned on at a resume (it changes nothing
    learnt), and the change is recorded."""
    from modrobot.learning.mlsh.checkpoint import save_checkpoint

    run = tmp_path / "run"
    Trainer(tiny_config(total_steps=40), run, progress=False).train()
    state = load_checkpoint(run / "checkpoint.pt")
    del state["config"]["eval_screen_mm"]
    save_checkpoint(run / "checkpoint.pt", state)
    resumed = Trainer(tiny_config(total_steps=80), run, resume=True, progress=False)
    assert resumed.resumes[-1]["changed"] == {"total_steps": [40, 80]}
    on = Trainer(tiny_config(total_steps=80, eval_screen_mm=1.0), run, resume=True)
    assert on.resumes[-1]["changed"]["eval_screen_mm"] == [0.0, 1.0]


@pytest.mark.parametrize("slices", [2, 3])
def test_an_evaluation_in_slices_has_the_episodes_of_one_batch(tmp_path: Path, slices: int) -> None:
    """Episodes stepped in parts on threads of their own (``slices``: the parts cut
    through a task's episodes too) are those of one batch, to the bit, in the same
    order; recorded joint positions too."""
    trainer = Trainer(tiny_config(eval_episodes=3), tmp_path / "run", progress=False)
    acting = NumpyPolicy.from_hierarchy(trainer.policy, trainer._current_masters())
    name = trainer.task_names[-1]
    for tasks, record in ((None, 0), ([name], 1)):
        whole = Evaluator(trainer._proto, 3, tasks=tasks, record=record)
        parts = Evaluator(trainer._proto, 3, tasks=tasks, record=record, slices=slices)
        assert len(parts._parts) == slices
        want, got = whole.run(acting, seed=7), parts.run(acting, seed=7)
        whole.close()
        parts.close()
        assert list(got.episodes) == list(want.episodes)
        for task, episodes in want.episodes.items():
            assert len(got.episodes[task]) == len(episodes) == 3
            for a, b in zip(got.episodes[task], episodes, strict=True):
                assert np.array_equal(a.ee, b.ee) and np.array_equal(a.subpolicies, b.subpolicies)
                assert a.final_distance == b.final_distance
                assert (a.q is None) == (b.q is None)
                if b.q is not None:
                    assert np.array_equal(a.q, b.q)
        assert sum(e.q is not None for eps in got.episodes.values() for e in eps) == (
            record * len(got.episodes)
        )


def test_a_run_acting_compiled_is_evaluated_as_it_acts(tmp_path: Path) -> None:
    """A run trained with compiled_policy evaluates with the compiled means (its
    evaluation is that of the compiled NumPy policy, to the bit), and loading it for
    ``modrobot evaluate`` gives the compiled policy; a run acting in NumPy loads NumPy's."""

    from modrobot.learning.mlsh.train_config import TrainConfig
    from modrobot.learning.results.report import load_run_numpy
    from tests.conftest import EXAMPLES

    joint = TrainConfig.from_yaml(EXAMPLES / "mlsh_scara_joint.yaml").to_dict()
    keep = ("tasks", "env", "sharing", "subpolicies", "compiled_policy", "obs_std_floor")
    cfg = tiny_config(**{k: joint[k] for k in keep}, total_steps=40, eval_episodes=2)
    assert cfg.compiled_policy and cfg.sharing == "joint"
    trainer = Trainer(cfg, tmp_path / "run", progress=False)
    trainer.train()
    acting = NumpyPolicy.from_hierarchy(trainer.policy, trainer._current_masters())
    evaluator = Evaluator(trainer._proto, 2)
    want = evaluator.run(replace(acting, compiled=True), seed=10_000 + cfg.seed)
    assert trainer.last_eval is not None
    assert trainer.last_eval.per_task_mm() == want.per_task_mm()
    numpy = evaluator.run(acting, seed=10_000 + cfg.seed)  # NumPy's: other last digits
    assert numpy.per_task_mm() != want.per_task_mm()
    assert numpy.per_task_mm() == pytest.approx(want.per_task_mm(), rel=1e-5)
    for name, eps in want.episodes.items():
        for a, b in zip(trainer.last_eval.episodes[name], eps, strict=True):
            assert np.array_equal(a.ee, b.ee)
    assert load_run_numpy(tmp_path / "run", "checkpoint")[1].compiled
    assert not load_run_numpy(EXAMPLES / "pretrained")[1].compiled
