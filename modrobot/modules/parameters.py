"""Typed module parameters: declaration, validation of spec values, and xacro arguments.

A parameter's value reaches the xacro macro only as text that this module formats itself
(``repr`` of a validated float, ``"true"``/``"false"``, a catalog-declared choice, or an
escaped string), so a spec value can never inject xacro expressions or XML markup.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Any

from ..errors import ParameterError, Where, did_you_mean

TYPES = ("float", "int", "bool", "choice", "string", "vector3", "rgba")
"""The parameter types a module may declare."""

_XACRO_SUBST = re.compile(r"(\$+)([{(])")
MAX_STRING = 200
"""Longest accepted value of a ``string`` parameter [characters]."""


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def format_float(value: float) -> str:
    """Shortest text that reads back as exactly ``value`` (``1.5``, ``2``, ``1e-05``)."""
    text = repr(float(value))
    if text.endswith(".0"):
        text = text[:-2]
    return "0" if text == "-0" else text


def show_value(value: Any) -> str:
    """A parameter value as a report shows it: numbers in ``%g``, vectors in brackets."""
    if isinstance(value, list | tuple):
        return "[" + ", ".join(f"{v:g}" for v in value) + "]"
    if isinstance(value, float):
        return f"{value:g}"
    return str(value)


def escape_xacro_text(text: str) -> str:
    """Escape ``${`` and ``$(`` so that xacro outputs ``text`` literally."""
    return _XACRO_SUBST.sub(lambda m: "$" + m.group(1) + m.group(2), text)


@dataclass(frozen=True)
class Parameter:
    """One declared parameter of a module.

    Attributes:
        name: Parameter name, also the xacro macro argument.
        type: One of :data:`TYPES`.
        default: Value used when a spec does not set it (already validated).
        range: Inclusive ``(low, high)`` bound for numbers, per component for vectors.
        unit: Unit of the value, for people (``"m"``, ``"rad"``); ``None`` if unitless.
        description: One sentence for ``modrobot catalog show``.
        choices: Allowed values of a ``choice`` parameter.
        nonzero: For vectors: the zero vector is rejected (axes).
    """

    name: str
    type: str
    default: Any
    range: tuple[float, float] | None = None
    unit: str | None = None
    description: str = ""
    choices: tuple[str, ...] | None = None
    nonzero: bool = False

    def describe(self) -> str:
        """What a valid value looks like, e.g. ``a number in [0.02, 2] m``."""
        unit = f" {self.unit}" if self.unit else ""
        bound = ""
        if self.range is not None:
            bound = f" in [{self.range[0]:g}, {self.range[1]:g}]"
        if self.type == "float":
            return f"a number{bound}{unit}"
        if self.type == "int":
            return f"an integer{bound}{unit}"
        if self.type == "bool":
            return "true or false"
        if self.type == "choice":
            return "one of " + ", ".join(repr(c) for c in self.choices or ())
        if self.type == "string":
            return f"text of at most {MAX_STRING} characters"
        if self.type == "vector3":
            extra = ", not all zero" if self.nonzero else ""
            return f"a list of 3 numbers{bound}{unit}{extra}"
        return "a list of 4 numbers in [0, 1] (red, green, blue, alpha)"

    def coerce(self, value: Any, where: Where) -> Any:
        """Validate a value from a spec and return it normalized.

        Raises:
            ParameterError: The value has the wrong type or is out of range; the message
                says what was expected and what was found.
        """
        expected = self.describe()

        def fail(found: str) -> ParameterError:
            return ParameterError(where, f"expected {expected}, got {found}")

        if self.type == "float":
            if not _is_number(value):
                raise fail(_found(value))
            return self._check_bound(float(value), fail)
        if self.type == "int":
            if isinstance(value, float) and value.is_integer():
                value = int(value)
            if not isinstance(value, int) or isinstance(value, bool):
                raise fail(_found(value))
            return int(self._check_bound(value, fail))
        if self.type == "bool":
            if not isinstance(value, bool):
                raise fail(_found(value))
            return value
        if self.type == "choice":
            if not isinstance(value, str) or value not in (self.choices or ()):
                hint = did_you_mean(value, self.choices or ()) if isinstance(value, str) else ""
                raise ParameterError(where, f"expected {expected}, got {_found(value)}{hint}")
            return value
        if self.type == "string":
            if not isinstance(value, str):
                raise fail(_found(value))
            if len(value) > MAX_STRING or any(ord(c) < 32 and c not in "\t" for c in value):
                raise fail(f"text of {len(value)} characters or with control characters")
            return value
        size = 3 if self.type == "vector3" else 4
        if not isinstance(value, (list, tuple)) or len(value) != size:
            raise fail(_found(value))
        out = []
        for item in value:
            if not _is_number(item):
                raise fail(f"{_found(item)} in the list")
            out.append(self._check_bound(float(item), fail))
        if self.type == "rgba":
            for channel, c in zip(("red", "green", "blue", "alpha"), out, strict=True):
                if not 0.0 <= c <= 1.0:
                    shown = "[" + ", ".join(f"{v:g}" for v in out) + "]"
                    raise fail(f"{shown}, whose {channel} {c:g} is outside [0, 1]")
        if self.nonzero and all(c == 0.0 for c in out):
            raise fail("the zero vector")
        return tuple(out)

    def _check_bound(self, value: float, fail: Any) -> float:
        if isinstance(value, float) and not math.isfinite(value):
            raise fail(repr(value))
        if self.range is not None and not self.range[0] <= value <= self.range[1]:
            raise fail(f"{value:g}")
        return value

    def to_xacro(self, value: Any) -> str:
        """The macro argument text for a value already passed through :meth:`coerce`."""
        if self.type == "float":
            return format_float(value)
        if self.type == "int":
            return str(int(value))
        if self.type == "bool":
            return "true" if value else "false"
        if self.type == "choice":
            return str(value)
        if self.type == "string":
            return escape_xacro_text(str(value))
        return " ".join(format_float(v) for v in value)

    def to_json(self) -> dict[str, Any]:
        """This declaration as plain data (for reports and the JSON Schema)."""
        out: dict[str, Any] = {"type": self.type, "default": _plain(self.default)}
        if self.range is not None:
            out["range"] = list(self.range)
        if self.unit:
            out["unit"] = self.unit
        if self.choices:
            out["choices"] = list(self.choices)
        if self.description:
            out["description"] = self.description
        return out


def _plain(value: Any) -> Any:
    return list(value) if isinstance(value, tuple) else value


def _found(value: Any) -> str:
    if isinstance(value, bool):
        return f"boolean {str(value).lower()}"
    if isinstance(value, str):
        shown = value if len(value) <= 40 else value[:37] + "..."
        return f"text {shown!r}"
    if value is None:
        return "nothing (null)"
    if isinstance(value, (list, tuple)):
        return f"a list of {len(value)} items"
    if isinstance(value, dict):
        return "a mapping"
    if _is_number(value):
        return f"{value:g}"
    return type(value).__name__
