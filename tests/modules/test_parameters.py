"""Typed parameters: validation of spec values and their xacro argument text."""

from __future__ import annotations

import math

import pytest

from modrobot.errors import ParameterError, Where
from modrobot.modules.parameters import Parameter, escape_xacro_text, format_float

HERE = Where("spec.yaml", 7, "modules[1].yaw")


def test_float_accepts_ints_and_checks_the_range() -> None:
    """Integers are numbers; values outside the range are refused with the range."""
    p = Parameter("yaw", "float", 0.0, range=(-1.0, 1.0), unit="rad")
    assert p.coerce(1, HERE) == 1.0
    with pytest.raises(
        ParameterError,
        match=r"spec.yaml:7: modules\[1\].yaw: expected a number "
        r"in \[-1, 1\] rad, got 2",
    ):
        p.coerce(2, HERE)


@pytest.mark.parametrize("value", ["1.5", True, None, [1.0], math.nan, math.inf])
def test_float_rejects_non_numbers(value: object) -> None:
    """Text, booleans, null, lists and non-finite values are not floats."""
    p = Parameter("yaw", "float", 0.0)
    with pytest.raises(ParameterError, match="expected a number"):
        p.coerce(value, HERE)


def test_vectors_check_size_components_and_zero() -> None:
    """A vector3 needs three numbers in range, and not all zero when nonzero is set."""
    p = Parameter("axis", "vector3", (0.0, 0.0, 1.0), range=(-1.0, 1.0), nonzero=True)
    assert p.coerce([0, 1, 0], HERE) == (0.0, 1.0, 0.0)
    for bad in ([0, 1], [0, 0, 2], [0, 0, 0], ["a", 0, 0], "0 0 1"):
        with pytest.raises(ParameterError):
            p.coerce(bad, HERE)


def test_choice_suggests_the_nearest_value() -> None:
    """A misspelt choice gets a suggestion."""
    p = Parameter("side", "choice", "left", choices=("left", "right"))
    with pytest.raises(ParameterError, match="did you mean 'right'"):
        p.coerce("rigth", HERE)


def test_xacro_text_of_floats_reads_back_exactly() -> None:
    """Floats are formatted so that they parse back to the same double."""
    for value in (0.1, 1.57, -3.1416, 1e-12, 123456.789, 2.0, 0.0, -0.0):
        text = format_float(value)
        assert float(text) == value
        assert "$" not in text and "<" not in text


def test_string_values_are_escaped_for_xacro() -> None:
    """``${`` and ``$(`` in text become literal in xacro's output."""
    assert escape_xacro_text("${x}") == "$${x}"
    assert escape_xacro_text("$(env HOME)") == "$$(env HOME)"
    assert escape_xacro_text("$$${x}") == "$$$${x}"
    assert escape_xacro_text("cost $5") == "cost $5"
    p = Parameter("label", "string", "")
    with pytest.raises(ParameterError):
        p.coerce("a\x00b", HERE)
