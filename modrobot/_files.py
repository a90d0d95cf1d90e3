"""Safe file I/O: atomic writes that follow the umask, and reads that never exceed a limit.

A file modrobot writes is either the old one or the complete new one; a file it reads is
read at most ``limit + 1`` bytes, whatever ``stat`` says (devices, pipes and ``/proc`` files
report a size of 0).
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from .errors import FileTooLargeError, InputFileError

__all__ = [
    "FileTooLargeError",
    "InputFileError",
    "file_mode",
    "folder_mode",
    "read_bounded",
    "replace_folder",
    "write_atomic",
]


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def file_mode() -> int:
    """Mode of a new regular file under the current umask (0644 under umask 022)."""
    return 0o666 & ~_umask()


def folder_mode() -> int:
    """Mode of a new folder under the current umask (0755 under umask 022)."""
    return 0o777 & ~_umask()


def write_atomic(path: Path, data: str | bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file in the same folder.

    The file gets the mode an ordinary ``open(path, "w")`` would give it (the umask's).
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data.encode("utf-8") if isinstance(data, str) else data)
        os.chmod(tmp, file_mode())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def read_bounded(path: str | Path, limit: int, what: str = "file") -> bytes:
    """The bytes of ``path``, reading at most ``limit + 1`` bytes.

    Args:
        path: The file.
        limit: Largest accepted size [bytes].
        what: What the file is, for the message ("spec", "HRDF file", ...).

    Raises:
        FileTooLargeError: The file holds more than ``limit`` bytes (or is an endless
            device or pipe).
        InputFileError: The file does not exist, is a folder, or cannot be read.
    """
    p = Path(path)
    try:
        with p.open("rb") as f:
            data = f.read(limit + 1)
    except FileNotFoundError:
        raise InputFileError(str(path), "no such file") from None
    except IsADirectoryError:
        raise InputFileError(str(path), f"is a folder, expected a {what}") from None
    except PermissionError:
        raise InputFileError(str(path), "permission denied") from None
    except OSError as e:
        raise InputFileError(str(path), f"cannot read: {e.strerror or e}") from None
    if len(data) > limit:
        raise FileTooLargeError(str(path), limit, what)
    return data


def replace_folder(new: Path, target: Path) -> None:
    """Put folder ``new`` at ``target``; an existing ``target`` is removed only once
    ``new`` is in place (on failure, the old folder is put back)."""
    import shutil

    if not target.exists():
        os.replace(new, target)
        return
    old = target.with_name(f".{target.name}.old-{os.getpid()}")
    if old.exists():
        shutil.rmtree(old)
    os.replace(target, old)
    try:
        os.replace(new, target)
    except OSError:
        os.replace(old, target)
        raise
    shutil.rmtree(old, ignore_errors=True)
