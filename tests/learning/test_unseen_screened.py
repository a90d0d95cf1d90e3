"""The unseen rule ``screened``: the sub-policies that, held alone, reach the run's own
tasks (screen_subpolicies), the first of them, the next whenever the end effector stops
closing on the target (screened_choice); one reading (with_rule) for evaluate and
control."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from modrobot.cli import main
from modrobot.errors import LearningError
from modrobot.learning.mlsh.numpy_policy import STUCK_MM, STUCK_RATE, UNSEEN, screened_choice
from modrobot.learning.results import report
from modrobot.learning.results.report import (
    SCREEN_MM,
    Screening,
    evaluate_run,
    load_run_numpy,
    screen_subpolicies,
    taskset_of,
)
from tests.conftest import EXAMPLES

UNIVERSAL = EXAMPLES / "pretrained_universal"
TASKS = EXAMPLES / "tasks"


def test_screened_choice_switches_only_when_the_end_effector_stops_closing_in() -> None:
    """Order (0, 3): the first step takes 0; a row far away and at rest, or moving away,
    takes the next in the order (cyclically); closing fast enough, or within STUCK_MM,
    keeps its sub-policy; a sub-policy outside the order goes back to the first."""
    order = (0, 3)
    e = np.array(
        [
            [0.010, 0.0, 0.0],  # 10 mm away, at rest: 0 -> 3
            [0.010, 0.0, 0.0],  # at rest under 3: back to 0
            [0.010, 0.0, 0.0],  # closing at 2 x STUCK_RATE: keeps 3
            [0.010, 0.0, 0.0],  # closing at half STUCK_RATE: 3 -> 0
            [0.010, 0.0, 0.0],  # moving away: 0 -> 3
            [0.0005, 0.0, 0.0],  # within STUCK_MM, at rest: keeps 3
            [0.010, 0.0, 0.0],  # closing, under 2 (not in the order): 0
        ]
    )
    v = np.zeros_like(e)
    v[2, 0] = -2 * STUCK_RATE * 0.010
    v[3, 0] = -0.5 * STUCK_RATE * 0.010
    v[4, 0] = 0.05
    v[6, 0] = -0.05
    previous = np.array([0, 3, 3, 3, 0, 3, 2])
    assert screened_choice(order, e, v, previous, 5).tolist() == [3, 0, 3, 0, 3, 3, 0]
    assert screened_choice(order, e, v, previous, 0).tolist() == [0] * 7
    assert screened_choice((2,), e, v, previous, 5).tolist() == [2] * 7  # one: held
    assert STUCK_MM == 1.0


def test_with_unseen_screened_needs_its_sub_policies() -> None:
    """screened without sub-policies, or with one the run lacks, is one error; the order
    is part of the fingerprint; first is as before; a near name is suggested."""
    cfg, policy, _ = load_run_numpy(UNIVERSAL)
    layout = taskset_of(cfg).layout
    with pytest.raises(LearningError, match="expected sub-policies among 0 to 3"):
        policy.with_unseen("screened", layout)
    with pytest.raises(LearningError, match=r"got \[4\]"):
        policy.with_unseen("screened", layout, screened=[4])
    with pytest.raises(LearningError, match="did you mean 'screened'"):
        policy.with_unseen("screen", layout)
    a = policy.with_unseen("screened", layout, screened=[0, 3])
    b = policy.with_unseen("screened", layout, screened=[0, 2, 3])
    assert a.driver("never trained") == UNSEEN and a.screened == (0, 3)
    assert len({a.fingerprint(), b.fingerprint(), policy.fingerprint()}) == 3
    assert a.with_unseen("first", layout).fingerprint() == policy.fingerprint()


def test_screening_keeps_the_sub_policies_that_reach_the_own_tasks() -> None:
    """The universal run (seed 0), one episode per own task: the order is exactly the
    sub-policies whose worst own task is within SCREEN_MM; sub-policy 0 reaches every own
    task, sub-policy 1 drives some SCARA more than 10 cm away (so it is left out)."""
    cfg, policy, _ = load_run_numpy(UNIVERSAL)
    screening = screen_subpolicies(policy, taskset_of(cfg), episodes=1)
    assert len(screening.worst_mm) == policy.k
    assert screening.order == tuple(k for k, mm in enumerate(screening.worst_mm) if mm <= SCREEN_MM)
    assert 0 in screening.order and screening.worst_mm[0] <= SCREEN_MM
    assert 1 not in screening.order and screening.worst_mm[1] > 100.0


def fake_screening(monkeypatch: pytest.MonkeyPatch, order: tuple[int, ...] = (0, 3)) -> list[str]:
    """screen_subpolicies replaced by a fixed answer (the real one costs seconds); the
    names of the task sets it was asked about."""
    asked: list[str] = []

    def screen(policy: object, own: object, **_: object) -> Screening:
        asked.append(type(own).__name__)
        return Screening(order, (0.1, 500.0, 30.0, 0.5))

    monkeypatch.setattr(report, "screen_subpolicies", screen)
    report._SCREENINGS.clear()
    return asked


def test_evaluate_names_the_rule_and_its_screening(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """evaluate_run(unseen="screened") on arm_6dof: every task acts by the rule (named in
    results.json), which lists the screening; a second evaluation of the same run reuses
    it; every target within 1 mm (2 episodes each)."""
    asked = fake_screening(monkeypatch)
    for out in ("a", "b"):
        data = evaluate_run(
            UNIVERSAL,
            episodes=2,
            tasks=TASKS / "arm_6dof.yaml",
            plots=False,
            out_dir=tmp_path / out,
            unseen="screened",
        )["json"]
    assert asked == ["TaskSet"]  # once for both
    assert {t["master"] for t in data["tasks"]} == {"screened"}
    assert data["screened"]["order"] == [0, 3]
    assert data["screened"]["within_mm"] == SCREEN_MM
    worst = max(t["distance_mm_mean"] for t in data["tasks"])
    assert worst <= 1.0, f"worst target {worst:.3f} mm"


def test_no_screening_where_every_task_has_a_master(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """examples/pretrained's own four tasks all have a master: screened acts on none of
    them, so nothing is screened and results.json has no screening."""
    asked = fake_screening(monkeypatch)
    data = evaluate_run(
        EXAMPLES / "pretrained", episodes=1, plots=False, out_dir=tmp_path / "p", unseen="screened"
    )["json"]
    assert asked == [] and "screened" not in data
    assert all(t["master"] != "screened" for t in data["tasks"])


def test_control_takes_the_screened_rule(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """control --unseen screened acts by the rule (named in its JSON), screening once."""
    asked = fake_screening(monkeypatch)
    spec, target = str(EXAMPLES / "arm_6dof.yaml"), ["0.2166", "0.0059", "1.1198"]
    args = ["control", str(UNIVERSAL), spec, "--target", *target, "--steps", "20", "--json"]
    assert main([*args, "--unseen", "screened"]) == 0
    out = capsys.readouterr().out
    assert json.loads(out[: out.rindex("}") + 1])["master"] == "screened"
    assert asked == ["TaskSet"]
