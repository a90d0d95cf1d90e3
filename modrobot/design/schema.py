"""JSON Schema of design task files, generated from the parser's keys and the catalog.

``docs/design.schema.json`` is this schema for the built-in catalog; regenerate it with
``python -m modrobot.design.schema docs/design.schema.json``.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

from ..modules.catalog import Catalog
from ..modules.parameters import Parameter
from ..schema import parameter_schema
from . import task as t

_NUMBER = {"type": "number"}


def _vector(n: int, description: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {"type": "array", "items": _NUMBER, "minItems": n, "maxItems": n}
    if description:
        out["description"] = description
    return out


def _pose_props() -> dict[str, Any]:
    return {
        "position": _vector(3, "Position in the world [m]."),
        "rpy": _vector(3, "Orientation: roll, pitch, yaw about the fixed x, y, z axes [rad]."),
    }


def _param_spec(p: Parameter, ref: str) -> dict[str, Any]:
    """A parameter's entry in an inventory item: a value, a choice or a range; ``ref``
    points at the schema of one value."""
    described = parameter_schema(p).get("description", p.name)
    value = {"$ref": ref}
    branches: list[dict[str, Any]] = [
        value,
        {
            "type": "object",
            "description": "One of these values.",
            "properties": {"choice": {"type": "array", "items": value, "minItems": 1}},
            "required": ["choice"],
            "additionalProperties": False,
        },
    ]
    if p.type in ("float", "int"):
        bound: dict[str, Any] = {"type": "number"}
        if p.range is not None:
            bound.update(minimum=p.range[0], maximum=p.range[1])
        branches.append(
            {
                "type": "object",
                "description": "A number in [lo, hi]; step: the grid of an enumeration.",
                "properties": {
                    "range": {"type": "array", "items": bound, "minItems": 2, "maxItems": 2},
                    "step": {"type": "number", "exclusiveMinimum": 0},
                },
                "required": ["range"],
                "additionalProperties": False,
            }
        )
    return {"anyOf": branches, "description": described}


def design_schema(catalog: Catalog | None = None) -> dict[str, Any]:
    """The JSON Schema (draft 2020-12) of a design task for ``catalog``'s modules."""
    catalog = catalog or Catalog.default()
    modules = list(catalog)
    names = [m.name for m in modules]
    defs: dict[str, Any] = {}
    branches = []
    for m in modules:
        params = {}
        for p in m.parameters:
            value = parameter_schema(p)
            value.pop("default", None)
            defs[f"value_{m.name}_{p.name}"] = value
            params[p.name] = _param_spec(p, f"#/$defs/value_{m.name}_{p.name}")
        defs[f"item_{m.name}"] = {
            "type": "object",
            "properties": {
                "module": {"const": m.name, "description": m.description},
                "count": {"type": "integer", "minimum": 1, "maximum": t.MAX_COUNT},
                "params": {"type": "object", "properties": params, "additionalProperties": False},
            },
            "required": ["module"],
            "additionalProperties": False,
        }
        branches.append(
            {
                "if": {"properties": {"module": {"const": m.name}}, "required": ["module"]},
                "then": {"$ref": f"#/$defs/item_{m.name}"},
            }
        )
    positive = {"type": "number", "exclusiveMinimum": 0}
    weight = {"type": "number", "minimum": 0}
    goal = {
        "anyOf": [
            _vector(3, "A position in the world [m]."),
            {
                "type": "object",
                "properties": {
                    **_pose_props(),
                    "tolerance": {**positive, "description": "Position tolerance [m]."},
                    "angle_tolerance": {**positive, "description": "Angle tolerance [rad]."},
                },
                "required": ["position"],
                "additionalProperties": False,
            },
        ]
    }
    obstacle = {
        "type": "object",
        "properties": {
            "shape": {"enum": list(t.SHAPES)},
            "size": {
                "description": "box: full extents x, y, z; sphere: [radius]; cylinder: "
                "[radius, length] [m].",
                "anyOf": [
                    {"type": "array", "items": positive, "minItems": 1, "maxItems": 3},
                    positive,
                ],
            },
            **_pose_props(),
        },
        "required": ["shape", "size"],
        "additionalProperties": False,
    }
    count = {"type": ["integer", "null"], "minimum": 0}
    constraints = {
        "type": "object",
        "properties": {
            "max_dof": count,
            "min_dof": count,
            "max_mass": {"type": ["number", "null"], "exclusiveMinimum": 0},
            "max_modules": {"type": ["integer", "null"], "minimum": 2},
            "collisions": {"type": "boolean"},
            "torque_margin": {"type": ["number", "null"], "exclusiveMinimum": 0},
            "joint_limits": {"type": "boolean"},
        },
        "additionalProperties": False,
    }
    return {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": "modrobot design task",
        "description": "What a robot must do and the modules it may be built from "
        "(see docs/design.md).",
        "type": "object",
        "required": ["inventory", "goals"],
        "additionalProperties": False,
        "properties": {
            "name": {"type": "string", "minLength": 1, "maxLength": t.MAX_NAME},
            "description": {"type": "string"},
            "base": {"type": "object", "properties": _pose_props(), "additionalProperties": False},
            "inventory": {
                "type": "array",
                "minItems": 1,
                "items": {
                    "anyOf": [
                        {"enum": names, "description": "One module with default values."},
                        {
                            "type": "object",
                            "required": ["module"],
                            "properties": {"module": {"enum": names}},
                            "allOf": branches,
                        },
                    ]
                },
            },
            "goals": {"type": "array", "minItems": 1, "items": goal},
            "ordered": {"type": "boolean", "description": "The goals are a path, in order."},
            "obstacles": {"type": "array", "items": obstacle},
            "constraints": constraints,
            "objective": {
                "type": "object",
                "properties": dict.fromkeys(t.OBJECTIVE_KEYS, weight),
                "additionalProperties": False,
            },
        },
        "$defs": defs,
    }


def main(argv: list[str] | None = None) -> int:
    """Write the schema of the default catalog to the file given (atomically)."""
    from .._files import write_atomic

    args = sys.argv[1:] if argv is None else argv
    text = json.dumps(design_schema(), indent=2) + "\n"
    if not args:
        sys.stdout.write(text)
        return 0
    write_atomic(Path(args[0]), text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
