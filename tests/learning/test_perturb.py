"""Perturbation: its components one at a time, from Python and from a command line's text."""

from __future__ import annotations

import numpy as np
import pytest

from modrobot import Assembly
from modrobot.errors import LearningError
from modrobot.learning import Perturbation, ReachTask
from modrobot.learning.envs.perturb import COMPONENTS

O_4DOF = [0.3325683, 0.0657366, 0.4868]


def test_only_keeps_the_named_components_and_turns_the_others_off() -> None:
    """only('latency') is the default latency with nominal gains, damping, masses and no
    noise; every component alone names itself, and all of them together are the default."""
    p = Perturbation.only("latency")
    assert p == Perturbation(
        kp_scale=(1.0, 1.0),
        damping_scale=(1.0, 1.0),
        mass_scale=(1.0, 1.0),
        obs_noise=0.0,
        action_latency=1,
    )
    for name in COMPONENTS:
        assert Perturbation.only(name).components == (name,)
    assert Perturbation.only(*COMPONENTS) == Perturbation()
    assert Perturbation().components == COMPONENTS
    assert Perturbation.only().components == ()


def test_parse_reads_all_or_components_joined_by_commas() -> None:
    """'all' is the default model; 'noise, gains' the two of them, in any order."""
    assert Perturbation.parse("all") == Perturbation()
    assert Perturbation.parse("noise, gains") == Perturbation.only("gains", "noise")
    assert Perturbation.parse("masses").mass_scale == (0.8, 1.2)
    assert Perturbation.parse("masses").kp_scale == (1.0, 1.0)


@pytest.mark.parametrize("text", ["latnecy", "noise,mass", ""])
def test_bad_component_names_are_clear_errors(text: str) -> None:
    """An unknown or missing component names the valid ones (and the nearest)."""
    with pytest.raises(LearningError, match="latency") as err:
        Perturbation.parse(text)
    if text == "latnecy":
        assert "did you mean 'latency'" in str(err.value)
    if text == "noise,mass":
        assert "did you mean 'masses'" in str(err.value)


def test_a_component_alone_perturbs_only_its_part(scara4: Assembly) -> None:
    """Gains alone change the servo gains and leave masses and observations exact; noise
    alone leaves the model nominal and the observations noisy."""
    nominal = ReachTask(scara4, target=O_4DOF)
    gains = ReachTask(scara4, target=O_4DOF, perturbation=Perturbation.only("gains"))
    noise = ReachTask(scara4, target=O_4DOF, perturbation=Perturbation.only("noise"))
    obs0, _ = nominal.reset(seed=3)
    gains.reset(seed=3)
    obs_noise, _ = noise.reset(seed=3)
    m0 = nominal.model
    assert not np.allclose(gains.model.actuator_gainprm[:, 0], m0.actuator_gainprm[:, 0])
    np.testing.assert_array_equal(gains.model.body_mass, m0.body_mass)
    np.testing.assert_array_equal(noise.model.actuator_gainprm, m0.actuator_gainprm)
    np.testing.assert_array_equal(noise.model.body_mass, m0.body_mass)
    assert np.abs(obs_noise - obs0).max() > 0


@pytest.mark.parametrize("target", ["random", O_4DOF], ids=["random", "fixed"])
def test_a_perturbed_episode_starts_as_its_nominal_one(scara4: Assembly, target) -> None:
    """The same seed gives the same start and target with and without the perturbation
    model (its factors are drawn after them), so nominal and perturbed evaluations compare
    the same episodes."""
    nominal = ReachTask(scara4, target=target)
    perturbed = ReachTask(scara4, target=target, perturbation=Perturbation.only("gains"))
    for seed in (0, 7, 12345):
        nominal.reset(seed=seed)
        perturbed.reset(seed=seed)
        np.testing.assert_array_equal(perturbed.q, nominal.q)
        np.testing.assert_array_equal(perturbed.target, nominal.target)


def test_evaluate_perturbed_parts_from_the_command_line(
    tmp_path, capsys: pytest.CaptureFixture[str]
) -> None:
    """evaluate --perturbed latency evaluates the same episodes as evaluate_run with
    Perturbation.only('latency') (results.json lists the part); --perturbed alone is the
    whole model; a misspelt part: one error line naming the nearest, exit 2."""
    import json

    from modrobot.cli import main
    from modrobot.learning.results.report import evaluate_run
    from tests.conftest import EXAMPLES

    run = EXAMPLES / "pretrained"
    args = ["evaluate", str(run), "--episodes", "1", "--no-plots", "--json"]

    def cli(*extra: str) -> dict:
        assert main([*args, "--out", str(tmp_path / "cli"), *extra]) == 0
        return json.loads(capsys.readouterr().out)

    latency = cli("--perturbed", "latency")
    assert latency["perturbation"] == ["latency"]
    direct = evaluate_run(
        run,
        episodes=1,
        plots=False,
        out_dir=tmp_path / "py",
        perturbed=Perturbation.only("latency"),
    )["json"]
    assert [t["perturbed"] for t in latency["tasks"]] == [t["perturbed"] for t in direct["tasks"]]
    whole = cli("--perturbed")
    assert whole["perturbation"] == list(COMPONENTS)
    assert [t["perturbed"] for t in whole["tasks"]] != [t["perturbed"] for t in direct["tasks"]]
    assert "perturbation" not in cli()
    assert main([*args, "--out", str(tmp_path / "cli"), "--perturbed", "latncy"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error:") and "did you mean 'latency'" in err[0]
