"""Catalog-wide lint: every module expands, validates, compiles and simulates cleanly."""

from __future__ import annotations

from pathlib import Path

import pytest

from modrobot import Catalog
from modrobot.modules.lint import lint_module, minimal_chain, readme_problem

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


@pytest.mark.parametrize("name", CATALOG.names())
def test_builtin_module_has_a_readme(name: str) -> None:
    """Every built-in module folder has a README.md (as MuJoCo Menagerie's models do)
    naming the module, its kind, each connector, parameter and joint of module.yaml,
    where its numbers come from, and the licence."""
    m = CATALOG.get(name)
    assert readme_problem(m) is None
    text = (m.path / "README.md").read_text(encoding="utf-8")
    assert text.startswith(f"# {name}\n")
    assert f"Kind `{m.kind}`" in text
    for item in [*m.connectors, *m.parameters, *m.joints]:
        assert f"`{item.name}`" in text, f"{name}: README.md does not name {item.name!r}"
    assert "## Where the numbers come from" in text
    assert "Apache-2.0" in text


def test_a_module_without_a_readme_is_a_lint_warning(tmp_path: Path) -> None:
    """In a user catalog a missing README.md is a warning row, not a failure."""
    src = CATALOG.get("link").path
    folder = tmp_path / "plain_tube"
    folder.mkdir()
    (folder / "module.yaml").write_text(
        (src / "module.yaml").read_text().replace("name: link", "name: plain_tube")
    )
    (folder / "plain_tube.urdf.xacro").write_text(
        (src / "link.urdf.xacro").read_text().replace('name="link"', 'name="plain_tube"')
    )
    catalog = Catalog([tmp_path])
    checks = {c["check"]: c["result"] for c in lint_module("plain_tube", catalog)}
    assert checks["README.md"].startswith("warning: no README.md in ")
    (folder / "README.md").write_text("# plain_tube\n")
    assert readme_problem(Catalog([tmp_path]).get("plain_tube")) is None
