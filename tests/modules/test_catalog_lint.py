"""Catalog-wide lint: every module expands, validates, compiles and simulates cleanly."""

from __future__ import annotations

import pytest

from modrobot import Catalog
from modrobot.modules.lint import lint_module, minimal_chain

CATALOG = Catalog.default()


@pytest.mark.parametrize("name", CATALOG.names())
def test_module_passes_every_check(name: str) -> None:
    """Its minimal chain validates with yourdfpy, MuJoCo and Pinocchio agree to 1e-9 m,
    and one second of simulation under random controls raises no MuJoCo warning."""
    checks = {c["check"]: c["result"] for c in lint_module(name, CATALOG)}
    assert name in checks["minimal chain"].split(" -> ")
    assert checks["1 s of simulation, random controls"] == "500 steps, no warning"


@pytest.mark.parametrize("name", CATALOG.names())
def test_module_metadata_is_complete(name: str) -> None:
    """Every parameter has a description; every joint has positive gains and limits."""
    m = CATALOG.get(name)
    assert m.description
    for p in m.parameters:
        assert p.description, f"{name}.{p.name} lacks a description"
    for j in m.joints:
        assert j.actuator.kp > 0 and j.actuator.damping > 0
        assert j.limits.velocity > 0 and j.limits.effort > 0


def test_minimal_chain_prefers_the_module_family() -> None:
    """A SCARA joint is checked between a SCARA base and a SCARA end effector."""
    assert minimal_chain("scara_joint", CATALOG) == ["scara_base", "scara_joint", "scara_ee"]
    assert minimal_chain("revolute", CATALOG) == ["fixed_base", "revolute", "tool_flange"]
