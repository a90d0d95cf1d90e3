"""Safe file I/O: atomic writes that follow the umask, and reads that never exceed a limit.

A file modrobot writes is either the old one or the complete new one; a file it reads is
read at most ``limit + 1`` bytes, whatever ``stat`` says (devices, pipes and ``/proc`` files
report a size of 0).
"""

from __future__ import annotations

import errno
import fcntl
import os
import re
import secrets
import select
import shutil
import stat
import tempfile
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager, suppress
from dataclasses import dataclass
from pathlib import Path

from .errors import FileProblemError, FileTooLargeError, InputFileError

__all__ = [
    "FileTooLargeError",
    "InputFileError",
    "Leftover",
    "file_mode",
    "folder_lock",
    "folder_mode",
    "leftover_targets",
    "leftovers",
    "read_bounded",
    "remove_folder",
    "replace_folder",
    "temp_folder",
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
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except (FileExistsError, NotADirectoryError):  # a file where a folder should be
        blocked = next(
            (p for p in (path.parent, *path.parent.parents) if p.exists() and not p.is_dir()),
            path.parent,
        )
        raise FileProblemError(str(path), f"cannot write: {blocked} is not a folder") from None
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data.encode("utf-8") if isinstance(data, str) else data)
        os.chmod(tmp, file_mode())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


PIPE_WAIT = 10.0
"""Seconds a named pipe given as input may stay without a writer [s]."""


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
    try:
        # O_NONBLOCK: a named pipe opens at once, without waiting for a writer; then a
        # writer has PIPE_WAIT seconds to come (a pipe nothing writes to would otherwise
        # block for ever)
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)
        with os.fdopen(fd, "rb") as f:
            if stat.S_ISFIFO(os.fstat(fd).st_mode):
                poller = select.poll()
                poller.register(fd, select.POLLIN)
                if not poller.poll(PIPE_WAIT * 1000):
                    raise InputFileError(
                        str(path), f"a named pipe that nothing wrote to within {PIPE_WAIT:g} s"
                    )
            os.set_blocking(fd, True)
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


# ----------------------------------------------------------------- replacing folders
# A folder NAME is replaced through two hidden siblings whose names carry the pid of the
# process that made them: ``.NAME.tmp-PID-XXXX`` (the new content, being written) and
# ``.NAME.old-PID-XXXX`` (the previous content, between the two renames and while it is
# removed). A process killed on the way leaves one of them; its owner is known to be dead
# when ``os.kill(PID, 0)`` fails, and the next writer of NAME recovers it (see
# modrobot.assembly.outputs.build). Writers of NAME take an flock on ``.NAME.lock`` first.

_LEFTOVER = re.compile(r"\.(?P<name>.+)\.(?P<kind>tmp|old)-(?P<pid>[0-9]+)-(?P<tag>[a-z0-9_]+)")
_in_progress: set[str] = set()
"""Hidden siblings this process is writing or removing now (so that its own are never
taken for a dead process's leftovers when the pid of a dead process is reused)."""
_held = threading.local()


@dataclass(frozen=True)
class Leftover:
    """A hidden sibling of a folder left by an interrupted replacement.

    Attributes:
        path: The hidden folder.
        kind: ``"tmp"`` (new content being written) or ``"old"`` (the previous content).
        pid: The process that made it.
    """

    path: Path
    kind: str
    pid: int

    def owner_alive(self) -> bool:
        """Whether the process that made it may still be running (``os.kill(pid, 0)``)."""
        if self.pid <= 0:
            return True
        if self.pid == os.getpid():
            return str(self.path.absolute()) in _in_progress
        try:
            os.kill(self.pid, 0)
        except ProcessLookupError:
            return False
        except PermissionError:  # another user's live process
            return True
        return True


def leftovers(target: Path) -> list[Leftover]:
    """The hidden siblings of ``target`` named as :func:`replace_folder` names them: the
    ``old`` ones first, newest first, then the ``tmp`` ones."""
    target = Path(target).absolute()
    found = []
    try:
        names = [p.name for p in target.parent.iterdir()]
    except OSError:
        return []
    for name in names:
        m = _LEFTOVER.fullmatch(name)
        if m and m["name"] == target.name:
            path = target.parent / name
            found.append(Leftover(path, m["kind"], int(m["pid"])))

    def order(left: Leftover) -> tuple[int, float]:
        try:
            age = -left.path.lstat().st_ctime
        except OSError:
            age = 0.0
        return (0 if left.kind == "old" else 1, age)

    return sorted(found, key=order)


def leftover_targets(parent: Path) -> list[Path]:
    """Every folder of ``parent`` (existing or not) that has leftovers beside it."""
    try:
        names = [p.name for p in Path(parent).iterdir()]
    except OSError:
        return []
    found = {m["name"] for m in map(_LEFTOVER.fullmatch, names) if m}
    return [Path(parent) / name for name in sorted(found)]


