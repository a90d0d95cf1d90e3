"""Checkpoints: atomic, versioned, checked against the run they continue."""

from __future__ import annotations

import io
import pickle
import platform
import warnings
from pathlib import Path
from typing import Any

from ..._files import read_bounded, write_atomic
from ..._version import __version__
from ...errors import InputFileError, LearningError
from .train_config import RESUMABLE_CHANGES, saved_settings

__all__ = [
    "FORMAT",
    "RESUMABLE_CHANGES",
    "check_state",
    "load_checkpoint",
    "save_checkpoint",
]

MAX_CHECKPOINT_BYTES = 256 * 10**6
"""Largest checkpoint read [bytes]."""

FORMAT = 1
"""Version of the checkpoint layout."""


def versions() -> dict[str, str]:
    """Versions of the software a checkpoint was made with."""
    import mujoco
    import numpy
    import torch

    return {
        "modrobot": __version__,
        "torch": str(torch.__version__),
        "numpy": numpy.__version__,
        "mujoco": mujoco.__version__,
        "python": platform.python_version(),
    }


def save_checkpoint(path: Path, state: dict[str, Any]) -> None:
    """Write ``state`` (plain data and tensors only) to ``path`` atomically."""
    import torch

    payload = {"format": FORMAT, "versions": versions(), **state}
    buf = io.BytesIO()
    torch.save(payload, buf)
    write_atomic(Path(path), buf.getvalue())


def load_checkpoint(
    path: Path,
    *,
    expect_fingerprint: str | tuple[str, ...] | None = None,
    expect_config: dict[str, Any] | None = None,
    arrays: bool = False,
) -> dict[str, Any]:
    """Read a checkpoint (safely: tensors and plain data only) and check it fits.

    ``arrays``: its tensors as NumPy arrays, read without torch
    (:func:`~modrobot.learning.mlsh.ptfile.read_arrays`; for evaluation, not to resume).

    Raises:
        LearningError: Missing, corrupt, not a modrobot checkpoint, of another format, made
            on another task set, or with other settings than ``expect_config`` (besides
            :data:`RESUMABLE_CHANGES`).
    """
    path = Path(path)
    if not path.is_file():
        raise LearningError(f"{path}: no checkpoint there (train first, or check the path)")
    try:
        data = read_bounded(path, MAX_CHECKPOINT_BYTES, "checkpoint")
    except InputFileError as e:
        raise LearningError(f"{path}: {e.problem}") from None
    try:
        if arrays:
            from .ptfile import read_arrays

            state = read_arrays(data)
        else:
            import zipfile

            import torch

            from .ptfile import check_archive

            with zipfile.ZipFile(io.BytesIO(data)) as archive:  # torch would inflate a bomb
                check_archive(archive, len(data))
            with warnings.catch_warnings():  # torch warns about foreign pickle protocols
                warnings.simplefilter("ignore")
                state = torch.load(io.BytesIO(data), map_location="cpu", weights_only=True)
    except pickle.UnpicklingError:  # objects other than tensors and plain data: not loaded
        raise LearningError(
            f"{path}: corrupt or not a modrobot checkpoint (not torch's format, or it holds "
            "Python objects other than tensors and plain data; not loaded)"
        ) from None
    except Exception:  # corrupt zip, truncated file, text
        raise LearningError(
            f"{path}: corrupt or not a modrobot checkpoint (truncated, damaged or another "
            "kind of file)"
        ) from None
    if not isinstance(state, dict) or "format" not in state or "policy" not in state:
        raise LearningError(f"{path}: corrupt or not a modrobot checkpoint (no modrobot state)")
    if state["format"] != FORMAT:
        raise LearningError(
            f"{path}: checkpoint format {state['format']}, this modrobot reads format {FORMAT}"
        )
    check_state(path, state, expect_fingerprint=expect_fingerprint, expect_config=expect_config)
    return dict(state)


def check_state(
    path: Path,
    state: dict[str, Any],
    *,
    expect_fingerprint: str | tuple[str, ...] | None = None,
    expect_config: dict[str, Any] | None = None,
) -> None:
    """Check that a loaded checkpoint fits the task set and settings a run continues with.

    Raises:
        LearningError: Made on another task set, or with other settings than
            ``expect_config`` (besides :data:`RESUMABLE_CHANGES`).
    """
    if expect_fingerprint is not None:
        accepted = (
            (expect_fingerprint,) if isinstance(expect_fingerprint, str) else expect_fingerprint
        )
        if state.get("fingerprint") not in accepted:
            raise LearningError(
                f"{path}: made on another task set (hash {state.get('fingerprint')}, now "
                f"{accepted[0]}); resume with the same tasks, perturbations and env settings"
            )
    if expect_config is not None:
        saved = saved_settings(state.get("config", {}))  # older runs: as they ran
        changed = sorted(
            k
            for k in set(saved) | set(expect_config)
            if k not in RESUMABLE_CHANGES and saved.get(k) != expect_config.get(k)
        )
        if changed:
            detail = ", ".join(
                f"{k}: {saved.get(k)!r} -> {expect_config.get(k)!r}" for k in changed[:4]
            )
            raise LearningError(f"{path}: settings differ from the checkpoint's ({detail})")
