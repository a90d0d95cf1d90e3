"""Shared fixtures: an isolated expansion cache, the catalog, the examples."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from hypothesis import HealthCheck, settings

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "examples"
REFERENCE = ROOT / "tests" / "data"
ROBOT_EXAMPLES = sorted(
    p for p in EXAMPLES.glob("*.yaml") if "\nmodules:" in p.read_text(encoding="utf-8")
)
"""Every robot spec among the examples (training configs live beside them)."""

settings.register_profile(
    "modrobot",
    deadline=None,
    max_examples=25,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "modrobot"))


@pytest.fixture(autouse=True, scope="session")
def _isolated_cache(tmp_path_factory: pytest.TempPathFactory) -> None:
    """Keep the xacro cache of the test run out of the user's home."""
    os.environ["MODROBOT_CACHE_DIR"] = str(tmp_path_factory.mktemp("xacro-cache"))
    os.environ.pop("MODROBOT_NO_CACHE", None)
    os.environ.pop("MODROBOT_CATALOG_PATH", None)


@pytest.fixture(scope="session")
def catalog():
    from modrobot import Catalog

    return Catalog.default()


@pytest.fixture(scope="session")
def scara3():
    from modrobot import Assembly

    return Assembly.from_yaml(EXAMPLES / "scara_3dof.yaml")


@pytest.fixture(scope="session")
def scara4():
    from modrobot import Assembly

    return Assembly.from_yaml(EXAMPLES / "scara_4dof.yaml")
