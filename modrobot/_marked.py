"""Folders modrobot writes as a whole (builds, imports), marked with the files they hold.

A marked folder holds a marker file (``.modrobot-build.json``, ``.modrobot-import.json``)
with the format, the version and the list of files written, and is replaced only when it
holds nothing the marker does not list: anything else may be a user's. A new folder is
written in a temporary sibling ``.NAME.tmp-PID-*`` whose marker is its first file (written
in one go); leftovers of a dead writer (``.NAME.tmp-*``, ``.NAME.old-*``) are removed, or
put back in place when ``NAME`` is missing, by the next writer (see :mod:`._files`).
"""

from __future__ import annotations

import json
import os
import shutil
from collections.abc import Callable, Iterator
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass
from fnmatch import fnmatchcase
from pathlib import Path

from ._files import (
    FolderChangedError,
    Leftover,
    folder_lock,
    folder_mode,
    leftover_targets,
    leftovers,
    read_bounded,
    remove_folder,
    replace_folder,
    temp_folder,
    write_atomic,
)
from .errors import InputFileError

MAX_MARKER_BYTES = 10**6
"""Largest marker file read [bytes]."""

Legacy = Callable[[Path, list[str], list[str]], "str | None"]
"""Why an unmarked folder (its regular files and folders) is not one of this kind written
before the marker existed, or ``None`` when it is one."""


def tree(folder: Path) -> tuple[list[str], list[str], list[str]]:
    """Regular files, folders and other entries (links, pipes, ...) below ``folder``, as
    relative POSIX paths; links are not followed."""
    files: list[str] = []
    folders: list[str] = []
    odd: list[str] = []
    for root, dirs, names in os.walk(folder):
        here = Path(root)
        for name in list(dirs):
            rel = (here / name).relative_to(folder).as_posix()
            if (here / name).is_symlink():
                odd.append(rel)
                dirs.remove(name)
            else:
                folders.append(rel)
        for name in names:
            rel = (here / name).relative_to(folder).as_posix()
            is_file = (here / name).is_file() and not (here / name).is_symlink()
            (files if is_file else odd).append(rel)
    return sorted(files), sorted(folders), sorted(odd)