@contextmanager
def folder_lock(target: Path) -> Iterator[None]:
    """Hold an exclusive ``flock`` on ``.NAME.lock`` beside ``target`` (reentrant in a
    thread; other threads and processes wait). The lock file is removed on release; a
    waiter that locked a removed file tries again, so at most one holds the lock.

    The lock file is opened without following links: a symbolic link, or a file that is
    not empty and does not hold :data:`LOCK_TEXT`, is refused (``OSError``) and left; only
    a lock file modrobot wrote (this process, or one holding :data:`LOCK_TEXT`) is removed.
    """
    target = Path(target).absolute()
    path = target.with_name(f".{target.name}.lock")
    key = str(path)
    held: set[str] = _held.__dict__.setdefault("paths", set())
    if key in held:
        yield
        return
    while True:
        fd, created = _open_lock(path)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX)
            mine = os.fstat(fd)
            try:
                now = path.lstat()
            except FileNotFoundError:
                now = None
        except BaseException:
            os.close(fd)
            raise
        if now is not None and (now.st_dev, now.st_ino) == (mine.st_dev, mine.st_ino):
            break
        os.close(fd)  # the holder before us removed it: lock the new one
    held.add(key)
    try:
        yield
    finally:
        held.discard(key)
        ours = created or _lock_files.get(key) == (mine.st_dev, mine.st_ino)
        if ours or _is_signed(fd):  # a lock file of a modrobot process (maybe killed)
            with suppress(OSError):
                path.unlink()  # while still locked: see the inode check above
        _lock_files.pop(key, None)
        os.close(fd)


LOCK_TEXT = b"modrobot folder lock\n"
"""What a lock file modrobot creates holds: it tells one left by a killed modrobot process
(removed by the next holder) from anyone else's (left alone)."""


def _is_signed(fd: int) -> bool:
    try:
        return os.pread(fd, len(LOCK_TEXT) + 1, 0) == LOCK_TEXT
    except OSError:
        return False


_lock_files: dict[str, tuple[int, int]] = {}
"""Lock files a modrobot process created and not yet removed (path -> device, inode): a
waiter that locks one of them may remove it, a lock file of anyone else is left."""


def _open_lock(path: Path) -> tuple[int, bool]:
    """Open (creating it when missing) the lock file ``path``, never through a symbolic
    link; returns the descriptor and whether this call created the file.

    Raises:
        OSError: ``path`` is a symbolic link, or not a regular file that is empty or
            holds :data:`LOCK_TEXT` (it is not a lock file modrobot wrote: left alone).
    """
    flags = os.O_RDWR | os.O_CLOEXEC | os.O_NOFOLLOW
    while True:
        try:
            fd = os.open(path, flags | os.O_CREAT | os.O_EXCL, 0o666)
        except FileExistsError:
            pass
        else:
            st = os.fstat(fd)
            _lock_files[str(path)] = (st.st_dev, st.st_ino)
            try:
                os.write(fd, LOCK_TEXT)
            except OSError:
                os.close(fd)
                path.unlink(missing_ok=True)
                raise
            return fd, True
        try:
            fd = os.open(path, flags | os.O_NONBLOCK)
            break
        except FileNotFoundError:
            continue  # removed by its holder meanwhile: create it
        except OSError as e:
            if path.is_symlink():
                raise OSError(e.errno, f"the lock file {path} is a symbolic link") from None
            raise
    st = os.fstat(fd)
    if not stat.S_ISREG(st.st_mode) or not (st.st_size == 0 or _is_signed(fd)):
        os.close(fd)
        raise OSError(errno.EEXIST, f"{path} is not a lock file of modrobot")
    return fd, False


def temp_folder(target: Path) -> Path:
    """A new empty hidden sibling ``.NAME.tmp-PID-XXXX`` of ``target``, to be filled and
    handed to :func:`replace_folder`."""
    target = Path(target).absolute()
    tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}.tmp-{os.getpid()}-", dir=target.parent))
    _in_progress.add(str(tmp))
    return tmp


def remove_folder(folder: Path, last: str | None = None) -> None:
    """Remove ``folder`` and everything in it; the file ``last`` (a marker naming what the
    folder holds) goes last, so an interrupted removal leaves a folder still marked."""
    folder = Path(folder)
    for entry in os.scandir(folder):
        if entry.name == last:
            continue
        if entry.is_dir(follow_symlinks=False):
            shutil.rmtree(entry.path)
        else:
            Path(entry.path).unlink()
    if last is not None:
        (folder / last).unlink(missing_ok=True)
    folder.rmdir()


class FolderChangedError(Exception):
    """The folder to replace changed after it was checked (see :func:`replace_folder`)."""


def replace_folder(
    new: Path,
    target: Path,
    *,
    last: str | None = None,
    check: Callable[[Path], str | None] | None = None,
) -> None:
    """Put folder ``new`` at ``target``; an existing ``target`` is removed only once
    ``new`` is in place (on failure, the old folder is put back).

    ``check`` is asked again about the old folder once it is set aside (the folder may have
    changed since it was first checked): a reason puts it back, and
    :class:`FolderChangedError` is raised with the reason.

    The swap holds :func:`folder_lock` of ``target``: concurrent replacements of one folder
    follow each other, and each succeeds. The old folder is first renamed to
    ``.NAME.old-PID-XXXX``, then removed (``last``: see :func:`remove_folder`).
    """
    new, target = Path(new).absolute(), Path(target).absolute()
    with folder_lock(target):
        old = None
        if target.exists() or target.is_symlink():
            old = target.with_name(f".{target.name}.old-{os.getpid()}-{secrets.token_hex(4)}")
            _in_progress.add(str(old))
            os.replace(target, old)
            why = check(old) if check is not None and old.is_dir() else None
            if why is not None:
                os.replace(old, target)
                _in_progress.discard(str(old))
                raise FolderChangedError(why)
        try:
            os.replace(new, target)
        except OSError:
            if old is not None:
                os.replace(old, target)
                _in_progress.discard(str(old))
            raise
        _in_progress.discard(str(new))
        if old is not None:
            try:
                if old.is_dir() and not old.is_symlink():
                    remove_folder(old, last)
                else:
                    old.unlink()
            except OSError:
                pass  # left for the next writer (a leftover of this live process)
            finally:
                _in_progress.discard(str(old))
