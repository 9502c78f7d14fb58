"""Reading ``.npz`` files that may be damaged: every failure is one error naming the file.

``numpy.load`` lets a dozen exception types out of a truncated or bit-flipped
archive (``BadZipFile``, ``zlib.error``, ``EOFError``, ...) and trusts the shape
written in each array's header, so one flipped bit in it can ask for terabytes.
:func:`read_npz` checks each array's header against the bytes the archive holds
for it *before* reading, refuses arrays of Python objects (no pickle), reads to
the end of every member so that its CRC-32 is checked, and turns every failure
into the caller's error type, naming the file and the array.

Files are written with ``numpy.savez_compressed`` through
:func:`automata.atomic.atomic_writer` (``Demonstrations.save``, ``FiniteMDP.save``).
"""

from __future__ import annotations

import math
import os
import struct
import zipfile
import zlib
from collections.abc import Collection
from pathlib import Path
from typing import cast

import numpy as np

__all__ = ["read_npz"]

# what reading a damaged zip or .npy member raises (numpy, zipfile, zlib, struct)
_DAMAGED = (
    OSError,
    EOFError,
    ValueError,
    KeyError,
    NotImplementedError,
    RuntimeError,  # zipfile: "File ... is encrypted" (a flipped flag bit)
    struct.error,
    zlib.error,
    zipfile.BadZipFile,
    zipfile.LargeZipFile,
)
_HEADER_READERS = {
    (1, 0): np.lib.format.read_array_header_1_0,
    (2, 0): np.lib.format.read_array_header_2_0,
}


def read_npz(
    path: str | os.PathLike[str],
    error: type[Exception],
    *,
    what: str = "an .npz file",
    required: Collection[str],
    optional: Collection[str] = (),
) -> dict[str, np.ndarray]:
    """The arrays of an ``.npz`` file, each checked before it is read.

    Args:
        path: the file.
        error: the exception type raised for a file that is not a valid archive
            of these arrays (called with one message naming the file).
        what: what the file should be, for the message on a file that is not a
            zip archive at all (``"a demonstrations .npz file"``).
        required: names of arrays the file must hold.
        optional: names of arrays it may hold as well; any other name is refused.

    Returns:
        ``{name: array}`` for the required arrays and the optional ones present.

    Raises:
        FileNotFoundError: if there is no such file.
        error: a file that is not a zip archive, is truncated or damaged (a CRC
            mismatch, an array header that does not match its data), holds an
            array of Python objects, lacks a required array or holds an unknown one.
    """
    path = Path(path)
    try:
        archive = zipfile.ZipFile(path)
    except FileNotFoundError:
        raise
    except _DAMAGED as err:
        raise error(f"{path}: not {what} ({err})") from None
    known = set(required) | set(optional)
    arrays: dict[str, np.ndarray] = {}
    with archive:
        for info in archive.infolist():
            name = info.filename.removesuffix(".npy")
            if name not in known or name == info.filename:
                raise error(f"{path}: unexpected member {info.filename!r} in the archive")
            if name in arrays:
                raise error(f"{path}: array {name!r} appears twice in the archive")
            try:
                arrays[name] = _read_member(archive, info, path, name, error)
            except _DAMAGED as err:
                raise error(f"{path}: array {name!r} is damaged ({err})") from None
    missing = sorted(set(required) - set(arrays))
    if missing:
        raise error(f"{path}: missing arrays {missing}")
    return arrays


def _read_member(
    archive: zipfile.ZipFile,
    info: zipfile.ZipInfo,
    path: Path,
    name: str,
    error: type[Exception],
) -> np.ndarray:
    """One ``.npy`` member: its header checked against its size, then its data and CRC."""
    with archive.open(info) as handle:
        version = np.lib.format.read_magic(handle)
        if version not in _HEADER_READERS:
            raise error(f"{path}: array {name!r} has .npy format version {version}")
        shape, fortran, dtype = _HEADER_READERS[version](handle)
        if dtype.hasobject:
            raise error(f"{path}: array {name!r} holds Python objects (refused: no pickle)")
        nbytes = math.prod(shape) * dtype.itemsize
        held = info.file_size - handle.tell()
        if nbytes != held:
            raise error(
                f"{path}: array {name!r} declares shape {shape} of {dtype} ({nbytes} bytes), "
                f"but the archive holds {held} bytes for it"
            )
        buffer = bytearray(nbytes)
        got = cast(zipfile.ZipExtFile, handle).readinto(buffer) if nbytes else 0
        if got != nbytes or handle.read(1):  # reading to the end checks the CRC
            raise error(f"{path}: array {name!r} holds {got} of its {nbytes} bytes")
    array = np.frombuffer(buffer, dtype=dtype)
    return array.reshape(shape, order="F" if fortran else "C")
