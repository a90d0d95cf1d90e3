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


ACTING = SimpleNamespace(macro=5)
"""A stand-in for the acting policy (the fake evaluations read its macro steps only)."""


def _fake_evaluations(trainer: Trainer) -> object:
    """Give ``trainer`` a fake full evaluation (returned) and fake evaluations of every
    task but one, each of whose results holds its tasks' names only."""
    names = trainer.task_names
    full = object()
    trainer._evaluator = SimpleNamespace(  # type: ignore[assignment]
        names=names, run=lambda acting, seed: full
    )
    for name in names:
        rest = SimpleNamespace(episodes={t: [f"{t} of the others"] for t in names if t != name})
        trainer._others[name] = SimpleNamespace(run=lambda acting, seed, r=rest: r)  # type: ignore[assignment]
    return full


def _screened(trainer: Trainer, name: str, stages: dict[tuple[int, int], list[float]]) -> list:
    """Give ``trainer`` screens of task ``name``: by (first, end) episode, the final
    distances [mm] of those episodes. Returns the list the screens' runs are recorded
    in (by their first episode) and, after it, the episodes they gave."""
    ran: list = []
    for (a, b), mm in stages.items():
        episodes = [SimpleNamespace(final_distance=d / 1000, stage=a) for d in mm]
        assert len(episodes) == b - a

        def run(acting: object, seed: int, a: int = a, eps: list = episodes) -> object:
            ran.append(a)
            return SimpleNamespace(episodes={name: eps})

        trainer._screens[(name, a, b)] = SimpleNamespace(run=run)  # type: ignore[assignment]
    return ran


def _taken_from_the_screen(got: object, trainer: Trainer, name: str, distances: list) -> bool:
    """Whether ``got`` is an evaluation of every task: ``name``'s episodes the screens'
    (at ``distances`` [mm], in order), the others' those of the evaluation of the other
    tasks (:func:`_fake_evaluations`)."""
    episodes = getattr(got, "episodes", None)
    if not isinstance(episodes, dict) or list(episodes) != trainer.task_names:
        return False
    own = [1000 * e.final_distance for e in episodes[name]]
    return own == pytest.approx(distances, rel=1e-12) and all(
        episodes[t] == [f"{t} of the others"] for t in trainer.task_names if t != name
    )


def test_a_screen_keeps_an_evaluation_within_the_distance_as_its_row_rounds(
    tmp_path: Path,
) -> None:
    """A row's distance is rounded to 4 decimals, and the run stops on the row: a task
    that ended 1.00004 mm away on average reads 1.0 mm, which stop_at_mm 1 stops at, so
    a screen at 1 mm must keep it; one at 1.0001 mm it leaves out."""
    cfg = tiny_config(eval_episodes=4, eval_screen_mm=1.0, stop_at_mm=1.0)
    trainer = Trainer(cfg, tmp_path / "run", progress=False)
    name = trainer.task_names[0]
    _fake_evaluations(trainer)
    for mm, kept in ((1.00004, True), (1.0001, False)):
        row = SimpleNamespace(worst_mm=mm, mean_mm=0.0)
        reads: dict[str, object] = {}
        _eval_fields(reads, row)  # type: ignore[arg-type]
        assert (float(reads["eval_worst_mm"]) <= cfg.stop_at_mm) == kept  # type: ignore[arg-type]
        ran = _screened(trainer, name, {(0, 1): [mm], (1, 4): [mm] * 3})
        got = trainer._run_evaluation(ACTING, screen=True)  # type: ignore[arg-type]
        assert ran == [0, 1]  # the first episode, then the others
        assert _taken_from_the_screen(got, trainer, name, [mm] * 4) == kept
        assert (got is None) == (not kept)


def test_a_task_whose_first_episode_passes_but_not_its_mean_is_screened_out(
    tmp_path: Path,
) -> None:
    """At 1 mm over 4 episodes, a first episode at 2 mm (within 4 x 1 mm) lets the
    screen run the task's others; a mean of 1.5 mm leaves the evaluation out, 0.9 mm
    keeps it: the evaluation of the other tasks then runs, and the screened task's
    episodes are the screen's."""
    trainer = Trainer(tiny_config(eval_episodes=4, eval_screen_mm=1.0), tmp_path / "run")
    name = trainer.task_names[0]
    _fake_evaluations(trainer)
    for mean, kept in ((1.5, False), (0.9, True)):
        rest = [(4 * mean - 2.0) / 3] * 3
        ran = _screened(trainer, name, {(0, 1): [2.0], (1, 4): rest})
        got = trainer._run_evaluation(ACTING, screen=True)  # type: ignore[arg-type]
        assert ran == [0, 1] and _taken_from_the_screen(got, trainer, name, [2.0, *rest]) == kept
    ran = _screened(trainer, name, {(0, 1): [4.1], (1, 4): [0.0] * 3})  # beyond 4 mm: out
    assert trainer._run_evaluation(ACTING, screen=True) is None  # type: ignore[arg-type]
    assert ran == [0]


