"""Folders `modrobot import-urdf -o DIR` replaces, and leftovers of interrupted imports,
as data (beside tests/hostile/test_builds.py's cases for builds).

An import replaces only an empty folder or an earlier import (its marker
``.modrobot-import.json`` lists every file it wrote, and the folder holds nothing else);
leftovers of a dead import (``.NAME.tmp-PID-*``, ``.NAME.old-PID-*``) are cleaned by the
next one, as for builds (one implementation: modrobot._marked).
"""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import pytest

from modrobot.cli import main
from modrobot.importers.urdf.importer import MARKER
from tests.hostile.folders import apply_changes, snapshot
from tests.hostile.test_imports import DEFAULTS, TEMPLATE

# (case, base: "import" = an earlier import, "none" = nothing, files to add (path -> text)
#  or delete (path -> None), the foreign file the one-line refusal must name)
NOT_AN_IMPORT: list[tuple[str, str, dict[str, str | None], str]] = [
    (
        "a project folder with its own import.json",
        "none",
        {"import.json": "{}", "thesis.tex": "months of work"},
        "import.json",
    ),
    ("a project folder without import.json", "none", {"notes.txt": "mine"}, "notes.txt"),
    ("an import plus a file of the user", "import", {"notes.txt": "mine"}, "notes.txt"),
    ("an import plus a file in modules", "import", {"modules/mine.stl": "s"}, "modules/mine.stl"),
    ("an import plus an empty folder", "import", {"data/": ""}, "data"),
    ("an import whose marker does not parse", "import", {MARKER: "{no"}, MARKER),
    (
        "an import whose marker is a build's",
        "import",
        {MARKER: '{"format": "modrobot-build", "version": 1, "files": []}'},
        MARKER,
    ),
    ("an import without its marker", "import", {MARKER: None}, "import.json"),
]

# (case, base, changes): folders an import replaces
REPLACEABLE: list[tuple[str, str, dict[str, str | None]]] = [
    ("an empty folder", "none", {}),
    ("an earlier import", "import", {}),
    ("an earlier import missing a file", "import", {"import.json": None}),
]


@pytest.fixture(scope="module")
def urdf(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("urdf") / "odd.urdf"
    path.write_text(TEMPLATE.format(**DEFAULTS))
    return path


def _import(urdf: Path, out: Path) -> int:
    return main(["import-urdf", str(urdf), "--tip", "tool", "-o", str(out)])


def _prepare(urdf: Path, folder: Path, base: str, changes: dict[str, str | None]) -> None:
    if base == "import":
        assert _import(urdf, folder) == 0
    else:
        folder.mkdir(parents=True)
    apply_changes(folder, changes)


@pytest.mark.parametrize(
    ("case", "base", "changes", "expected"), NOT_AN_IMPORT, ids=[c[0] for c in NOT_AN_IMPORT]
)
def test_a_folder_that_is_not_provably_an_import_survives(
    urdf: Path,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    case: str,
    base: str,
    changes: dict[str, str | None],
    expected: str,
) -> None:
    """import-urdf -o exits 2 with one line naming the first foreign file; the folder keeps
    every file, byte for byte, and nothing is left beside it."""
    out = tmp_path / "out"
    _prepare(urdf, out, base, changes)
    before = snapshot(out)
    capsys.readouterr()
    assert _import(urdf, out) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), lines
    assert expected in lines[0] and "choose another" in lines[0]
    assert snapshot(out) == before
    assert [p.name for p in tmp_path.iterdir()] == ["out"]


@pytest.mark.parametrize(("case", "base", "changes"), REPLACEABLE, ids=[c[0] for c in REPLACEABLE])
def test_an_empty_folder_or_an_earlier_import_is_replaced(
    urdf: Path, tmp_path: Path, case: str, base: str, changes: dict[str, str | None]
) -> None:
    """After the import the folder holds exactly what its marker lists."""
    out = tmp_path / "out"
    _prepare(urdf, out, base, changes)
    assert _import(urdf, out) == 0
    marker = json.loads((out / MARKER).read_text())
    assert marker["format"] == "modrobot-import" and marker["version"] == 1
    files = sorted(p.relative_to(out).as_posix() for p in out.rglob("*") if p.is_file())
    assert files == sorted([*marker["files"], MARKER])
    assert {"import.json", "odd.yaml"} <= set(marker["files"])
    assert [p.name for p in tmp_path.iterdir()] == ["out"]


def _dead_pid() -> int:
    proc = subprocess.Popen(["true"])
    proc.wait()
    return proc.pid


# (case, leftover name, content: "empty", "writing" = killed while it was written,
#  "import" = a complete import, "foreign" = an import plus a user's file; "gone"/"kept")
LEFTOVERS: list[tuple[str, str, str, str]] = [
    ("killed right after mkdtemp", ".out.tmp-{dead}-abcd1234", "empty", "gone"),
    ("killed while writing", ".out.tmp-{dead}-abcd1234", "writing", "gone"),
    ("killed between the renames", ".out.old-{dead}-abcd1234", "import", "gone"),
    ("a dead import's folder with a user file", ".out.tmp-{dead}-abcd1234", "foreign", "kept"),
    ("a temporary folder without a pid", ".out.tmp-abcd1234", "writing", "kept"),
]


@pytest.mark.parametrize(
    ("case", "pattern", "content", "expected"), LEFTOVERS, ids=[c[0] for c in LEFTOVERS]
)
def test_the_next_import_cleans_leftovers_of_an_interrupted_one(
    urdf: Path, tmp_path: Path, case: str, pattern: str, content: str, expected: str
) -> None:
    """Temporary folders are named with the pid (.NAME.tmp-PID-*); a dead import's are
    removed by the next import, anything else is left alone."""
    out = tmp_path / "out"
    left = tmp_path / pattern.format(dead=_dead_pid())
    if content in ("empty", "writing"):
        left.mkdir()
        if content == "writing":
            (left / MARKER).write_text(
                '{"format": "modrobot-import", "version": 1, "files": null}\n'
            )
            (left / "modules").mkdir()
            (left / "modules" / "part.stl").write_text("s")
    else:
        assert _import(urdf, left) == 0
        if content == "foreign":
            (left / "mine.txt").write_text("not modrobot's")
    assert _import(urdf, out) == 0
    assert left.exists() == (expected == "kept")
    assert {p.name for p in tmp_path.iterdir()} - {"out", left.name} == set()


def test_an_import_leaves_no_temporary_folder_without_a_pid(
    urdf: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """While an import writes, its temporary folder is .NAME.tmp-PID-* (so that a killed
    import's can be recognized as such)."""
    import importlib
    import os

    module = importlib.import_module("modrobot.importers.urdf.importer")

    seen: list[str] = []
    real = module._write

    def spy(*args: object, **kwargs: object) -> object:
        seen.extend(p.name for p in tmp_path.iterdir())
        return real(*args, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(module, "_write", spy)
    assert _import(urdf, tmp_path / "out") == 0
    assert any(name.startswith(f".out.tmp-{os.getpid()}-") for name in seen), seen
