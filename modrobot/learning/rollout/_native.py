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

The updates' compiled parts (:mod:`~modrobot.learning.mlsh._part_kernel`) take their
matrix products from the same library's ``sgemm``: :func:`blas` finds it, and OpenBLAS's
thread count to set and restore around an update, and :func:`products_match` checks it
against ``np.matmul`` to the bit.
"""

from __future__ import annotations

import ctypes
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

MUJOCO_NAMES = ("mj_setState", "mj_getState", "mj_step", "mj_kinematics", "mj_comPos", "mj_comVel")
"""MuJoCo's functions, in the order of :attr:`Functions.addresses`."""

_LAPACK = (("scipy_dgesv_64_", np.int64), ("dgesv_64_", np.int64))
"""Candidate ``dgesv`` symbols of NumPy's LAPACK, with 64-bit integers (ILP64, as NumPy's
wheels build it; a plain ``dgesv_`` may take either width, so it is not used)."""
_SGEMM = ("scipy_sgemm_64_", "sgemm_64_")
"""Candidate ``sgemm`` symbols of NumPy's BLAS (64-bit integers, as :data:`_LAPACK`)."""
_THREADS = (
    ("scipy_openblas_get_num_threads64_", "scipy_openblas_set_num_threads64_"),
    ("openblas_get_num_threads64_", "openblas_set_num_threads64_"),
)
"""Candidate names of OpenBLAS's thread count getter and setter."""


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


def _numpy_openblas() -> list[ctypes.CDLL]:
    """The OpenBLAS libraries NumPy's wheel bundles (``numpy.libs``)."""
    folder = Path(np.__file__).parent.parent / "numpy.libs"
    libs = []
    for path in sorted(folder.glob("lib*openblas*.so*")):
        try:
            libs.append(ctypes.CDLL(str(path)))
        except OSError:
            continue
    return libs


def _numpy_lapack() -> tuple[int, type] | None:
    """``dgesv`` of the LAPACK NumPy's wheel bundles (``numpy.libs``), with its integer
    type."""
    for lib in _numpy_openblas():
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


@dataclass(frozen=True)
class Blas:
    """NumPy's ``sgemm`` (its address) and its library's thread count, to set and
    restore."""

    sgemm: int
    get_threads: Any
    set_threads: Any

    @contextmanager
    def one_thread(self) -> Iterator[None]:
        """OpenBLAS on one thread for the block (the process's count: NumPy's products
        on other threads meanwhile too), its count restored after."""
        before = self.get_threads()
        self.set_threads(1)
        try:
            yield
        finally:
            self.set_threads(before)


_BLAS: list[Blas | None] = []


def blas() -> Blas | None:
    """NumPy's OpenBLAS ``sgemm``, or ``None`` where it (or its thread count's functions)
    cannot be found, or where :func:`~modrobot.learning.mlsh._part_kernel.gemm` through
    it does not give ``np.matmul``'s numbers to the bit; found once per process."""
    if not _BLAS:
        found: Blas | None = None
        for lib in _numpy_openblas():
            address = next(filter(None, (_address(lib, name) for name in _SGEMM)), None)
            threads = next(
                (
                    (getattr(lib, get), getattr(lib, put))
                    for get, put in _THREADS
                    if hasattr(lib, get) and hasattr(lib, put)
                ),
                None,
            )
            if address and threads:
                get, put = threads
                get.restype, get.argtypes = ctypes.c_int, []
                put.restype, put.argtypes = None, [ctypes.c_int]
                found = Blas(address, get, put)
                break
        if found is not None and not products_match(found):
            found = None
        _BLAS.append(found)
    return _BLAS[0]


def products_match(found: Blas) -> bool:
    """Whether :func:`~modrobot.learning.mlsh._part_kernel.gemm` at ``found``'s
    ``sgemm`` gives ``np.matmul``'s products to the bit, for each pair of transposes and
    with offsets into its arrays (NumPy's ``matmul`` calls the same ``sgemm``)."""
    from ..mlsh._part_kernel import gemm, gemm_work

    rng = np.random.default_rng(0)
    a = rng.normal(size=(2, 37, 13)).astype(np.float32)
    b = rng.normal(size=(2, 13, 21)).astype(np.float32)
    work = gemm_work()
    for ta in (False, True):
        for tb in (False, True):
            left = np.ascontiguousarray(a[1].T) if ta else a[1]
            right = np.ascontiguousarray(b[1].T) if tb else b[1]
            flat_a = np.concatenate((a[0].reshape(-1), left.reshape(-1)))
            flat_b = np.concatenate((b[0].reshape(-1), right.reshape(-1)))
            out = np.full(7 + 37 * 21, np.nan, dtype=np.float32)
            gemm(
                np.uint64(found.sgemm), *work, ta, tb, 37, 21, 13, flat_a, a[0].size,
                left.shape[1], flat_b, b[0].size, right.shape[1], 0.0, out, 7,
            )  # fmt: skip
            if not np.array_equal(out[7:].reshape(37, 21), np.matmul(a[1], b[1])):
                return False
    return True
