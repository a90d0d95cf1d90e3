"""Helpers of the folder-safety tests: apply a table's changes to a folder, and take a
byte-for-byte snapshot of it."""

from __future__ import annotations

from pathlib import Path


def apply_changes(folder: Path, changes: dict[str, str | None]) -> None:
    """Apply ``changes`` to ``folder``: None deletes the file, a name ending in "/" makes a
    folder, text writes a file (its parents made)."""
    for name, text in changes.items():
        path = folder / name
        if text is None:
            path.unlink()
        elif name.endswith("/"):
            path.mkdir()
        else:
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(text)


def snapshot(folder: Path) -> dict[str, bytes | None]:
    """Every path below ``folder`` with its bytes (None for a folder)."""
    return {
        str(p.relative_to(folder)): (p.read_bytes() if p.is_file() else None)
        for p in sorted(folder.rglob("*"))
    }
