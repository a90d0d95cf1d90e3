"""Kinematics on Pinocchio: the seed SCARA's FK vectors, heights, Jacobians, input checks."""

from __future__ import annotations

import json

import numpy as np
import pytest

from modrobot import Assembly, ConfigurationError, FrameNotFound
from tests.conftest import REFERENCE

VECTORS = json.loads((REFERENCE / "scara_e1_fk_vectors.json").read_text())["vectors"]


@pytest.mark.parametrize("vec", VECTORS, ids=lambda v: f"{v['dof']}dof-{v['q']}")
def test_scara_matches_the_original_fk_vectors(
    vec: dict, scara3: Assembly, scara4: Assembly
) -> None:
    """The SCARA rebuilt from catalog modules puts ee_link where the original did (1e-9 m)."""
    asm = scara3 if vec["dof"] == 3 else scara4
    pos = asm.kinematics().position(vec["q"])
    np.testing.assert_allclose(pos, vec["ee_position"], atol=1e-9, rtol=0)


@pytest.mark.parametrize(("fixture", "height"), [("scara3", 0.3746), ("scara4", 0.4868)])
def test_scara_end_effector_height_is_constant(
    fixture: str, height: float, request: pytest.FixtureRequest
) -> None:
    """All SCARA joints turn about z, so the end effector's height never changes."""
    asm: Assembly = request.getfixturevalue(fixture)
    kin = asm.kinematics()
    rng = np.random.default_rng(1)
    for _ in range(50):
        assert kin.position(kin.random_configuration(rng))[2] == pytest.approx(height, abs=1e-12)


def test_fk_returns_a_rigid_transform(scara4: Assembly) -> None:
    """fk gives a 4x4 homogeneous transform whose rotation is orthonormal."""
    pose = scara4.kinematics().fk([0.3, -0.2, 0.1, 0.5])
    assert pose.shape == (4, 4)
    np.testing.assert_allclose(pose[:3, :3] @ pose[:3, :3].T, np.eye(3), atol=1e-12)
    np.testing.assert_array_equal(pose[3], [0, 0, 0, 1])


@pytest.mark.parametrize("example", ["scara_4dof", "arm_6dof"])
def test_jacobian_matches_finite_differences(example: str) -> None:
    """The linear rows of the Jacobian are the derivative of the end-effector position,
    the angular rows that of its orientation."""
    from tests.conftest import EXAMPLES

    kin = Assembly.from_yaml(EXAMPLES / f"{example}.yaml").kinematics()
    rng = np.random.default_rng(2)
    q = kin.random_configuration(rng)
    jac = kin.jacobian(q)
    assert jac.shape == (6, kin.dof)
    eps = 1e-6
    for i in range(kin.dof):
        dq = np.zeros(kin.dof)
        dq[i] = eps
        plus, minus = kin.fk(q + dq), kin.fk(q - dq)
        np.testing.assert_allclose(jac[:3, i], (plus[:3, 3] - minus[:3, 3]) / (2 * eps), atol=1e-7)
        drot = (plus[:3, :3] - minus[:3, :3]) / (2 * eps) @ kin.fk(q)[:3, :3].T
        omega = np.array([drot[2, 1], drot[0, 2], drot[1, 0]])
        np.testing.assert_allclose(jac[3:, i], omega, atol=1e-6)


def test_wrong_configurations_are_clear_errors(scara4: Assembly) -> None:
    """A q of the wrong size or with NaN is refused with what was expected."""
    kin = scara4.kinematics()
    with pytest.raises(ConfigurationError, match=r"expected 4 values .* got 3"):
        kin.fk([0, 0, 0])
    with pytest.raises(ConfigurationError, match="finite"):
        kin.fk([0, np.nan, 0, 0])
    with pytest.raises(FrameNotFound, match="did you mean 'ee_link'"):
        kin.fk([0, 0, 0, 0], frame="ee_lnk")


def test_any_link_frame_can_be_asked(scara4: Assembly) -> None:
    """fk works for intermediate frames: consecutive SCARA joint axes are 0.2251 m apart
    (to 1e-7: the original's yaws 3.14 + 3.1416 miss 2 pi) and 0.1122 m above each other,
    whatever q is."""
    kin = scara4.kinematics()
    q = [0.4, -1.0, 2.0, 0.3]
    for a, b in (("j1_joint", "j2_joint"), ("j2_joint", "j3_joint"), ("j3_joint", "j4_joint")):
        pa, pb = kin.fk(q, a)[:3, 3], kin.fk(q, b)[:3, 3]
        assert np.linalg.norm(pb[:2] - pa[:2]) == pytest.approx(0.2251, abs=1e-7)
        assert pb[2] - pa[2] == pytest.approx(0.1122, abs=1e-12)
