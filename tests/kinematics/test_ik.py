"""Inverse kinematics: reachable targets are reached, unreachable ones give the closest
point, limits hold, orientation, redundancy with a posture, frames of trees, bad input."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from modrobot import Assembly, ConfigurationError, FrameNotFound
from modrobot.cli import main
from tests.assembly.test_cross_backend import generic_arm, scara_arm
from tests.conftest import EXAMPLES, ROBOT_EXAMPLES


def _within_limits(kin, q: np.ndarray) -> bool:
    return bool(np.all(q >= kin.lower - 1e-12) and np.all(q <= kin.upper + 1e-12))


@pytest.mark.parametrize("path", ROBOT_EXAMPLES, ids=lambda p: p.stem)
def test_reachable_targets_are_reached_within_the_limits(path) -> None:
    """For targets made reachable by construction (FK of random q), the solver reports
    success, the residual is at most 1e-9 m, and q respects the joint limits."""
    asm = Assembly.from_yaml(path)
    kin = asm.kinematics()
    rng = np.random.default_rng(11)
    for _ in range(25):
        target = kin.position(kin.random_configuration(rng))
        result = kin.ik(target)
        assert result.success, (target, result)
        assert result.residual <= 1e-9
        assert np.linalg.norm(kin.position(result.q) - target) <= 1e-9
        assert _within_limits(kin, result.q)


def random_arm(rng: np.random.Generator) -> list:
    """A random arm: generic modules (1-12 joints, a sixth of them prismatic) or a SCARA."""
    dof = int(rng.integers(1, 13))
    if rng.random() < 0.5:
        yaws = rng.uniform(-3.14, 3.14, dof)
        return [
            "scara_base",
            *({"module": "scara_joint", "yaw": float(y)} for y in yaws),
            "scara_ee",
        ]
    modules: list = [{"module": "fixed_base", "height": float(rng.uniform(0.02, 0.5))}]
    for _ in range(dof):
        if rng.random() < 0.25:
            modules.append({"module": "link", "length": float(rng.uniform(0.02, 0.4))})
        axis = rng.uniform(-1, 1, 3)
        axis = axis if np.abs(axis).max() > 0.1 else np.array([0.0, 0.0, 1.0])
        if rng.random() < 1 / 6:
            modules.append({"module": "prismatic", "axis": axis.tolist()})
        else:
            offset = [*rng.uniform(-0.08, 0.08, 2), rng.uniform(0, 0.1)]
            modules.append({"module": "revolute", "axis": axis.tolist(), "offset": offset})
    modules.append({"module": "tool_flange", "length": float(rng.uniform(0.0, 0.2))})
    return modules


def test_random_assemblies_reach_constructed_targets() -> None:
    """On 16 random arms (generic modules and SCARAs, 1-12 DoF), at least 99 % of 320
    constructed targets are reached to 1e-9 m (benchmarks/bench_ik.py measures more)."""
    rng = np.random.default_rng(5)
    reached = total = 0
    for k in range(16):
        kin = Assembly.from_modules(random_arm(rng), name=f"r{k}").kinematics()
        for _ in range(20):
            result = kin.ik(kin.position(kin.random_configuration(rng)))
            reached += result.success and result.residual <= 1e-9
            total += 1
    assert reached >= 0.99 * total, f"{reached}/{total}"


def test_scara_target_off_its_plane_gives_the_closest_point(scara4: Assembly) -> None:
    """The 4 DoF SCARA's end effector stays at z = 0.4868 m: a target 0.3 m below a
    reachable point is not reached, and the closest point is that point (1e-6 m)."""
    kin = scara4.kinematics()
    rng = np.random.default_rng(3)
    for _ in range(5):
        above = kin.position(kin.random_configuration(rng))
        result = kin.ik(above - [0.0, 0.0, 0.3])
        assert not result.success
        assert result.residual == pytest.approx(0.3, abs=1e-6)
        np.testing.assert_allclose(result.position, above, atol=1e-6)
        assert _within_limits(kin, result.q)


def test_far_target_gives_a_point_no_random_configuration_beats() -> None:
    """A target 3 m away from the 6 DoF arm is not reached; the closest point found is at
    least as close as the best of 2000 random configurations."""
    kin = Assembly.from_yaml(EXAMPLES / "arm_6dof.yaml").kinematics()
    target = np.array([3.0, 0.5, 0.4])
    result = kin.ik(target)
    assert not result.success
    rng = np.random.default_rng(0)
    sampled = min(
        np.linalg.norm(kin.position(kin.random_configuration(rng)) - target) for _ in range(2000)
    )
    assert result.residual <= sampled
    assert result.residual == pytest.approx(np.linalg.norm(result.position - target), abs=1e-12)


@given(
    modules=st.one_of(generic_arm(), scara_arm()),
    target=st.tuples(*[st.floats(-2.0, 2.0, allow_nan=False)] * 3),
)
def test_any_target_returns_a_consistent_result(modules: list, target: tuple) -> None:
    """For any arm and any target (reachable or not), ik returns without raising; q is
    within the limits, position is FK(q), residual its distance to the target, and success
    means residual <= tol."""
    kin = Assembly.from_modules(modules, name="random").kinematics()
    result = kin.ik(target, restarts=4)
    assert _within_limits(kin, result.q)
    np.testing.assert_allclose(result.position, kin.position(result.q), atol=1e-12)
    assert result.residual == pytest.approx(np.linalg.norm(result.position - target), abs=1e-12)
    assert result.success == (result.residual <= 1e-9)


def test_orientation_targets_of_the_6dof_arm() -> None:
    """Full poses (FK of random q) of the 6 DoF arm are reached in position (1e-9 m) and
    orientation (1e-9 rad)."""
    kin = Assembly.from_yaml(EXAMPLES / "arm_6dof.yaml").kinematics()
    rng = np.random.default_rng(8)
    for _ in range(15):
        pose = kin.fk(kin.random_configuration(rng))
        result = kin.ik(pose)
        assert result.success
        assert result.orientation_error is not None and result.orientation_error <= 1e-9
        np.testing.assert_allclose(kin.fk(result.q)[:3, :3], pose[:3, :3], atol=1e-8)


def test_a_posture_pulls_the_redundant_scara_towards_it(scara4: Assembly) -> None:
    """The 4 DoF SCARA has spare joints for a planar target: with a posture the solution
    still reaches the target and lies closer to the posture than without one; a posture
    near a solution (within 0.05 rad) gives a solution at most that far from it."""
    kin = scara4.kinematics()
    rng = np.random.default_rng(4)
    for _ in range(8):
        solution = kin.random_configuration(rng) * 0.9
        target = kin.position(solution)
        posture = rng.uniform(-2.0, 2.0, 4)
        plain, pulled = kin.ik(target), kin.ik(target, posture=posture)
        assert pulled.success and pulled.residual <= 1e-9
        assert np.linalg.norm(pulled.q - posture) <= np.linalg.norm(plain.q - posture) + 1e-9
        near = solution + rng.uniform(-0.05, 0.05, 4)
        result = kin.ik(target, posture=near)
        assert result.success
        assert np.linalg.norm(result.q - near) <= np.linalg.norm(solution - near) + 1e-9


def test_a_solution_as_first_guess_is_kept(scara4: Assembly) -> None:
    """Starting at a configuration that already reaches the target takes no iteration and
    returns it unchanged."""
    kin = scara4.kinematics()
    q = np.array([0.3, -0.4, 0.5, 0.6])
    result = kin.ik(kin.position(q), q)
    assert result.success and result.iterations == 0
    np.testing.assert_array_equal(result.q, q)


def test_ik_moves_only_the_joints_of_the_chosen_frame() -> None:
    """On a tree, solving for one branch's frame leaves the other branch's joints at q0."""
    asm = Assembly.from_modules(
        [
            "fixed_base",
            {"module": "torso", "id": "torso"},
            {"module": "revolute", "id": "ls", "axis": [1, 0, 0]},
            {"module": "link", "id": "la", "length": 0.2},
            {"module": "revolute", "id": "le", "axis": [1, 0, 0]},
            {"module": "tool_flange", "id": "lh"},
            {"module": "revolute", "id": "rs", "axis": [1, 0, 0], "attach": "torso.right"},
            {"module": "link", "id": "ra", "length": 0.2},
            {"module": "revolute", "id": "re", "axis": [0, 1, 0]},
            {"module": "tool_flange", "id": "rh"},
        ],
        name="two_arms",
    )
    kin = asm.kinematics()
    q0 = np.array([0.1, 0.2, 0.3, 0.4])
    target = kin.position([0.1, 0.2, -0.7, 0.9], "rh_tcp")
    result = kin.ik(target, q0, frame="rh_tcp")
    assert result.success and result.frame == "rh_tcp"
    np.testing.assert_array_equal(result.q[:2], q0[:2])


def test_continuous_joints_come_back_within_a_turn() -> None:
    """A continuous joint's value is returned in [-pi, pi)."""
    asm = Assembly.from_modules(
        [
            "fixed_base",
            {"module": "bare_continuous", "axis": [0, 0, 1]},
            {"module": "link", "length": 0.1},
            {"module": "bare_revolute", "axis": [0, 1, 0]},
            {"module": "tool_flange", "length": 0.2},
        ],
    )
    kin = asm.kinematics()
    target = kin.position([2.5, 0.7])
    result = kin.ik(target, [9.0, 0.5])
    assert result.success
    assert -np.pi <= result.q[0] < np.pi


