"""The C functions the whole-episode kernels call: MuJoCo's step and LAPACK's inverse.

:mod:`~modrobot.learning.rollout._episode_kernel` runs a rollout's control periods in
one compiled call (no Python between them, the GIL released). Its physics is MuJoCo's
own C library, the one the ``mujoco`` package loaded (``mj_setState``, ``mj_step``, of
``mujoco.batch``'s position and velocity stages ``mj_kinematics``, ``mj_comPos`` and
``mj_comVel``, whose fields the observation reads, and ``mj_getState``: the batch's
numbers), and the inverse of the damped
Gram matrix is LAPACK's ``dgesv`` from the library NumPy links (what ``np.linalg.inv``
calls, with its layout). The kernels take the functions' addresses as integers (numba
then caches them like any other kernel: no address is compiled in).

:func:`functions` finds them once per process, or returns ``None`` where they cannot be
found (another MuJoCo or NumPy build, another platform): the rollouts then step as
before. :func:`inverse_matches` checks the LAPACK found against ``np.linalg.inv`` to the
bit before any rollout relies on it.
"""

from __future__ import annotations

import ctypes
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

MUJOCO_NAMES = ("mj_setState", "mj_getState", "mj_step", "mj_kinematics", "mj_comPos", "mj_comVel")
"""MuJoCo's functions, in the order of :attr:`Functions.addresses`."""

_LAPACK = (("scipy_dgesv_64_", np.int64), ("dgesv_64_", np.int64))
"""Candidate ``dgesv`` symbols of NumPy's LAPACK, with 64-bit integers (ILP64, as NumPy's
wheels build it; a plain ``dgesv_`` may take either width, so it is not used)."""


@dataclass(frozen=True)
class Functions:
    """Addresses of the C functions (:data:`MUJOCO_NAMES`, then ``dgesv``) and the
    integer type of LAPACK's arguments."""

    addresses: np.ndarray
    lapack_int: type


_FOUND: list[Functions | None] = []


def _address(lib: ctypes.CDLL, name: str) -> int | None:
    try:
        return ctypes.cast(getattr(lib, name), ctypes.c_void_p).value
    except AttributeError:
        return None


def _mujoco_library() -> ctypes.CDLL | None:
    """MuJoCo's shared library as the ``mujoco`` package ships it (already loaded by its
    bindings: opening it again returns the same library)."""
    path = Path(mujoco.__file__).parent / f"libmujoco.so.{mujoco.__version__}"
    if not path.is_file():
        return None
    try:
        return ctypes.CDLL(str(path))
    except OSError:
        return None


def _numpy_lapack() -> tuple[int, type] | None:
    """``dgesv`` of the LAPACK NumPy's wheel bundles (``numpy.libs``), with its integer
    type."""
    folder = Path(np.__file__).parent.parent / "numpy.libs"
    for path in sorted(folder.glob("lib*openblas*.so*")):
        try:
            lib = ctypes.CDLL(str(path))
        except OSError:
            continue
        for name, itype in _LAPACK:
            address = _address(lib, name)
            if address:
                return address, itype
    return None


def functions() -> Functions | None:
    """The C functions, or ``None`` where one cannot be found or LAPACK's inverse is not
    NumPy's to the bit (:func:`inverse_matches`); found once per process."""
    if not _FOUND:
        found: Functions | None = None
        lib = _mujoco_library()
        lapack = _numpy_lapack()
        if lib is not None and lapack is not None:
            addresses = [_address(lib, name) for name in MUJOCO_NAMES]
            if all(addresses):
                found = Functions(np.array([*addresses, lapack[0]], dtype=np.uint64), lapack[1])
                if not inverse_matches(found):
                    found = None
        _FOUND.append(found)
    return _FOUND[0]


def inverse_matches(found: Functions) -> bool:
    """Whether the kernels' inverse (``dgesv`` found, :func:`~._episode_kernel.inverse3`)
    gives ``np.linalg.inv``'s numbers to the bit on damped Gram matrices of random
    Jacobian columns."""
    from ._episode_kernel import inverse3

    rng = np.random.default_rng(0)
    columns = rng.normal(size=(256, 3, 4)) * 10.0 ** rng.uniform(-3, 0, (256, 1, 1))
    columns[::4, 2] = 0.0  # planar
    gram = columns @ columns.transpose(0, 2, 1) + np.eye(3) * 1e-4
    got = np.empty_like(gram)
    work: tuple[np.ndarray, ...] = (np.empty(9), np.empty(9), np.empty(3, found.lapack_int))
    sizes: np.ndarray = np.zeros(5, dtype=found.lapack_int)  # n, nrhs, lda, ldb, info
    for i in range(len(gram)):
        if inverse3(found.addresses[-1], gram[i], got[i], work[0], work[1], work[2], sizes):
            return False
    return bool(np.array_equal(got, np.linalg.inv(gram)))
