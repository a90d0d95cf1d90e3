"""Specs: the forms items take, round trips, and the JSON Schema editors use."""

from __future__ import annotations

import json
from pathlib import Path

import jsonschema
import pytest
import yaml

from modrobot import Assembly, Spec, SpecError
from modrobot.schema import spec_schema
from modrobot.spec import ITEM_KEYS, TOP_KEYS
from tests.conftest import ROBOT_EXAMPLES, ROOT

SCHEMA_FILE = ROOT / "docs" / "spec.schema.json"


def test_item_forms_are_equivalent() -> None:
    """A name, a (name, params) pair and a mapping describe the same module."""
    a = Assembly.from_modules(["scara_base", ("scara_joint", {"yaw": 1.57}), "scara_ee"])
    b = Assembly.from_modules(
        ["scara_base", {"module": "scara_joint", "yaw": 1.57}, {"module": "scara_ee"}]
    )
    assert a == b


def test_spec_round_trips_through_yaml(tmp_path: Path) -> None:
    """A spec written back as YAML parses to the same spec."""
    spec = Spec.from_yaml(ROOT / "examples" / "arm_6dof.yaml")
    path = tmp_path / "again.yaml"
    path.write_text(spec.to_yaml())
    again = Spec.from_yaml(path)
    assert again.modules == spec.modules and again.name == spec.name


def test_python_errors_name_the_item_and_key() -> None:
    """Errors from the Python API point at modules[i].key."""
    with pytest.raises(SpecError, match=r"modules\[1\]\.yaw: expected a number"):
        Assembly.from_modules(["scara_base", {"module": "scara_joint", "yaw": "x"}, "scara_ee"])


def test_catalogs_key_resolves_relative_to_the_spec(tmp_path: Path) -> None:
    """'catalogs' folders are found relative to the spec file."""
    mod = tmp_path / "mods" / "stub_tool"
    mod.mkdir(parents=True)
    (mod / "module.yaml").write_text(
        "name: stub_tool\nkind: tool\ndescription: d\nconnectors:\n  in: {role: input, "
        "link: link, type: scara_tool, size: 30, gender: female}\nend_effectors: [link]\n"
    )
    (mod / "stub_tool.urdf.xacro").write_text(
        '<robot xmlns:xacro="http://www.ros.org/wiki/xacro"><xacro:macro name="stub_tool" '
        'params=""><link name="link"><inertial><mass value="0.1"/><inertia ixx="1e-4" '
        'iyy="1e-4" izz="1e-4" ixy="0" ixz="0" iyz="0"/></inertial></link></xacro:macro>'
        "</robot>"
    )
    spec = tmp_path / "robot.yaml"
    spec.write_text("catalogs: [mods]\nmodules: [scara_base, scara_joint, stub_tool]\n")
    asm = Assembly.from_yaml(spec)
    assert asm.name == "robot" and asm.ee_frame == "stub_tool_link"


def test_committed_schema_matches_the_code() -> None:
    """docs/spec.schema.json is what `modrobot schema` generates now."""
    assert json.loads(SCHEMA_FILE.read_text()) == spec_schema(), (
        "regenerate with: modrobot schema -o docs/spec.schema.json"
    )


def test_schema_keys_match_the_parser() -> None:
    """The schema allows exactly the keys the parser accepts."""
    schema = spec_schema()
    assert set(schema["properties"]) == set(TOP_KEYS)
    item = schema["$defs"]["module_scara_joint"]["properties"]
    assert set(ITEM_KEYS) <= set(item)


@pytest.mark.parametrize("path", ROBOT_EXAMPLES, ids=lambda p: p.stem)
def test_examples_validate_against_the_schema(path: Path) -> None:
    """Every example spec is valid under the schema."""
    jsonschema.validate(yaml.safe_load(path.read_text()), spec_schema())


@pytest.mark.parametrize(
    "doc",
    [
        {"modulez": []},
        {"modules": ["scara_jiont"]},
        {"modules": [{"module": "scara_joint", "yaw": 9}]},
        {"modules": [{"module": "scara_joint", "yaww": 0}]},
        {"modules": [{"module": "revolute", "axis": [0, 1]}]},
    ],
)
def test_schema_rejects_what_the_parser_rejects(doc: dict) -> None:
    """Typos, unknown modules and out-of-range values fail schema validation too."""
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(doc, spec_schema())