def test_bad_targets_are_clear_errors(scara4: Assembly) -> None:
    """Targets of the wrong shape or with NaN, rotations that are not, and unknown frames
    are refused with what was expected."""
    kin = scara4.kinematics()
    with pytest.raises(ConfigurationError, match="expected 3 numbers"):
        kin.ik([0.1, 0.2])
    with pytest.raises(ConfigurationError, match="finite"):
        kin.ik([0.1, np.nan, 0.3])
    with pytest.raises(ConfigurationError, match="rotation matrix"):
        kin.ik([0.1, 0.2, 0.3], rotation=np.ones((3, 3)))
    with pytest.raises(FrameNotFound, match="did you mean 'ee_link'"):
        kin.ik([0.1, 0.2, 0.3], frame="ee_lnk")
    with pytest.raises(ConfigurationError, match="expected 4 values"):
        kin.ik([0.1, 0.2, 0.3], q0=[0.0, 0.0])
    with pytest.raises(ConfigurationError, match="tol: expected a positive tolerance"):
        kin.ik([0.1, 0.2, 0.3], tol=0.0)


def test_options_are_one_value_that_keywords_override(scara4: Assembly) -> None:
    """`kin.ik(target, options=IKOptions(...))` is `kin.ik(target, **fields)`, keywords
    override the options, `solve_ik` takes the same, and an unknown keyword is a TypeError."""
    from modrobot.kinematics.ik import IKOptions, solve_ik

    kin = scara4.kinematics()
    target = kin.position(kin.random_configuration(np.random.default_rng(3)))
    plain = kin.ik(target, restarts=4, seed=7)
    for result in (
        kin.ik(target, options=IKOptions(restarts=4, seed=7)),
        kin.ik(target, options=IKOptions(restarts=9, seed=7), restarts=4),
        solve_ik(kin, target, options=IKOptions(seed=7), restarts=4),
    ):
        assert np.array_equal(result.q, plain.q) and result.attempts == plain.attempts
    with pytest.raises(TypeError, match="'tolerance'"):
        kin.ik(target, tolerance=1e-6)


