"""The documentation's examples run: the worked catalog example builds as written."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import pytest

from modrobot.cli import main
from tests.conftest import ROOT

FILE_MARK = re.compile(r"^(?:#|<!--) file: (\S+)")


def doc_files(doc: Path) -> dict[str, str]:
    """Code blocks whose first line is a 'file:' comment, by file name."""
    files = {}
    for block in re.findall(r"```[a-z]*\n(.*?)```", doc.read_text(), re.S):
        first, _, rest = block.partition("\n")
        mark = FILE_MARK.match(first)
        if mark:
            files[mark.group(1)] = rest
    return files


def test_catalog_worked_example_checks_and_builds(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """docs/catalog.md's module passes `catalog check`, and its spec builds with the
    names the text promises."""
    files = doc_files(ROOT / "docs" / "catalog.md")
    assert set(files) == {
        "my_modules/wrist_roll/module.yaml",
        "my_modules/wrist_roll/wrist_roll.urdf.xacro",
        "wrist_arm.yaml",
    }
    for name, text in files.items():
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_text(text)
    monkeypatch.chdir(tmp_path)
    assert main(["--catalog", "my_modules", "catalog", "check", "wrist_roll"]) == 0
    assert main(["build", "wrist_arm.yaml"]) == 0
    out = capsys.readouterr().out
    assert "ok: fixed_base -> wrist_roll -> tool_flange" in out
    from modrobot import Assembly

    asm = Assembly.from_yaml("wrist_arm.yaml")
    assert "roll1_roll" in asm.joint_names
    assert {"roll1_housing", "roll1_rotor", "roll1_flange"} <= set(asm.urdf.links)


def test_readme_commands_are_those_ci_runs() -> None:
    """The README's test command is the one .ci/run runs."""
    readme = (ROOT / "README.md").read_text()
    blocks = re.findall(r"```bash\n(.*?)```", readme, re.S)
    test_command = next(b.strip() for b in blocks if "pytest" in b)
    assert test_command in (ROOT / ".ci" / "run").read_text()
    assert any("modrobot build examples/scara_4dof.yaml" in b for b in blocks)


def test_learning_doc_examples_run(monkeypatch: pytest.MonkeyPatch) -> None:
    """Every Python example of docs/learning.md runs as written (from the project root)."""
    monkeypatch.chdir(ROOT)
    blocks = re.findall(r"```python\n(.*?)```", (ROOT / "docs" / "learning.md").read_text(), re.S)
    assert len(blocks) >= 2
    namespace: dict[str, object] = {}
    for block in blocks:
        exec(compile(block, "docs/learning.md", "exec"), namespace)
    assert namespace["ts"].task_names == ["3dof_O", "3dof_H", "4dof_O", "4dof_H"]  # type: ignore[attr-defined]
    jf: Any = namespace["jf"]
    assert jf.layout["jacobian"].labels[:2] == ("jacobian[j1_joint][x]", "jacobian[j1_joint][y]")
    assert jf.layout["error_gradient"].size == 3
