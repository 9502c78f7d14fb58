"""Write a file atomically: a temporary file in the same folder, then ``os.replace``.

Readers see the old file or the new one, never half of one; a failed write
leaves the old file as it was. Every package writes its outputs through here
(DFA pictures and files, demonstrations, MDPs, checkpoints, plots, results).

A write killed outright (``kill -9``, a power cut) cannot remove its temporary
file, ``.NAME.XXXXXXXX.tmp``; the next write of the same target does
(:func:`remove_stale_temporaries`). A write holds a lock on its temporary while
it writes, so one that is still running is told from a dead one and kept.
"""

from __future__ import annotations

import os
import re
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import BinaryIO

try:
    import fcntl
except ImportError:  # no advisory locks (Windows): stale temporaries are then left alone
    fcntl = None  # type: ignore[assignment]


@contextmanager
def atomic_writer(path: str | os.PathLike[str]) -> Iterator[BinaryIO]:
    """A binary file handle whose contents replace ``path`` when the block ends without error.

    Missing parent folders are created; the new file gets the usual permissions
    (the old file's, or 0666 less the umask), not ``mkstemp``'s 0600. The temporaries
    that killed writes of ``path`` left are removed first (:func:`remove_stale_temporaries`),
    and this write's own is locked until it is moved into place.

    Example:
        >>> import tempfile, pathlib
        >>> target = pathlib.Path(tempfile.mkdtemp()) / "out.bin"
        >>> with atomic_writer(target) as handle:
        ...     _ = handle.write(b"data")
        >>> target.read_bytes()
        b'data'
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    remove_stale_temporaries(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        if fcntl is not None:  # in use: not stale for another write of the same target
            fcntl.flock(fd, fcntl.LOCK_EX)
        with os.fdopen(fd, "wb") as handle:
            yield handle
            handle.flush()
            os.fsync(handle.fileno())
        os.chmod(tmp, _mode_for(path))
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def remove_stale_temporaries(path: str | os.PathLike[str]) -> list[Path]:
    """Deletes the temporary files that killed writes of ``path`` left behind.

    Only names :func:`atomic_writer` makes for this target (``.NAME.`` + the 8
    characters of :func:`tempfile.mkstemp` + ``.tmp``) are considered, and only those
    no process holds locked (a write locks its temporary while it writes; a killed
    one's lock is gone with it): the user's files, other targets' temporaries and
    writes in progress are left alone. A write that has created its temporary but
    not yet locked it (microseconds) could lose it to a concurrent write of the same
    target; it then fails loudly in ``os.replace``, never writes a wrong file.
    Without ``fcntl`` nothing is removed.

    Returns:
        The files removed.
    """
    path = Path(path)
    pattern = re.compile(re.escape(f".{path.name}.") + r"[a-z0-9_]{8}\.tmp")
    removed: list[Path] = []
    if fcntl is None:  # a live write cannot be told from a dead one
        return removed
    try:
        candidates = [p for p in path.parent.iterdir() if pattern.fullmatch(p.name)]
    except FileNotFoundError:  # the folder does not exist yet
        return removed
    for candidate in candidates:
        try:
            with open(candidate, "rb") as handle:
                fcntl.flock(handle.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
                candidate.unlink()
        except (BlockingIOError, FileNotFoundError, IsADirectoryError, PermissionError):
            continue  # being written, already gone, or not a file this process may touch
        removed.append(candidate)
    return removed


def write_atomic(path: str | os.PathLike[str], data: bytes | str) -> Path:
    """Write bytes, or text as UTF-8, to ``path`` atomically (see :func:`atomic_writer`).

    Returns:
        The path written.
    """
    with atomic_writer(path) as handle:
        handle.write(data.encode("utf-8") if isinstance(data, str) else data)
    return Path(path)


def _mode_for(path: Path) -> int:
    """The existing file's permissions, or 0666 less the process umask for a new file."""
    try:
        return path.stat().st_mode & 0o777
    except FileNotFoundError:
        umask = os.umask(0)
        os.umask(umask)
        return 0o666 & ~umask
