"""Design task files: parsed into typed values, checked against the catalog, one-line
errors naming file, line and key, and a JSON Schema that is current."""

from __future__ import annotations

import json
from pathlib import Path

import jsonschema
import numpy as np
import pytest

from modrobot._yaml import load_yaml
from modrobot.design.schema import design_schema
from modrobot.design.task import (
    CONSTRAINT_KEYS,
    OBJECTIVE_KEYS,
    TOP_KEYS,
    Choice,
    Range,
    load_task,
    parse_task,
    task_schema,
)
from modrobot.errors import DesignTaskError, ModrobotError
from tests.conftest import EXAMPLES, ROOT

SCHEMA_FILE = ROOT / "docs" / "design.schema.json"
HOSTILE = sorted((ROOT / "tests" / "hostile" / "design").glob("*.yaml"))
TASKS = sorted((EXAMPLES / "design").glob("*.yaml"))

FULL = """\
name: shelf
description: |
  Reach over a shelf.
base: {position: [0.1, 0, 0.5], rpy: [0, 0, 1.5707963267948966]}
inventory:
  - {module: fixed_base, params: {height: {range: [0.05, 0.3]}}}
  - {module: revolute, count: 4, params: {axis: {choice: [[0, 0, 1], [0, 1, 0], [0, 0, 1]]}}}
  - {module: link, count: 2, params: {length: {range: [0.1, 0.5], step: 0.05}, radius: 0.02}}
  - tool_flange
goals:
  - [0.4, 0.1, 0.3]
  - {position: [0.3, -0.2, 0.2], rpy: [3.141592653589793, 0, 0], angle_tolerance: 0.05}
ordered: true
obstacles:
  - {shape: box, size: [0.4, 0.4, 0.02], position: [0.5, 0, 0.15]}
  - {shape: sphere, size: 0.1, position: [0, 0.5, 0.5]}
  - {shape: cylinder, size: [0.05, 1], rpy: [1.5707963267948966, 0, 0]}
constraints: {max_dof: 6, min_dof: 2, max_mass: 8, collisions: false, torque_margin: 1.5}
objective: {mass: 1.0, modules: 0.1, manipulability: 0.5}
"""


def test_a_task_parses_into_typed_values(tmp_path: Path) -> None:
    """Every key of a task file lands in the typed task, defaults filled in."""
    path = tmp_path / "shelf.yaml"
    path.write_text(FULL)
    task = load_task(path)
    assert task.name == "shelf" and task.description == "Reach over a shelf."
    assert task.path == path and task.ordered
    assert np.allclose(task.base[:3, 3], [0.1, 0, 0.5])
    assert np.allclose(task.base[:3, :3] @ [1, 0, 0], [0, 1, 0])
    assert [i.module for i in task.inventory] == ["fixed_base", "revolute", "link", "tool_flange"]
    assert [i.role for i in task.inventory] == ["base", "joint", "link", "tool"]
    assert [i.count for i in task.inventory] == [1, 4, 2, 1]
    assert task.base_module == "fixed_base"
    assert task.inventory[0].params["height"] == Range(0.05, 0.3, None)
    assert task.inventory[1].params["axis"] == Choice(((0.0, 0.0, 1.0), (0.0, 1.0, 0.0)))
    assert task.inventory[2].params == {"length": Range(0.1, 0.5, 0.05), "radius": 0.02}
    first, second = task.goals
    assert first.rotation is None and first.tolerance == 1e-3
    assert second.rotation is not None and np.allclose(second.rotation @ [0, 0, 1], [0, 0, -1])
    assert second.angle_tolerance == 0.05
    assert [o.shape for o in task.obstacles] == ["box", "sphere", "cylinder"]
    assert task.obstacles[1].size == (0.1,)
    assert np.allclose(task.obstacles[2].pose[:3, :3] @ [0, 0, 1], [0, -1, 0])
    c = task.constraints
    assert (c.max_dof, c.min_dof, c.max_mass, c.collisions, c.torque_margin) == (
        6,
        2,
        8.0,
        False,
        1.5,
    )
    assert c.joint_limits and c.max_modules is None
    o = task.objective
    assert (o.mass, o.modules, o.manipulability, o.torque, o.dof) == (1.0, 0.1, 0.5, 0.0, 0.0)


