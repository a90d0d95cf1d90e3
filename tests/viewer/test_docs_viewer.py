"""docs/viewer.md: its Python example runs as written (from the project root)."""

from __future__ import annotations

import re

import pytest

from tests.conftest import ROOT


def test_the_python_example_runs(monkeypatch: pytest.MonkeyPatch, capsys) -> None:
    """The page's one Python block runs, serving on a free port, and prints its address."""
    text = (ROOT / "docs" / "viewer.md").read_text(encoding="utf-8")
    blocks = re.findall(r"```python\n(.*?)```", text, re.S)
    assert len(blocks) == 1
    monkeypatch.chdir(ROOT)
    exec(compile(blocks[0], "docs/viewer.md", "exec"), {"__name__": "docs_viewer"})
    assert re.fullmatch(r"http://127\.0\.0\.1:\d+\n", capsys.readouterr().out)
