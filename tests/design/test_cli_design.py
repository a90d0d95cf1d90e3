"""``modrobot design``: the folder written, one-line errors for bad input."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from modrobot.cli import main

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples" / "design"
HOSTILE = ROOT / "tests" / "hostile" / "design"


def one_error_line(capsys: pytest.CaptureFixture[str]) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    errors = [line for line in err if line.startswith("error: ")]
    assert len(errors) == 1 and "Traceback" not in "\n".join(err), err
    return errors[0]


def test_design_writes_the_folder(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """The example task: exit 0, the best design named, its spec builds."""
    out = tmp_path / "planar"
    code = main(
        ["design", str(EXAMPLES / "planar_reach.yaml"), "-o", str(out), "--quiet", "--no-pictures"]
    )
    text = capsys.readouterr().out
    assert code == 0, text
    assert "exhaustive, exact" in text and "best design" in text
    data = json.loads((out / "report.json").read_text())
    assert data["feasible"] and data["exact"]
    assert main(["build", str(out / "design_1.yaml"), "-o", str(tmp_path / "build")]) == 0


def test_no_solution_is_one_error_line_naming_the_constraint(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A task nothing can do: exit 2, one error line with the tightest constraint, and the
    report written all the same."""
    out = tmp_path / "none"
    code = main(["design", str(EXAMPLES / "out_of_reach.yaml"), "-o", str(out), "--quiet"])
    assert code == 2
    line = one_error_line(capsys)
    assert "no design in the inventory can do task 'out_of_reach'" in line
    assert "reach[0]" in line and "report.md" in line
    assert (out / "report.json").is_file()


@pytest.mark.parametrize(
    ("args", "match"),
    [
        (["--workers", "0"], "--workers: expected at least 1"),
        (["--budget", "0"], "--budget: expected at least 1"),
        (["--top", "0"], "--top: expected at least 1"),
        (["--method", "genetic"], "invalid choice: 'genetic'"),
        (["--backend", "slurm"], "invalid choice: 'slurm'"),
    ],
)
def test_bad_options_are_one_error_line(
    args: list[str], match: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Wrong options: exit 2 and one error line."""
    task = str(EXAMPLES / "planar_reach.yaml")
    assert main(["design", task, "-o", str(tmp_path / "x"), "--quiet", *args]) == 2
    assert match in one_error_line(capsys)


def test_a_missing_task_file_is_one_error_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A task file that does not exist: exit 2, the file named."""
    missing = tmp_path / "nope.yaml"
    assert main(["design", str(missing), "-o", str(tmp_path / "x")]) == 2
    assert "nope.yaml" in one_error_line(capsys)


def test_a_bad_task_file_says_where(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """An unknown module in the inventory: file:line, the name and a suggestion."""
    bad = tmp_path / "bad.yaml"
    bad.write_text(
        "name: bad\ninventory:\n  - fixed_base\n  - revolut\n  - tool_flange\n"
        "goals:\n  - [0.3, 0, 0.3]\n"
    )
    assert main(["design", str(bad), "-o", str(tmp_path / "x")]) == 2
    line = one_error_line(capsys)
    assert f"{bad}:4" in line and "'revolut'" in line and "did you mean 'revolute'" in line


@pytest.mark.parametrize(
    "path", sorted(HOSTILE.glob("*.yaml")) if HOSTILE.is_dir() else [], ids=lambda p: p.name
)
def test_hostile_task_files_are_one_error_line(
    path: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Every hostile task file: exit 2, one error line naming the file."""
    assert main(["design", str(path), "-o", str(tmp_path / "x"), "--quiet"]) == 2
    assert path.name in one_error_line(capsys)


def test_an_output_folder_of_someone_elses_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """-o onto a folder holding a user's file: exit 2, the file left in place."""
    (tmp_path / "mine.txt").write_text("keep")
    task = str(EXAMPLES / "planar_reach.yaml")
    assert main(["design", task, "-o", str(tmp_path), "--quiet", "--no-pictures"]) == 2
    assert "mine.txt" in one_error_line(capsys)
    assert (tmp_path / "mine.txt").read_text() == "keep"


def test_the_docs_task_is_the_example() -> None:
    """docs/design.md shows examples/design/planar_reach.yaml as it is."""
    from tests.test_docs import doc_files

    files = doc_files(ROOT / "docs" / "design.md")
    assert files["planar_reach.yaml"] == (EXAMPLES / "planar_reach.yaml").read_text()


@pytest.mark.parametrize("seconds", [0.0, 2.3])
def test_a_slow_kernel_load_is_said(
    seconds: float,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """When loading the compiled kernels takes over 2 s (a compile: the first search after
    install), the CLI says so on stderr before the search; a quick load says nothing."""
    import importlib
    import time

    evaluate = importlib.import_module("modrobot.design.evaluate")
    real = evaluate.warm
    real()  # loaded (or compiled) now: the only delay below is the sleep

    def slow() -> float:
        time.sleep(seconds)
        return real()

    monkeypatch.setattr(evaluate, "warm", slow)
    out = tmp_path / "planar"
    task = str(EXAMPLES / "planar_reach.yaml")
    assert main(["design", task, "-o", str(out), "--no-pictures"]) == 0
    said = "compiling the search's kernels" in capsys.readouterr().err
    assert said == (seconds > 2.0)
