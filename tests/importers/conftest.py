"""Fixtures of the importer tests: example-robot-data's arms, found from the installed
package, imported once per session."""

from __future__ import annotations

import importlib.metadata
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
import pytest

from modrobot import Assembly


def robot_urdf(suffix: str) -> Path:
    """The file of the installed example-robot-data package whose path ends with
    ``suffix`` (e.g. ``ur_description/urdf/ur5_robot.urdf``)."""
    dist = importlib.metadata.distribution("example-robot-data")
    for file in dist.files or ():
        if str(file).endswith(suffix):
            return Path(str(dist.locate_file(file)))
    raise FileNotFoundError(f"example-robot-data holds no {suffix}")


@pytest.fixture(scope="session")
def ur5_urdf() -> Path:
    return robot_urdf("ur_description/urdf/ur5_robot.urdf")


@pytest.fixture(scope="session")
def panda_urdf() -> Path:
    return robot_urdf("panda_description/urdf/panda.urdf")


@pytest.fixture(scope="session")
def ur5(ur5_urdf: Path, tmp_path_factory: pytest.TempPathFactory):
    from modrobot.importers import import_urdf

    return import_urdf(ur5_urdf, tmp_path_factory.mktemp("import") / "ur5", tip="tool0")


@pytest.fixture(scope="session")
def panda(panda_urdf: Path, tmp_path_factory: pytest.TempPathFactory):
    from modrobot.importers import import_urdf

    return import_urdf(
        panda_urdf, tmp_path_factory.mktemp("import") / "panda", tip="panda_hand_tcp"
    )


def fk_error(
    urdf: str | Path, spec: str | Path, report: dict[str, Any], samples: int = 20, seed: int = 5
) -> float:
    """Largest difference (position [m] or rotation-matrix entry) between every original
    link, relative to the base, in Pinocchio's model of ``urdf`` and its frame in the
    assembly read back from ``spec``, at random configurations."""
    original = pin.buildModelFromUrdf(str(urdf))
    data = original.createData()
    kin = Assembly.from_yaml(spec).kinematics()
    by_name = {v: k for k, v in report["joints"].items()}
    idx = [original.joints[original.getJointId(by_name[n])].idx_v for n in kin.joint_names]
    base = original.getFrameId(report["base"], pin.FrameType.BODY)
    rng = np.random.default_rng(seed)
    worst = 0.0
    for _ in range(samples):
        q = kin.random_configuration(rng)
        v = np.zeros(original.nv)
        v[idx] = q
        pin.framesForwardKinematics(
            original, data, pin.integrate(original, pin.neutral(original), v)
        )
        inv = data.oMf[base].inverse()
        for link, frame in report["links"].items():
            want = (inv * data.oMf[original.getFrameId(link, pin.FrameType.BODY)]).homogeneous
            worst = max(worst, float(np.abs(want - kin.fk(q, frame)).max()))
    return worst
