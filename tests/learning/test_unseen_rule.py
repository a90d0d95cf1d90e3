"""The rule of the tasks no master acts on (NumpyPolicy.unseen): ``first`` (sub-policy 0
throughout, the default) and ``ik`` (the sub-policy nearest the damped least-squares
step), the same in evaluate and control; old runs load with ``first``."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from modrobot.cli import main
from modrobot.errors import LearningError
from modrobot.learning.mlsh.normalizer import ObsNormalizer
from modrobot.learning.mlsh.numpy_policy import UNSEEN, NumpyPolicy, ik_choice
from modrobot.learning.results.report import evaluate_run, load_run_numpy, taskset_of
from tests.conftest import EXAMPLES

UNIVERSAL = EXAMPLES / "pretrained_universal"
TASKS = EXAMPLES / "tasks"


def constant_policy(means: list[list[float]], obs_dim: int = 4) -> NumpyPolicy:
    """MLP sub-policies whose mean action is ``means[k]`` whatever the observation."""
    k, act = len(means), len(means[0])
    hidden = 3
    return NumpyPolicy(
        obs_dim=obs_dim,
        act_dim=act,
        k=k,
        macro=5,
        normalizer=ObsNormalizer(obs_dim),
        w1=np.zeros((k, obs_dim, hidden)),
        b1=np.zeros((k, hidden)),
        w2=np.zeros((k, hidden, hidden)),
        b2=np.zeros((k, hidden)),
        w3=np.zeros((k, hidden, act)),
        b3=np.array(means, dtype=np.float64),
    )


def test_ik_picks_the_sub_policy_nearest_the_least_squares_step() -> None:
    """Three constant sub-policies; the wanted action (ik_step - servo_error) / step,
    clipped to [-1, 1] and masked, decides: each row picks the nearest mean."""
    policy = constant_policy([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.5, 0.5, 5.0]])
    x = np.zeros((4, 4))
    step = np.full((4, 3), 0.05)
    ik = np.array(
        [
            [0.05, 0.0, 0.0],  # want (1, 0, 0): sub-policy 0
            [0.01, -0.2, 0.0],  # want (0.2, -1 clipped, 0): sub-policy 1
            [0.025, 0.025, 0.0],  # want (0.5, 0.5, 0); slot 2 masked: sub-policy 2
            [0.0, 0.0, 0.0],  # want 0 but the servo is 0.05 behind on joint 0: (-1, 0)
        ]
    )
    servo = np.zeros((4, 3))
    servo[3, 0] = 0.05
    mask = np.array([[1, 1, 1], [1, 1, 1], [1, 1, 0], [1, 1, 1]], dtype=np.float32)
    picks = ik_choice(policy, ik, servo, x, mask, step)
    # row 3: want (-1, 0, 0): distances 4, 2, 1.5+25 -> sub-policy 1
    assert picks.tolist() == [0, 1, 2, 1]


def test_the_rule_drives_tasks_without_a_master_only() -> None:
    """driver: a task's own master first, the rule for the others (first: None)."""
    policy = constant_policy([[1.0], [0.0]])
    policy.masters = {"own": [(np.zeros((4, 2)), np.zeros(2))] * 3}
    assert policy.driver("own") == "own"
    assert policy.driver("other") is None
    _, pretrained, _ = load_run_numpy(UNIVERSAL)
    ik = pretrained.with_unseen("ik", taskset_of(load_run_numpy(UNIVERSAL)[0]).layout)
    assert ik.driver("never trained") == UNSEEN
    assert ik.fingerprint() != pretrained.fingerprint()


def test_an_old_run_loads_with_the_first_rule_and_ik_needs_its_inputs() -> None:
    """examples/pretrained (saved before the rule existed) acts as it did: ``first``;
    ``ik`` on a run without the joint features is one error naming what is missing; an
    unknown rule names the nearest."""
    cfg, policy, _ = load_run_numpy(EXAMPLES / "pretrained")
    assert policy.unseen == "first"
    layout = taskset_of(cfg).layout
    assert policy.with_unseen("first", layout).fingerprint() == policy.fingerprint()
    with pytest.raises(LearningError, match="did you mean 'ik'"):
        policy.with_unseen("iks", layout)
    assert "ik_step" not in {f.name for f in layout.fields}  # joint_features: false
    with pytest.raises(LearningError, match="no ik_step and servo_error"):
        policy.with_unseen("ik", layout)


def test_ik_rule_reaches_unseen_arms_zero_shot(tmp_path: Path) -> None:
    """The universal run (seed 0) with ``ik`` on the held-out arms and arm_6dof: every
    robot within 1 mm (3 episodes each), the rule named in results.json."""
    for name in ("heldout_arms", "arm_6dof"):
        data = evaluate_run(
            UNIVERSAL,
            episodes=3,
            tasks=TASKS / f"{name}.yaml",
            plots=False,
            out_dir=tmp_path / name,
            unseen="ik",
        )["json"]
        assert {t["master"] for t in data["tasks"]} == {"ik"}
        worst = max(t["distance_mm_mean"] for t in data["tasks"])
        assert worst <= 1.0, f"{name}: worst robot {worst:.3f} mm"


def test_control_takes_the_same_rule(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """control --unseen ik acts by the rule (named in its JSON); an unknown rule: one
    error line, exit 2."""
    spec, target = str(EXAMPLES / "arm_6dof.yaml"), ["0.2166", "0.0059", "1.1198"]
    args = ["control", str(UNIVERSAL), spec, "--target", *target, "--steps", "20", "--json"]
    assert main([*args, "--unseen", "ik"]) == 0
    out = capsys.readouterr().out
    assert json.loads(out[: out.rindex("}") + 1])["master"] == "ik"
    assert main([*args, "--unseen", "nearest"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error:") and "first, ik" in err[0]


def test_evaluate_cli_takes_the_same_rule(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """evaluate --tasks ... --unseen ik acts by the rule on every task (named in its JSON);
    an unknown rule: one error line, exit 2."""
    args = ["evaluate", str(UNIVERSAL), "--tasks", str(TASKS / "arm_6dof.yaml")]
    args += ["--episodes", "1", "--no-plots", "--json", "--out", str(tmp_path / "ev")]
    assert main([*args, "--unseen", "ik"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert {t["master"] for t in data["tasks"]} == {"ik"}
    assert main([*args, "--unseen", "nearest"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error:") and "first, ik" in err[0]
