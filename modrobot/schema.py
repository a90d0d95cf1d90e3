"""JSON Schema of the spec format, generated from the parser's keys and the catalog.

Editors that speak JSON Schema (VS Code's YAML extension, JetBrains IDEs) validate and
complete spec files with it; ``docs/spec.schema.json`` is this schema for the built-in
catalog (``modrobot schema -o docs/spec.schema.json`` regenerates it).
"""

from __future__ import annotations

from typing import Any

from .modules.catalog import Catalog
from .modules.parameters import MAX_STRING, Parameter

IDENTIFIER = "^[A-Za-z_][A-Za-z0-9_]*$"


def parameter_schema(p: Parameter) -> dict[str, Any]:
    """The JSON Schema of one parameter's value."""
    out: dict[str, Any]
    if p.type in ("float", "int"):
        out = {"type": "number" if p.type == "float" else "integer"}
        if p.range is not None:
            out["minimum"], out["maximum"] = p.range
    elif p.type == "bool":
        out = {"type": "boolean"}
    elif p.type == "choice":
        out = {"enum": list(p.choices or ())}
    elif p.type == "string":
        out = {"type": "string", "maxLength": MAX_STRING}
    else:
        size = 3 if p.type == "vector3" else 4
        item: dict[str, Any] = {"type": "number"}
        if p.type == "rgba":
            item.update(minimum=0, maximum=1)
        elif p.range is not None:
            item["minimum"], item["maximum"] = p.range
        out = {"type": "array", "items": item, "minItems": size, "maxItems": size}
    out["default"] = list(p.default) if isinstance(p.default, tuple) else p.default
    text = p.description + (f" [{p.unit}]" if p.unit else "")
    if text:
        out["description"] = text.strip()
    return out


def _limits_schema() -> dict[str, Any]:
    fields: dict[str, Any] = {k: {"type": "number"} for k in ("lower", "upper")}
    fields.update({k: {"type": "number", "minimum": 0} for k in ("velocity", "effort")})
    flat = {"type": "object", "properties": fields, "additionalProperties": False}
    return {
        "description": "Narrowed joint limits: {lower, upper, velocity, effort}, or a mapping "
        "from the module's joint names to such mappings.",
        "anyOf": [flat, {"type": "object", "additionalProperties": flat}],
    }


def _actuator_schema() -> dict[str, Any]:
    fields = {
        k: {"type": "number", "minimum": 0}
        for k in ("kp", "kv", "damping", "armature", "frictionloss")
    }
    flat = {"type": "object", "properties": fields, "additionalProperties": False}
    return {
        "description": "Actuator gains: {kp, kv, damping, armature, frictionloss}, or a mapping "
        "from the module's joint names to such mappings.",
        "anyOf": [flat, {"type": "object", "additionalProperties": flat}],
    }


def spec_schema(catalog: Catalog | None = None) -> dict[str, Any]:
    """The JSON Schema (draft 2020-12) of a robot spec for ``catalog``'s modules."""
    catalog = catalog or Catalog.default()
    modules = list(catalog)
    names = [m.name for m in modules]
    defs: dict[str, Any] = {
        "limits": _limits_schema(),
        "actuator": _actuator_schema(),
    }
    branches = []
    for m in modules:
        props: dict[str, Any] = {
            "module": {"const": m.name, "description": m.description},
            "id": {
                "type": "string",
                "pattern": IDENTIFIER,
                "description": "Instance id: the prefix of its links, joints and frames.",
            },
            "attach": {
                "type": "string",
                "pattern": r"^[A-Za-z_]\w*(\.[A-Za-z_]\w*)?$",
                "description": "'<id>' or '<id>.<connector>' to mount on (default: "
                "the previous module, first free connector that fits).",
            },
        }
        if m.joints:
            props["limits"] = {"$ref": "#/$defs/limits"}
            props["actuator"] = {"$ref": "#/$defs/actuator"}
        for p in m.parameters:
            props[p.name] = parameter_schema(p)
        defs[f"module_{m.name}"] = {
            "type": "object",
            "properties": props,
            "required": ["module"],
            "additionalProperties": False,
        }
        branches.append(
            {
                "if": {"properties": {"module": {"const": m.name}}, "required": ["module"]},
                "then": {"$ref": f"#/$defs/module_{m.name}"},
            }
        )
    defs["item"] = {
        "anyOf": [
            {"type": "string", "enum": names, "description": "A module with default values."},
            {
                "type": "object",
                "required": ["module"],
                "properties": {"module": {"enum": names}},
                "allOf": branches,
            },
        ]
    }
    return {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": "modrobot robot spec",
        "description": "A robot as a list of catalog modules, base first "
        "(see docs/spec-format.md).",
        "type": "object",
        "required": ["modules"],
        "additionalProperties": False,
        "properties": {
            "name": {
                "type": "string",
                "pattern": IDENTIFIER,
                "description": "Robot name (default: the file name).",
            },
            "description": {"type": "string"},
            "catalogs": {
                "type": "array",
                "items": {"type": "string"},
                "description": "Extra module folders, relative to the spec file.",
            },
            "modules": {"type": "array", "minItems": 1, "items": {"$ref": "#/$defs/item"}},
        },
        "$defs": defs,
    }
