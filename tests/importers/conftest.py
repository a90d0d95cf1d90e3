"""Fixtures of the importer tests: example-robot-data's arms, found from the installed
package, imported once per session."""

from __future__ import annotations

import importlib.metadata
from pathlib import Path

import pytest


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
