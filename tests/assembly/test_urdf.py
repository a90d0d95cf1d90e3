"""The composed URDF: prefixed unique names, mount joints, limits from the metadata."""

from __future__ import annotations

from lxml import etree

from modrobot import Assembly
from modrobot.assembly.outputs.build import validate_urdf


def _root(asm: Assembly):
    return etree.fromstring(asm.to_urdf().encode())


def test_every_name_is_prefixed_by_its_instance(scara4: Assembly) -> None:
    """Each link, joint, visual and collision name starts with the id of its instance."""
    root = _root(scara4)
    ids = scara4.ids
    for tag in ("link", "joint", "visual", "collision"):
        for el in root.iter(tag):
            assert el.get("name").split("_")[0] in ids, el.get("name")
    names = [el.get("name") for el in root.iter("link")]
    assert len(names) == len(set(names))


def test_modules_are_joined_by_mount_joints(scara4: Assembly) -> None:
    """A fixed <id>_mount joint ties each module's input link to its parent's connector."""
    root = _root(scara4)
    mount = root.find("joint[@name='ee_mount']")
    assert mount.get("type") == "fixed"
    assert mount.find("parent").get("link") == "j4_tool"
    assert mount.find("child").get("link") == "ee_link"


def test_limits_and_dynamics_come_from_metadata_and_spec() -> None:
    """Joint limits and damping are written from module.yaml, narrowed by the spec."""
    asm = Assembly.from_modules(
        [
            "scara_base",
            {
                "module": "scara_joint",
                "limits": {"lower": -1.0, "upper": 1.5},
                "actuator": {"damping": 4.0},
            },
            "scara_ee",
        ]
    )
    joint = _root(asm).find("joint[@name='j1_joint']")
    limit = joint.find("limit")
    assert (float(limit.get("lower")), float(limit.get("upper"))) == (-1.0, 1.5)
    assert float(limit.get("effort")) == 10.0
    assert float(joint.find("dynamics").get("damping")) == 4.0
    assert asm.limits.tolist() == [[-1.0, 1.5]]


def test_examples_validate_with_yourdfpy(scara3: Assembly, scara4: Assembly) -> None:
    """yourdfpy loads the URDF and finds it valid."""
    for asm in (scara3, scara4):
        validate_urdf(asm.to_urdf())


def test_ids_that_collide_after_prefixing_are_refused() -> None:
    """Ids 'a' and 'a_flange' would both name a joint 'a_flange_mount'; that is reported."""
    import pytest

    from modrobot import AssemblyError

    with pytest.raises(AssemblyError, match="'a_flange_mount' of 'a_flange' collides"):
        Assembly.from_modules(
            [
                "fixed_base",
                {"module": "link", "id": "a"},
                {"module": "link", "id": "a_flange"},
                "tool_flange",
            ]
        ).to_urdf()
