"""The observation normalizer's standard deviation floor: inputs constant in training do not
explode where they vary; statistics saved without a floor act as before."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from modrobot.cli import main
from modrobot.learning.envs.layout import ObservationLayout, observation_parts
from modrobot.learning.mlsh.checkpoint import load_checkpoint
from modrobot.learning.mlsh.normalizer import ObsNormalizer, RunningMeanStd, floor_groups
from modrobot.learning.mlsh.numpy_policy import NumpyPolicy
from modrobot.learning.mlsh.policy import Hierarchy
from modrobot.learning.mlsh.train_config import TrainConfig
from modrobot.learning.mlsh.trainer import Trainer
from tests.conftest import EXAMPLES
from tests.learning.test_trainer import tiny_config

LAYOUT = ObservationLayout.build(
    [*observation_parts(["a", "b"], joint_features=True), ("descriptor", ["d0", "d1"], "1", "")]
)


def planar_batch(n: int = 2000, seed: int = 0) -> np.ndarray:
    """Observations of a planar arm: every z entry constant (0), the rest varying."""
    rng = np.random.default_rng(seed)
    obs = rng.normal(0.0, 0.1, (n, LAYOUT.size))
    for i, label in enumerate(LAYOUT.labels):
        if label.endswith("[z]"):
            obs[:, i] = 0.0
    obs[:, LAYOUT["descriptor"].slice] = 1.0  # one joint count
    return obs


def fitted(std_floor: float) -> ObsNormalizer:
    norm = ObsNormalizer(LAYOUT.size)
    if std_floor:
        norm.set_floor(std_floor, *floor_groups(LAYOUT))
    obs = planar_batch()
    norm.update(obs, np.ones_like(obs))
    return norm


def test_a_constant_input_stays_bounded_where_it_varies() -> None:
    """Trained on planar observations, ee_error[z] = 0.2 m normalizes to thousands without
    the floor, to a few units with it; a 0 there (as in training) still gives 0."""
    z = LAYOUT.labels.index("ee_error[z]")
    jz = LAYOUT.labels.index("jacobian[a][z]")
    spatial = np.zeros((1, LAYOUT.size))
    spatial[0, z] = spatial[0, jz] = 0.2
    ones = np.ones_like(spatial)
    without, with_floor = fitted(0.0), fitted(0.5)
    without.clip = with_floor.clip = np.inf
    assert abs(without(spatial, ones)[0, z]) > 500
    assert 1.0 < with_floor(spatial, ones)[0, z] < 10.0
    assert 1.0 < with_floor(spatial, ones)[0, jz] < 10.0
    flat = planar_batch(5, seed=1)
    assert np.all(with_floor(flat, np.ones_like(flat))[:, z] == 0.0)
    # another joint count: the descriptor entry moves by at most 1 / DESCRIPTOR_STD_MIN
    other = np.ones((1, LAYOUT.size))
    other[0, LAYOUT["descriptor"].slice] = 0.0
    d = LAYOUT["descriptor"].start
    assert abs(without(other, ones)[0, d]) > 1000
    assert abs(with_floor(other, ones)[0, d]) == pytest.approx(2.0, rel=1e-3)


def test_the_floor_leaves_entries_that_vary_alone() -> None:
    """Entries whose standard deviation is above the floor normalize exactly as without it
    (x and y of ee_error, every joint entry)."""
    obs = planar_batch(50, seed=2)
    ones = np.ones_like(obs)
    a, b = fitted(0.0)(obs, ones), fitted(0.5)(obs, ones)
    keep = [i for i, label in enumerate(LAYOUT.labels) if not label.endswith("[z]")]
    keep = [i for i in keep if not LAYOUT.labels[i].startswith("d")]
    np.testing.assert_array_equal(a[:, keep], b[:, keep])


def test_the_floor_survives_the_state_and_old_states_load_without_it() -> None:
    """state()/load() keep the floor; a state saved without one (older runs) loads without
    one, with the same standard deviations as the formula it was made under."""
    norm = fitted(0.5)
    back = ObsNormalizer(LAYOUT.size)
    back.load(norm.state())
    np.testing.assert_array_equal(back.std(), norm.std())
    old = fitted(0.0).state()
    assert "std_floor" not in old
    restored = ObsNormalizer(LAYOUT.size)
    restored.set_floor(0.5, *floor_groups(LAYOUT))
    restored.load(old)
    assert restored.std_floor == 0.0
    np.testing.assert_array_equal(restored.std(), np.sqrt(restored.var + 1e-8))


def test_the_pretrained_run_has_no_floor_and_evaluates_as_before(tmp_path: Path) -> None:
    """examples/pretrained predates the floor: its normalizer loads without one, its saved
    config reads as obs_std_floor 0; a new config defaults to the floor."""
    state = load_checkpoint(EXAMPLES / "pretrained" / "best.pt")
    policy = NumpyPolicy.from_state(state["policy"])
    assert policy.normalizer.std_floor == 0.0
    saved = TrainConfig.from_yaml(
        EXAMPLES / "pretrained" / "config.yaml", defaults={"obs_std_floor": 0.0}
    )
    assert saved.obs_std_floor == 0.0
    assert TrainConfig().obs_std_floor > 0.0


def test_new_runs_save_the_floor_and_old_runs_resume_without_it(tmp_path: Path) -> None:
    """A new run's normalizer has the floor (in its checkpoint); a run made without the
    setting (its config lacking it) resumes with obs_std_floor 0, not refused."""
    env = {"max_steps": 10, "joint_features": True}
    run = tmp_path / "run"
    Trainer(tiny_config(sharing="joint", env=env), run, progress=False).train()
    saved = load_checkpoint(run / "checkpoint.pt")
    assert saved["policy"]["normalizer"]["std_floor"] == 0.5
    h = Hierarchy.from_state(saved["policy"])
    assert h.normalizer.std_floor == 0.5
    # the same run as an older version would have written it: no setting, no floor
    old = tmp_path / "old"
    Trainer(tiny_config(sharing="joint", env=env, obs_std_floor=0.0), old, progress=False).train()
    config = (old / "config.yaml").read_text()
    (old / "config.yaml").write_text(
        "\n".join(line for line in config.splitlines() if "obs_std_floor" not in line) + "\n"
    )
    state = load_checkpoint(old / "checkpoint.pt")
    del state["config"]["obs_std_floor"]
    from modrobot.learning.mlsh.checkpoint import save_checkpoint

    save_checkpoint(old / "checkpoint.pt", state)
    assert main(["train", "--resume", str(old), "--total-steps", "160", "--quiet"]) == 0
    again = load_checkpoint(old / "checkpoint.pt")
    assert "std_floor" not in again["policy"]["normalizer"]
    assert again["env_steps"] > state["env_steps"]


def test_init_from_a_run_without_the_floor_gives_its_statistics_the_floor(
    tmp_path: Path,
) -> None:
    """A run started from a run without the floor (frozen sub-policies) has the floor on
    the same statistics; obs_std_floor 0 keeps them as they were."""
    env = {"max_steps": 10, "joint_features": True}
    source = tmp_path / "source"
    Trainer(
        tiny_config(sharing="joint", env=env, obs_std_floor=0.0), source, progress=False
    ).train()
    base = {"sharing": "joint", "env": env, "init_from": str(source), "freeze_subpolicies": True}
    on = Trainer(tiny_config(**base), tmp_path / "on", progress=False)
    off = Trainer(tiny_config(**base, obs_std_floor=0.0), tmp_path / "off", progress=False)
    np.testing.assert_array_equal(on.policy.normalizer.var, off.policy.normalizer.var)
    assert on.policy.normalizer.std_floor == 0.5 and off.policy.normalizer.std_floor == 0.0
    z = on.layout["ee_error"].start + 2
    assert on.policy.normalizer.std()[z] > 100 * off.policy.normalizer.std()[z]


PRETRAINED_MM = {"3dof_O": 0.0115, "3dof_H": 0.0163, "4dof_O": 0.0217, "4dof_H": 0.0108}
"""modrobot evaluate examples/pretrained --no-plots --json, recorded before the floor."""


def test_pretrained_evaluates_as_before_the_floor(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """modrobot evaluate examples/pretrained --json gives the numbers recorded before."""
    out = tmp_path / "eval"
    args = ["evaluate", str(EXAMPLES / "pretrained"), "--no-plots", "--json", "--out", str(out)]
    assert main(args) == 0
    text = capsys.readouterr().out
    data = json.loads(text[: text.rindex("}") + 1])
    assert {t["task"]: t["distance_mm_mean"] for t in data["tasks"]} == PRETRAINED_MM


def test_a_floor_outside_0_to_1_is_refused() -> None:
    """obs_std_floor -0.1 or 2: an error naming the setting and the range."""
    from modrobot.errors import LearningError

    for bad in (-0.1, 2.0):
        with pytest.raises(LearningError, match=r"obs_std_floor: expected a number in \[0, 1\]"):
            TrainConfig(obs_std_floor=bad)


def _array_update(rms: RunningMeanStd, batch: np.ndarray) -> None:
    """RunningMeanStd.update as NumPy arrays compute it (the general path)."""
    b_mean, b_var, n = batch.mean(0), batch.var(0), batch.shape[0]
    delta = b_mean - rms.mean
    total = rms.count + n
    rms.mean = rms.mean + delta * n / total
    m2 = rms.var * rms.count + b_var * n + delta**2 * rms.count * n / total
    rms.var = m2 / total
    rms.count = total


@pytest.mark.parametrize("n", [1, 2, 7, 8, 9, 33, 200])
def test_scalar_running_stats_are_the_array_arithmetic(n: int) -> None:
    """The reward scale's statistics (scalar, updated every step in floats): the numbers
    of mean(0), var(0) and the array arithmetic to the bit, over magnitudes 1e-6 to 1e3
    and batches whose means move (the update's delta**2 decides last bits)."""
    rng = np.random.default_rng(n)
    ours, ref = RunningMeanStd(), RunningMeanStd()
    for _ in range(2000):
        scale = 10 ** rng.uniform(-6, 3)
        batch = (rng.normal(size=n) + rng.normal(0.0, 3.0)) * scale
        ours.update(batch)
        _array_update(ref, batch)
        assert np.asarray(ours.mean).tobytes() == np.asarray(ref.mean).tobytes()
        assert np.asarray(ours.var).tobytes() == np.asarray(ref.var).tobytes()
        assert ours.count == ref.count
    assert np.ndim(ours.mean) == 0 and np.ndim(ours.var) == 0  # as checkpoints hold them


def test_scalar_running_stats_square_as_numpy() -> None:
    """A case where ``delta * delta`` and NumPy's ``delta**2`` (libm's ``pow``) round
    apart: the array arithmetic's variance, to the bit."""
    first, second = np.array([0.6, 5.7]), np.array([-0.6, -8.4])
    ours, ref = RunningMeanStd(), RunningMeanStd()
    ours.update(first)
    _array_update(ref, first)
    mean, var, count = float(ref.mean), float(ref.var), ref.count
    ours.update(second)
    _array_update(ref, second)
    assert np.asarray(ours.var).tobytes() == np.asarray(ref.var).tobytes()
    # the case decides: with the product instead of the power the last bit differs
    delta, total = float(second.mean()) - mean, count + 2
    rest = var * count + float(second.var()) * 2
    assert (rest + delta * delta * count * 2 / total) / total != float(ref.var)
