"""Reconfiguration on values: append, insert, remove and replace return new assemblies."""

from __future__ import annotations

import numpy as np
import pytest

from modrobot import Assembly, AssemblyError, ConnectorError


def test_append_lengthens_the_arm_and_keeps_the_original(
    scara3: Assembly, scara4: Assembly
) -> None:
    """Appending a joint to the 3 DoF SCARA gives the 4 DoF one; the 3 DoF is unchanged."""
    longer = scara3.append("scara_joint")
    assert scara3.dof == 3 and longer.dof == 4
    assert longer.ids == ("base", "j1", "j2", "j3", "j4", "ee")
    rng = np.random.default_rng(0)
    for _ in range(10):
        q = scara4.kinematics().random_configuration(rng)
        np.testing.assert_allclose(
            longer.kinematics().position(q), scara4.kinematics().position(q), atol=1e-12
        )


def test_insert_keeps_existing_ids(scara3: Assembly) -> None:
    """An inserted module gets a fresh id; the others keep theirs (states carry over by id)."""
    wider = scara3.insert(2, "scara_joint")
    assert wider.ids == ("base", "j1", "j4", "j2", "j3", "ee")
    assert wider.instance("j2").parent == "j4"
    assert wider.dof == 4


def test_remove_reattaches_the_children(scara4: Assembly, scara3: Assembly) -> None:
    """Removing the last joint of the 4 DoF gives the 3 DoF geometry."""
    shorter = scara4.remove("j4")
    assert shorter.dof == 3 and shorter.instance("ee").parent == "j3"
    q = [0.3, -0.4, 1.0]
    np.testing.assert_allclose(
        shorter.kinematics().position(q), scara3.kinematics().position(q), atol=1e-12
    )


def test_replace_swaps_a_module_and_keeps_its_id(scara4: Assembly) -> None:
    """Replacing j1 by a joint with another yaw changes the pose, not the ids."""
    turned = scara4.replace("j1", {"module": "scara_joint", "yaw": 0.0})
    assert turned.ids == scara4.ids
    assert turned.instance("j1").params == (("yaw", 0.0),)
    assert not np.allclose(
        turned.kinematics().position(np.zeros(4)), scara4.kinematics().position(np.zeros(4))
    )


def test_invalid_reconfigurations_are_errors(scara4: Assembly) -> None:
    """Removing the base, bad indices and misfitting modules are refused."""
    with pytest.raises(AssemblyError, match="cannot remove the base"):
        scara4.remove(0)
    with pytest.raises(AssemblyError, match="out of range"):
        scara4.remove(17)
    with pytest.raises(ConnectorError, match="cannot connect"):
        scara4.append("revolute")


def test_assemblies_are_values(scara4: Assembly) -> None:
    """Equal content means equal assemblies; the spec round-trips."""
    again = Assembly.from_spec(scara4.spec)
    assert again == scara4 and hash(again) == hash(scara4)
    assert Assembly.from_modules(scara4.spec.to_data()["modules"], name="scara_4dof") == scara4


def test_reconfigured_assemblies_get_a_derived_name(scara3: Assembly, scara4: Assembly) -> None:
    """A name ending in '<n>dof' follows the new DoF; any other change of a name adds
    '_mod' once: the result never builds into the original's default folder."""
    assert scara3.append("scara_joint").name == "scara_4dof"
    assert scara3.insert(2, "scara_joint").name == "scara_4dof"
    assert scara4.remove("j4").name == "scara_3dof"
    turned = scara4.replace("j1", {"module": "scara_joint", "yaw": 0.0})
    assert turned.name == "scara_4dof_mod"
    assert turned.replace("j2", {"module": "scara_joint", "yaw": 0.1}).name == "scara_4dof_mod"
    assert turned.append("scara_joint").name == "scara_5dof"
    plain = Assembly.from_modules(["scara_base", "scara_joint", "scara_ee"], name="mine")
    assert plain.append("scara_joint").name == "mine_mod"
    assert plain.append("scara_joint").append("scara_joint").name == "mine_mod"
    assert scara3.name == "scara_3dof"  # the original is unchanged


def test_the_size_of_an_assembly_is_bounded_on_every_path(scara3: Assembly) -> None:
    """At most MAX_DOF joints and MAX_MODULES modules, checked when items are resolved
    (before any xacro expansion): from_modules, from_spec and append alike."""
    from modrobot.assembly.resolve import MAX_DOF, MAX_MODULES

    many = ["scara_base", *["scara_joint"] * MAX_DOF, "scara_ee"]
    at_limit = Assembly.from_modules(many, name="long")
    assert at_limit.dof == MAX_DOF
    with pytest.raises(AssemblyError, match=f"at most {MAX_DOF} joints .*got {MAX_DOF + 1}"):
        at_limit.append("scara_joint")
    with pytest.raises(AssemblyError, match=f"at most {MAX_DOF} joints"):
        Assembly.from_modules([*many[:-1], "scara_joint", "scara_ee"], name="longer")
    bulky = ["fixed_base", *["link"] * MAX_MODULES, "tool_flange"]
    with pytest.raises(AssemblyError, match=f"at most {MAX_MODULES} modules, got"):
        Assembly.from_modules(bulky, name="bulky")
