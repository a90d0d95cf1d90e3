"""The kinds of value a setting takes, checked where settings are read from files.

A dataclass of settings (:class:`~modrobot.learning.mlsh.train_config.TrainConfig`,
:class:`~modrobot.learning.envs.config.ReachConfig`) compares its values in its checks;
a value of another kind (``gamma: abc``, ``max_steps: 2.5``, ``hidden: true``) would
fail there with a ``TypeError`` that names nothing. :func:`checked` turns it into an
error naming the file, the line and the key, and reads ``3e-4`` as the number YAML 1.2
says it is (YAML 1.1, which PyYAML reads, makes it a string).
"""

from __future__ import annotations

import re
from typing import Any

from ..errors import LearningError

KINDS: dict[str, tuple[type, str]] = {
    "bool": (bool, "true or false"),
    "int": (int, "an integer"),
    "float": (float, "a number"),
    "str": (str, "a string"),
}
"""A setting's annotation (as written) -> its type and how to say it."""

_NUMBER = re.compile(r"[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?")
"""A number as YAML 1.2 writes it."""


def checked(annotation: str, value: Any, label: str) -> Any:
    """``value`` for a setting annotated ``annotation`` (``int``, ``float | None``, ...):
    an integer for a number setting as a float, ``3e-4`` as a number; any other kind an
    error ``"{label}: expected ..., got ..."`` (``label``: where, and the key).
    Annotations of other types pass the value through (their own checks apply).

    Raises:
        LearningError: The value is not of the setting's kind.
    """
    parts = [p.strip() for p in annotation.split("|")]
    optional = "None" in parts
    kinds = [p for p in parts if p != "None"]
    if len(kinds) != 1 or kinds[0] not in KINDS:
        return value
    kind, said = KINDS[kinds[0]]
    if value is None and optional:
        return value
    if kind is float and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    if kind is float and isinstance(value, str) and _NUMBER.fullmatch(value):
        return float(value)
    if type(value) is not kind:
        raise LearningError(
            f"{label}: expected {said}{' or null' if optional else ''}, got {_shown(value)}"
        )
    return value


def _shown(value: Any) -> str:
    """``value`` as YAML writes it (``true``, ``null``), else its repr."""
    if value is True or value is False:
        return "true" if value else "false"
    return "null" if value is None else repr(value)
