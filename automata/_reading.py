"""Reading a user's input file without trusting what the path names.

A path given for a task or DFA file may name a FIFO (``open`` blocks until a
writer comes), a device (``/dev/zero`` never ends) or a directory; and a file
may be far larger than any automaton file. :func:`read_input_file` refuses all
of these with an error that names the file, before reading more than the limit.
"""

from __future__ import annotations

import os
import stat

from automata.errors import SpecError

__all__ = ["read_input_file"]


def read_input_file(
    path: str | os.PathLike[str],
    *,
    limit: int,
    what: str,
    error: type[SpecError] = SpecError,
) -> bytes:
    """The bytes of a regular file of at most ``limit`` bytes.

    Args:
        path: the file.
        limit: the most bytes accepted; one more is read to tell that it is too large.
        what: what the file is, for messages ("task file", "DFA file").
        error: the ``SpecError`` subclass to raise.

    Raises:
        SpecError: (``error``) the file cannot be opened or read, is not a regular file
            (FIFO, device, directory, socket), or is larger than ``limit`` bytes.
    """
    name = os.fspath(path)
    name = name.decode(errors="replace") if isinstance(name, bytes) else name
    try:
        info = os.stat(path)
        if not stat.S_ISREG(info.st_mode):
            raise error(
                f"not a regular file ({_kind(info.st_mode)}): a {what} must be a file", file=name
            )
        # O_NONBLOCK: a path swapped for a FIFO after the check still cannot block
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
        with os.fdopen(fd, "rb") as stream:
            if not stat.S_ISREG(os.fstat(stream.fileno()).st_mode):
                raise error(f"not a regular file: a {what} must be a file", file=name)
            data = stream.read(limit + 1)
    except OSError as err:
        raise error(f"cannot read the {what}: {err.strerror or err}", file=name) from None
    if len(data) > limit:
        raise error(f"the {what} is too large: more than {limit} bytes", file=name)
    return data


def _kind(mode: int) -> str:
    if stat.S_ISDIR(mode):
        return "a directory"
    if stat.S_ISFIFO(mode):
        return "a FIFO"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "a device"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "not a plain file"