def test_defaults_of_a_minimal_task() -> None:
    """A task of an inventory and goals: identity base, collisions and torques checked
    (margin 1), mass minimised; its name from the file, or 'design'."""
    task = parse_task(
        {"inventory": ["fixed_base", "revolute", "tool_flange"], "goals": [[0, 0, 1]]}
    )
    assert task.name == "design" and task.path is None
    assert np.array_equal(task.base, np.eye(4))
    assert task.constraints.collisions and task.constraints.torque_margin == 1.0
    assert task.objective.mass == 1.0 and not task.ordered and task.obstacles == ()


def test_errors_from_data_name_the_key() -> None:
    """Parsing plain data names the place it was given and the key path."""
    with pytest.raises(
        DesignTaskError, match=r"^<mine>: goals\[0\]\.position: expected a list of 3 numbers, got 2"
    ):
        parse_task({"inventory": ["fixed_base", "tool_flange"], "goals": [[0, 0]]}, "<mine>")


@pytest.mark.parametrize("path", HOSTILE, ids=[p.stem for p in HOSTILE])
def test_hostile_task_files_are_one_line_errors(path: Path) -> None:
    """Each malformed task file is one DesignTaskError line that names the file (and the
    line where there is one) and says what was expected."""
    first = path.read_bytes().split(b"\n", 1)[0].decode()
    expected = first.removeprefix("# expect: ")
    with pytest.raises(ModrobotError) as info:
        load_task(path)
    assert isinstance(info.value, DesignTaskError)
    text = str(info.value)
    assert "\n" not in text
    assert text.startswith(str(path)), text
    assert expected in text, text


@pytest.mark.parametrize("path", TASKS, ids=[p.stem for p in TASKS])
def test_example_tasks_parse_and_follow_the_schema(path: Path) -> None:
    """Every example task parses and validates against docs/design.schema.json."""
    load_task(path)
    data = json.loads(json.dumps(load_yaml(path.read_bytes(), str(path))))
    jsonschema.Draft202012Validator(json.loads(SCHEMA_FILE.read_text())).validate(data)


def test_the_full_task_follows_the_schema() -> None:
    """The task using every key validates against the schema."""
    data = json.loads(json.dumps(load_yaml(FULL)))
    jsonschema.Draft202012Validator(task_schema()).validate(data)


def test_committed_schema_matches_the_code() -> None:
    """docs/design.schema.json is what the code generates now."""
    assert json.loads(SCHEMA_FILE.read_text()) == design_schema(), (
        "regenerate with: python -m modrobot.design.schema docs/design.schema.json"
    )


def test_schema_keys_match_the_parser() -> None:
    """The schema allows exactly the keys the parser accepts."""
    schema = design_schema()
    jsonschema.Draft202012Validator.check_schema(schema)
    assert set(schema["properties"]) == set(TOP_KEYS)
    assert set(schema["properties"]["constraints"]["properties"]) == set(CONSTRAINT_KEYS)
    assert set(schema["properties"]["objective"]["properties"]) == set(OBJECTIVE_KEYS)


@pytest.mark.parametrize(
    "bad",
    [
        {"inventory": ["fixed_base", "revolute", "tool_flange"], "goals": [[0, 0, 1]], "goal": 1},
        {"inventory": ["fixed_base", "revolut", "tool_flange"], "goals": [[0, 0, 1]]},
        {
            "inventory": [{"module": "link", "params": {"lenght": 1}}, "fixed_base", "tool_flange"],
            "goals": [[0, 0, 1]],
        },
        {
            "inventory": [
                {"module": "link", "params": {"length": {"range": [0, 9]}}},
                "fixed_base",
            ],
            "goals": [[0, 0, 1]],
        },
        {
            "inventory": ["fixed_base", "tool_flange"],
            "goals": [[0, 0, 1]],
            "obstacles": [{"shape": "cube", "size": 1}],
        },
    ],
)
def test_the_schema_refuses_what_the_parser_refuses(bad: dict) -> None:
    """Unknown keys, modules and parameters and values out of range fail both."""
    with pytest.raises(DesignTaskError):
        parse_task(bad)
    assert list(jsonschema.Draft202012Validator(task_schema()).iter_errors(bad))
