"""Reading a checkpoint without torch: its tensors as NumPy arrays.

``torch.save`` writes a zip archive: ``<name>/data.pkl`` (a pickle of the state, each
tensor a call of ``torch._utils._rebuild_tensor_v2`` on a storage), and one file per
storage under ``<name>/data/``. :func:`read_arrays` unpickles the state with only the
globals a modrobot checkpoint holds (tensors and plain data, as ``torch.load(...,
weights_only=True)`` allows), each tensor rebuilt as a NumPy array of its dtype, shape
and strides. Anything else in the pickle is refused, unread.

``modrobot evaluate`` reads runs this way: loading torch costs it more than the
evaluation itself.
"""

from __future__ import annotations

import io
import pickle
import zipfile
from collections import OrderedDict
from typing import Any

import numpy as np

STORAGES = {
    "FloatStorage": np.float32,
    "DoubleStorage": np.float64,
    "HalfStorage": np.float16,
    "LongStorage": np.int64,
    "IntStorage": np.int32,
    "ShortStorage": np.int16,
    "CharStorage": np.int8,
    "ByteStorage": np.uint8,
    "BoolStorage": np.bool_,
}
"""torch's storage types and the NumPy dtypes of their elements."""


class _Storage:
    """A storage type named in the pickle (only its dtype is used)."""

    def __init__(self, dtype: Any) -> None:
        self.dtype = np.dtype(dtype)


def _rebuild_tensor_v2(
    storage: np.ndarray,
    offset: int,
    size: tuple[int, ...],
    stride: tuple[int, ...],
    requires_grad: bool = False,
    hooks: Any = None,
    metadata: Any = None,
) -> np.ndarray:
    """A tensor as an array: ``size`` elements of ``storage`` from ``offset``, ``stride``
    apart (in elements)."""
    del requires_grad, hooks, metadata
    item = storage.dtype.itemsize
    if not isinstance(offset, int) or offset < 0:
        raise pickle.UnpicklingError("a tensor starts outside its storage")
    if not size:
        if offset >= storage.size:
            raise pickle.UnpicklingError("a tensor reaches past its storage")
        return np.array(storage[offset])
    needed = offset + 1 + sum((n - 1) * s for n, s in zip(size, stride, strict=True) if n > 0)
    if any(n == 0 for n in size):
        return np.zeros(size, dtype=storage.dtype)
    if needed > storage.size or offset < 0 or min(stride) < 0:
        raise pickle.UnpicklingError("a tensor reaches past its storage")
    view = np.lib.stride_tricks.as_strided(
        storage[offset:], shape=size, strides=[s * item for s in stride]
    )
    return np.array(view)  # own, contiguous copy


class _Unpickler(pickle.Unpickler):
    """Only the globals of tensors and plain data; storages read from the archive."""

    def __init__(self, data: bytes, archive: zipfile.ZipFile, prefix: str) -> None:
        super().__init__(io.BytesIO(data))
        self.archive = archive
        self.prefix = prefix

    def find_class(self, module: str, name: str) -> Any:
        if module == "collections" and name == "OrderedDict":
            return OrderedDict
        if module == "torch._utils" and name == "_rebuild_tensor_v2":
            return _rebuild_tensor_v2
        if module == "torch" and name in STORAGES:
            return _Storage(STORAGES[name])
        raise pickle.UnpicklingError(f"{module}.{name}: not tensors or plain data; not loaded")

    def persistent_load(self, pid: Any) -> Any:
        if not (isinstance(pid, tuple) and len(pid) == 5 and pid[0] == "storage"):
            raise pickle.UnpicklingError("unknown persistent id")
        _, kind, key, _location, numel = pid
        if not isinstance(kind, _Storage):
            raise pickle.UnpicklingError("a storage of an unknown type")
        raw = self.archive.read(f"{self.prefix}data/{key}")
        if len(raw) < int(numel) * kind.dtype.itemsize:
            raise pickle.UnpicklingError("a storage shorter than its tensors")
        return np.frombuffer(raw, dtype=kind.dtype.newbyteorder("<"), count=int(numel))


def check_archive(archive: zipfile.ZipFile, size: int) -> str:
    """Check that ``archive`` (``size`` bytes) has the shape of ``torch.save``'s output,
    before anything in it is inflated or unpickled; returns the prefix of its entries.

    Raises:
        pickle.UnpicklingError: No single ``data.pkl``, or entries larger than the archive
            (``torch.save`` stores them uncompressed: a zip bomb).
    """
    names = [n for n in archive.namelist() if n.endswith("data.pkl")]
    if len(names) != 1:
        raise pickle.UnpicklingError("no single data.pkl in the archive")
    if sum(info.file_size for info in archive.infolist()) > size:
        raise pickle.UnpicklingError("entries larger than the archive: not torch's format")
    return names[0][: -len("data.pkl")]


def read_arrays(data: bytes) -> Any:
    """The state ``torch.save`` wrote into ``data``, tensors as NumPy arrays.

    Raises:
        pickle.UnpicklingError: The pickle holds more than tensors and plain data, or is
            damaged.
        zipfile.BadZipFile: Not a zip archive (torch's format).
    """
    with zipfile.ZipFile(io.BytesIO(data)) as archive:
        prefix = check_archive(archive, len(data))
        order = f"{prefix}byteorder"
        if order in archive.namelist() and archive.read(order).strip() != b"little":
            raise pickle.UnpicklingError("a big-endian checkpoint")
        return _Unpickler(archive.read(f"{prefix}data.pkl"), archive, prefix).load()
