"""The unseen rule reaches only the tasks no master acts on, and the perturbation
model's components parse as one error or one model."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from modrobot.errors import LearningError
from modrobot.learning.envs.perturb import Perturbation
from modrobot.learning.results.evaluate import Evaluator
from modrobot.learning.results.report import evaluate_run, load_run_numpy, taskset_of
from modrobot.learning.results.transfer import masters_for
from tests.conftest import EXAMPLES

UNIVERSAL = EXAMPLES / "pretrained_universal"


def test_ik_rule_leaves_tasks_with_a_master_alone() -> None:
    """Every task with a master: the rule ``ik`` is never asked, so actions that are not
    linear increments (``action_mode: absolute``, which the rule cannot read) evaluate
    as under ``first``, step for step."""
    cfg, policy, _ = load_run_numpy(UNIVERSAL)
    cfg = dataclasses.replace(cfg, env={**cfg.env, "action_mode": "absolute"})
    ts = taskset_of(cfg)
    names = ts.task_names[:2]
    policy = dataclasses.replace(
        policy, masters=masters_for(policy.masters, names, next(iter(policy.masters)))
    )
    evaluator = Evaluator(ts, 1, tasks=names, threads=1)
    try:
        first = evaluator.run(policy.with_unseen("first", ts.layout), seed=3)
        ik = evaluator.run(policy.with_unseen("ik", ts.layout), seed=3)
    finally:
        evaluator.close()
    for name in names:
        a, b = first.episodes[name][0], ik.episodes[name][0]
        assert (a.ee == b.ee).all() and (a.subpolicies == b.subpolicies).all()


def test_ik_rule_without_linear_increments_is_one_error_naming_the_task() -> None:
    """A task the rule does drive, with absolute actions: one LearningError naming the
    task and the expected setting, not a broadcast or key error."""
    cfg, policy, _ = load_run_numpy(UNIVERSAL)
    cfg = dataclasses.replace(cfg, env={**cfg.env, "action_mode": "absolute"})
    ts = taskset_of(cfg)
    name = ts.task_names[0]
    policy = dataclasses.replace(policy, masters={}).with_unseen("ik", ts.layout)
    evaluator = Evaluator(ts, 1, tasks=[name], threads=1)
    try:
        with pytest.raises(LearningError, match=f"task {name}: .*action_mode: delta"):
            evaluator.run(policy, seed=3)
    finally:
        evaluator.close()


@pytest.mark.parametrize("text", ["noise,noise", "gains, latency,gains"])
def test_a_component_named_twice_is_named_once(text: str) -> None:
    """``noise,noise`` is ``noise``: no KeyError from the second mention."""
    names = [n.strip() for n in text.split(",")]
    assert Perturbation.parse(text) == Perturbation.only(*dict.fromkeys(names))
    assert Perturbation.parse(text).components == tuple(
        c for c in ("gains", "damping", "masses", "noise", "latency") if c in names
    )


def test_own_tasks_evaluated_by_ik_name_the_rule(tmp_path: Path) -> None:
    """evaluate_run on the run's own tasks with ``unseen="ik"``: results.json names what
    acted on each task (its own master, else ``ik``), as it does with ``tasks=``."""
    _, policy, _ = load_run_numpy(UNIVERSAL)
    data = evaluate_run(UNIVERSAL, episodes=1, plots=False, out_dir=tmp_path / "own", unseen="ik")[
        "json"
    ]
    masters = {t["task"]: t.get("master") for t in data["tasks"]}
    assert masters == {n: n if n in policy.masters else "ik" for n in masters}
    assert "ik" in masters.values()
