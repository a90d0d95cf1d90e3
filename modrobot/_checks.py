"""Small input checks shared by the spec and catalog parsers."""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from typing import Any

from ._yaml import line_of
from .errors import ModrobotError, SpecError, Where, did_you_mean

Fail = Callable[[Where, str], ModrobotError]


def spec_fail(where: Where, problem: str) -> ModrobotError:
    """Default error factory: a :class:`SpecError`."""
    return SpecError(where, problem)


def kind_of(value: Any) -> str:
    """A short description of a value's type for messages."""
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, dict):
        return "a mapping"
    if isinstance(value, (list, tuple)):
        return "a list"
    if isinstance(value, str):
        return f"text {value!r}" if len(value) < 40 else "text"
    if value is None:
        return "nothing (null)"
    if isinstance(value, (int, float)):
        return f"the number {value:g}"
    return type(value).__name__


def check_mapping(
    value: Any,
    where: Where,
    *,
    allowed: Iterable[str],
    required: Iterable[str] = (),
    fail: Fail = spec_fail,
    what: str = "key",
) -> dict[str, Any]:
    """Check that ``value`` is a mapping with only ``allowed`` keys and all ``required`` ones."""
    if not isinstance(value, dict):
        raise fail(where, f"expected a mapping, got {kind_of(value)}")
    allowed = list(allowed)
    for key in value:
        if key not in allowed:
            raise fail(
                where.at(key, line_of(value, key)),
                f"unknown {what} {key!r}{did_you_mean(key, allowed)}"
                f" (allowed: {', '.join(allowed)})",
            )
    for key in required:
        if key not in value:
            raise fail(where, f"missing required {what} {key!r}")
    return value


def get_str(
    mapping: dict[str, Any],
    key: str,
    where: Where,
    *,
    default: str | None = None,
    fail: Fail = spec_fail,
) -> str:
    """``mapping[key]`` as non-empty text."""
    if key not in mapping:
        if default is None:
            raise fail(where, f"missing required key {key!r}")
        return default
    value = mapping[key]
    if not isinstance(value, str) or not value:
        raise fail(where.at(key, line_of(mapping, key)), f"expected text, got {kind_of(value)}")
    return value


def get_number(
    mapping: dict[str, Any],
    key: str,
    where: Where,
    *,
    default: float | None = None,
    low: float | None = None,
    high: float | None = None,
    fail: Fail = spec_fail,
) -> float:
    """``mapping[key]`` as a finite float within ``[low, high]``."""
    if key not in mapping:
        if default is None:
            raise fail(where, f"missing required key {key!r}")
        return default
    value = mapping[key]
    here = where.at(key, line_of(mapping, key))
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise fail(here, f"expected a number, got {kind_of(value)}")
    value = float(value)
    if not math.isfinite(value):
        raise fail(here, f"expected a finite number, got {value}")
    if low is not None and value < low:
        raise fail(here, f"expected a number >= {low:g}, got {value:g}")
    if high is not None and value > high:
        raise fail(here, f"expected a number <= {high:g}, got {value:g}")
    return value


def is_identifier(name: str) -> bool:
    """Whether ``name`` is usable as an instance id or a local link/joint name."""
    return (
        bool(name) and name.replace("_", "a").isalnum() and name.isascii() and not name[0].isdigit()
    )