def test_the_seed_cache_goes_with_its_kinematics(scara4: Assembly) -> None:
    """The solver's per-frame cache is keyed weakly by the Kinematics: it holds no
    reference back, so a Kinematics that is dropped is freed."""
    import gc
    import weakref

    from modrobot.kinematics import ik

    kin = scara4.kinematics().copy()  # the assembly keeps its own
    kin.ik([0.3, 0.2, 0.4868])
    assert kin in ik._CHAINS
    ref = weakref.ref(kin)
    del kin
    gc.collect()
    assert ref() is None


def test_cli_ik(capsys: pytest.CaptureFixture[str]) -> None:
    """`modrobot ik` prints the solution (JSON with --json), reports an unreachable target
    with its closest point (exit 3), and exits 2 on a malformed target."""
    spec = str(EXAMPLES / "scara_4dof.yaml")
    assert main(["ik", spec, "--target", "0.3", "0.2", "0.4868", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["success"] and out["residual"] <= 1e-9 and len(out["q"]) == 4
    assert main(["ik", spec, "--target", "0.3,0.2,0.2"]) == 3
    text = capsys.readouterr().out
    assert "not reachable" in text and "0.286800 m away" in text
    assert main(["ik", spec, "--target", "0.3", "0.2"]) == 2
    assert "expected 3 values" in capsys.readouterr().err
    arm = str(EXAMPLES / "arm_6dof.yaml")
    assert main(["ik", arm, "--target", "0.3", "0.2", "0.5", "--rpy", "3.1", "0", "0"]) == 0
    assert "reached" in capsys.readouterr().out
