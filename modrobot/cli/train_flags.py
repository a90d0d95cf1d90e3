"""Command-line options of ``modrobot train``, generated from :class:`TrainConfig`.

Every setting becomes a flag (``--sub-lr 1e-4``, ``--normalize-obs false``); nested
``env`` settings are given as ``--set env.max_steps=100``.
"""

from __future__ import annotations

import argparse
import ast
import dataclasses
import inspect
import itertools
from typing import Any

from ..learning.mlsh.train_config import TrainConfig


def field_docs() -> dict[str, str]:
    """The docstring written under each field of :class:`TrainConfig`."""
    tree = ast.parse(inspect.getsource(TrainConfig))
    cls = tree.body[0]
    docs: dict[str, str] = {}
    body = getattr(cls, "body", [])
    for node, nxt in itertools.pairwise(body):
        if (
            isinstance(node, ast.AnnAssign)
            and isinstance(node.target, ast.Name)
            and isinstance(nxt, ast.Expr)
            and isinstance(nxt.value, ast.Constant)
        ):
            docs[node.target.id] = " ".join(str(nxt.value.value).split())
    return docs


def _bool(text: str) -> bool:
    low = text.lower()
    if low in ("1", "true", "yes", "on"):
        return True
    if low in ("0", "false", "no", "off"):
        return False
    raise argparse.ArgumentTypeError(f"expected true or false, got {text!r}")


def add_config_flags(parser: argparse.ArgumentParser) -> None:
    """One ``--flag`` per scalar setting, defaulting to "not given"."""
    docs = field_docs()
    group = parser.add_argument_group("settings (override the config file)")
    for f in dataclasses.fields(TrainConfig):
        if f.name == "env":
            continue
        flag = "--" + f.name.replace("_", "-")
        default = f.default
        kind: Any = type(default)
        if isinstance(default, bool):
            kind = _bool
        group.add_argument(
            flag,
            dest=f"cfg_{f.name}",
            type=kind,
            default=None,
            metavar=f.name.upper(),
            help=docs.get(f.name, ""),
        )


def overrides_from(args: argparse.Namespace) -> dict[str, Any]:
    """The settings given on the command line."""
    out = {}
    for f in dataclasses.fields(TrainConfig):
        value = getattr(args, f"cfg_{f.name}", None)
        if value is not None:
            out[f.name] = value
    return out