@dataclass(frozen=True)
class FolderKind:
    """A kind of folder modrobot writes as a whole.

    Attributes:
        marker: Name of the marker file.
        format: The marker's ``format``.
        what: The kind in messages ("build", "import").
        legacy: Recognizes folders of this kind written before the marker (``None``: none
            are replaced without a marker).
        version: The marker's ``version``.
        writes: Patterns (:func:`fnmatch.fnmatchcase`, on relative POSIX paths) of the
            files a writer of this kind writes: an interrupted writer's temporary folder
            whose marker says it is being written is removed only when it holds nothing
            else (empty: only when it holds the marker alone).
    """

    marker: str
    format: str
    what: str
    legacy: Legacy | None = None
    version: int = 1
    writes: tuple[str, ...] = ()

    # ------------------------------------------------------------------ the marker
    def text(self, files: list[str] | None) -> str:
        """The marker listing ``files`` (``None``: a folder being written, list to come)."""
        listed = None if files is None else sorted(files)
        data = {"format": self.format, "version": self.version, "files": listed}
        return json.dumps(data, indent=2) + "\n"

    def mark(self, folder: Path, files: list[str]) -> None:
        """Write the marker of ``folder`` listing ``files`` (atomically)."""
        write_atomic(Path(folder) / self.marker, self.text(files))

    def listed(self, folder: Path) -> set[str] | None:
        """The files the marker of ``folder`` lists (``None``: still being written).

        Raises:
            ValueError: Saying why it is not a marker of this kind.
        """
        try:
            data = json.loads(read_bounded(folder / self.marker, MAX_MARKER_BYTES, "marker"))
        except (UnicodeDecodeError, json.JSONDecodeError):
            raise ValueError("it does not parse as JSON") from None
        except InputFileError as e:
            raise ValueError(e.problem) from None
        if not isinstance(data, dict) or data.get("format") != self.format:
            raise ValueError(f"its format is not {self.format!r}")
        if data.get("version") != self.version:
            raise ValueError(f"version {data.get('version')!r}, this modrobot reads {self.version}")
        files = data.get("files")
        if files is None and "files" in data:
            return None
        if not isinstance(files, list) or not all(isinstance(f, str) for f in files):
            raise ValueError("'files' is not a list of file names")
        for f in files:
            parts = f.split("/")
            if f.startswith("/") or any(p in ("", ".", "..") for p in parts) or f == self.marker:
                raise ValueError(f"it lists {f!r}, which is not a file inside the folder")
        return set(files)

    # ------------------------------------------------------------------ replacing
    def why_not(self, folder: Path) -> str | None:
        """Why ``folder`` is not provably a folder of this kind, or ``None`` when it is one
        (or is empty): only such a folder may be replaced.

        It holds the marker and nothing but the files it lists (some may have been
        deleted), or (without a marker) what :attr:`legacy` accepts.
        """
        if folder.is_symlink():
            return "it is a symbolic link"
        if not folder.is_dir():
            return "it is not a folder"
        files, folders, odd = tree(folder)
        if odd:
            return f"it holds {odd[0]}, which is not a regular file"
        if not files and not folders:
            return None
        if self.marker in files:
            try:
                listed = self.listed(folder)
            except ValueError as e:
                return f"its {self.marker} is not a modrobot {self.what} marker ({e})"
            if listed is None:
                return f"its {self.marker} says it is still being written"
            unknown = [f for f in files if f != self.marker and f not in listed]
            if unknown:
                return f"it holds {unknown[0]}, which its {self.marker} does not list"
            parents = {p.as_posix() for f in listed for p in Path(f).parents} - {"."}
            extra = [d for d in folders if d not in parents]
            if extra:
                return f"it holds the folder {extra[0]}, which its {self.marker} does not list"
            return None
        if self.legacy is not None:
            return self.legacy(folder, files, folders)
        return f"it holds {files[0] if files else folders[0]}, which no {self.what} wrote " + (
            f"(and no {self.marker})"
        )

    @contextmanager
    def replacing(
        self, target: Path, error: Callable[[str], Exception], files: list[str] | None = None
    ) -> Iterator[Path]:
        """Write a new folder for ``target``: yields the temporary folder to fill, then
        puts it in place of ``target`` (see :func:`._files.replace_folder`).

        Holds :func:`._files.folder_lock` of ``target`` throughout; first recovers the
        leftovers of interrupted writers (:meth:`recover`) and refuses a ``target`` that is
        not empty and not of this kind. The marker is the temporary folder's first file:
        listing ``files`` when given (then the files written must be those), else marking
        the folder as being written, and listing what it holds once filled.

        Raises:
            Exception: ``error(message)``: ``target`` cannot be created or written, or
                is not empty and not of this kind (nothing is changed).
        """
        target = Path(target)
        what = self.what
        with ExitStack() as stack:
            try:
                target.absolute().parent.mkdir(parents=True, exist_ok=True)
                stack.enter_context(folder_lock(target))
                self.recover(target)
            except OSError as e:
                raise error(f"cannot create {what} folder {target}: {e.strerror or e}") from None
            if target.exists() or target.is_symlink():
                why = self.why_not(target)
                if why is not None:
                    raise error(
                        f"{target} is not empty and not a modrobot {what} folder: {why}; "
                        "choose another output folder (-o), or move those files away"
                    )
            try:
                tmp = temp_folder(target)
            except OSError as e:
                raise error(f"cannot create {what} folder {target}: {e.strerror or e}") from None
            try:
                unmarked = target.is_dir() and not (target / self.marker).is_file()
                if unmarked and any(target.iterdir()):  # one of before the marker: mark it
                    self.mark(target, tree(target)[0])
                # first, in one write: an interrupted writer leaves a marked (or empty) folder
                with (tmp / self.marker).open("x", encoding="utf-8") as f:
                    f.write(self.text(files))
                yield tmp
                if files is None:
                    self.mark(tmp, [f for f in tree(tmp)[0] if f != self.marker])
                for folder in [tmp, *(tmp / d for d in tree(tmp)[1])]:
                    os.chmod(folder, folder_mode())
                replace_folder(tmp, target, last=self.marker, check=self.why_not)
            except FolderChangedError as e:
                shutil.rmtree(tmp, ignore_errors=True)
                raise error(
                    f"{target} changed while the new {what} was written: {e}; left as it "
                    "is, nothing replaced"
                ) from None
            except OSError as e:
                shutil.rmtree(tmp, ignore_errors=True)
                raise error(f"cannot write {what} folder {target}: {e.strerror or e}") from None
            except BaseException:
                shutil.rmtree(tmp, ignore_errors=True)
                raise

    # ------------------------------------------------------------------ leftovers
    def recover(self, target: Path) -> tuple[list[Path], list[Path]]:
        """Clean up after interrupted writers of ``target``: a dead process's
        ``.NAME.old-*`` is put back in place when ``target`` is missing, other leftovers of
        dead processes are removed; a leftover whose owner may be alive, or that holds
        anything the writer did not write, is left alone. Call it holding
        :func:`._files.folder_lock` of ``target``.

        Returns:
            The folders restored (as ``target``) and the leftovers removed.
        """
        restored: list[Path] = []
        removed: list[Path] = []
        for left in leftovers(target):
            if left.owner_alive():
                continue
            if not self._being_written(left) and self.why_not(left.path) is not None:
                continue
            try:
                if left.kind == "old" and not (target.exists() or target.is_symlink()):
                    os.replace(left.path, target)
                    restored.append(left.path)
                else:
                    remove_folder(left.path, last=self.marker)
                    removed.append(left.path)
            except OSError:  # not ours to remove after all (permissions): left alone
                continue
        return restored, removed

    def recover_all(self, parent: Path) -> tuple[list[Path], list[Path]]:
        """:meth:`recover` for every folder of ``parent`` with leftovers beside it.

        Returns:
            The folders restored and the leftovers removed.
        """
        restored: list[Path] = []
        removed: list[Path] = []
        for target in leftover_targets(parent):
            with folder_lock(target):
                back, gone = self.recover(target)
            restored += [target] if back else []
            removed += gone
        return restored, removed

    def _being_written(self, left: Leftover) -> bool:
        """A new folder's temporary folder killed while it was written: its marker is
        empty (killed between creating and writing it) or says it is being written."""
        if left.kind != "tmp" or left.path.is_symlink():
            return False
        try:
            marker = left.path / self.marker
            if marker.is_symlink() or not marker.is_file():
                return False
            if marker.stat().st_size == 0:
                return [p.name for p in left.path.iterdir()] == [self.marker]
            if self.listed(left.path) is not None:
                return False
            files, _, odd = tree(left.path)
            # a forged "files": null must not delete anything modrobot does not write
            return not odd and all(
                f == self.marker or any(fnmatchcase(f, p) for p in self.writes) for f in files
            )
        except (OSError, ValueError):
            return False