def test_after_an_evaluation_within_the_distance_nothing_screens(
    tmp_path: Path,
) -> None:
    """Once the last evaluation was within the distance, the full evaluation runs with
    no screen; after one beyond it, the farthest task is screened (its first episode,
    then the others) and the evaluation of the other tasks completes it."""
    trainer = Trainer(tiny_config(eval_episodes=4, eval_screen_mm=1.0), tmp_path / "run")
    names = trainer.task_names
    full = _fake_evaluations(trainer)
    for last, screened in ((0.8, []), (1.2, [0, 1])):
        per_task = dict.fromkeys(names, 0.1) | {names[-1]: last}  # the last task the farthest
        trainer.last_eval = SimpleNamespace(per_task_mm=lambda p=per_task: p)  # type: ignore[assignment]
        ran = _screened(trainer, names[-1], {(0, 1): [2.0], (1, 4): [0.5] * 3})
        got = trainer._run_evaluation(ACTING, screen=True)  # type: ignore[arg-type]
        assert ran == screened
        assert (got is full) == (not screened)
        taken = _taken_from_the_screen(got, trainer, names[-1], [2.0, 0.5, 0.5, 0.5])
        assert taken == bool(screened)


def test_a_screen_in_two_slices_starts_with_two_episodes(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Acting compiled on 2 cores, two episodes run side by side in the time of one: the
    screen starts with the task's first two, which must sum to within 4 x 1 mm (a pair
    at 2.0 and 2.1 mm leaves the evaluation out at once), then takes the other two."""
    from modrobot.learning.mlsh import trainer as trainer_module

    monkeypatch.setattr(trainer_module, "physics_threads", lambda: 2)
    cfg = tiny_config(eval_episodes=4, eval_screen_mm=1.0, compiled_policy=True, overlap_eval=False)
    trainer = Trainer(cfg, tmp_path / "run", progress=False)
    name = trainer.task_names[0]
    _fake_evaluations(trainer)
    ran = _screened(trainer, name, {(0, 2): [2.0, 2.1], (2, 4): [0.0, 0.0]})
    assert trainer._run_evaluation(ACTING, screen=True) is None  # type: ignore[arg-type]
    assert ran == [0]
    ran = _screened(trainer, name, {(0, 2): [1.5, 1.4], (2, 4): [0.5, 0.4]})
    got = trainer._run_evaluation(ACTING, screen=True)  # type: ignore[arg-type]
    assert ran == [0, 2] and _taken_from_the_screen(got, trainer, name, [1.5, 1.4, 0.5, 0.4])
    ran = _screened(trainer, name, {(0, 2): [1.5, 1.4], (2, 4): [0.6, 0.6]})  # mean 1.025
    assert trainer._run_evaluation(ACTING, screen=True) is None  # type: ignore[arg-type]
    assert ran == [0, 2]


def test_a_screen_of_one_task_starts_with_its_first_episode(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A run of one task, on 2 cores acting compiled: its screen starts with its first
    episode still (its last stage is the whole evaluation, which is kept whatever it
    holds), so the rows are those of a screen by one episode."""
    from modrobot.learning.mlsh import trainer as trainer_module

    monkeypatch.setattr(trainer_module, "physics_threads", lambda: 2)
    cfg = tiny_config(eval_episodes=4, eval_screen_mm=1.0, compiled_policy=True, overlap_eval=False)
    trainer = Trainer(cfg, tmp_path / "run", progress=False)
    trainer.task_names = trainer.task_names[:1]
    name = trainer.task_names[0]
    _fake_evaluations(trainer)
    ran = _screened(trainer, name, {(0, 1): [4.1], (1, 4): [0.0] * 3})
    assert trainer._run_evaluation(ACTING, screen=True) is None  # type: ignore[arg-type]
    assert ran == [0]
    ran = _screened(trainer, name, {(0, 1): [2.0], (1, 4): [3.0] * 3})
    got = trainer._run_evaluation(ACTING, screen=True)  # type: ignore[arg-type]
    assert ran == [0, 1]
    assert [1000 * e.final_distance for e in got.episodes[name]] == pytest.approx([2.0, *[3.0] * 3])
