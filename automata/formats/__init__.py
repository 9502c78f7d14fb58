"""Save and load DFAs: JSON (:mod:`automata.formats.json`), HOA v1
(:mod:`automata.formats.hoa`) and networkx graphs (:mod:`automata.formats.networkx`),
one module per format; :func:`save` and :func:`load` choose by the file's suffix.

Every reader validates everything before building the DFA and raises
:class:`~automata.errors.FormatError` naming what is wrong (and, where the
format has lines, the line); it never returns a half-built automaton.
"""

from __future__ import annotations

import os
from pathlib import Path

from automata._reading import read_input_file
from automata.atomic import write_atomic
from automata.dfa import DFA
from automata.errors import FormatError
from automata.formats._common import MAX_FILE_BYTES
from automata.formats.hoa import from_hoa, to_hoa
from automata.formats.json import FORMAT_NAME, FORMAT_VERSION, from_json, to_json
from automata.formats.networkx import from_networkx, to_networkx

__all__ = [
    "FORMAT_NAME",
    "FORMAT_VERSION",
    "MAX_FILE_BYTES",
    "from_hoa",
    "from_json",
    "from_networkx",
    "load",
    "save",
    "to_hoa",
    "to_json",
    "to_networkx",
]


def save(dfa: DFA, path: str | os.PathLike[str], *, name: str | None = None) -> Path:
    """Write a DFA to ``.json`` or ``.hoa`` (by suffix), atomically.

    Raises:
        ValueError: another suffix.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == ".json":
        return write_atomic(path, to_json(dfa))
    if suffix == ".hoa":
        return write_atomic(path, to_hoa(dfa, name=name))
    raise ValueError(
        f"cannot save a DFA as {suffix or 'a file without suffix'!r}; use .json or .hoa"
    )


def load(path: str | os.PathLike[str]) -> DFA:
    """Read a DFA from a ``.json`` or ``.hoa`` file (by suffix).

    Raises:
        FormatError: the file is not valid, or has another suffix, or is not UTF-8, or
            cannot be read, or is not a regular file, or is larger than ``MAX_FILE_BYTES``.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".json", ".hoa"):
        raise FormatError(
            f"cannot read a DFA from {suffix or 'a file without suffix'!r}; use .json or .hoa",
            file=str(path),
        )
    data = read_input_file(path, limit=MAX_FILE_BYTES, what="DFA file", error=FormatError)
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as err:
        raise FormatError(
            f"not UTF-8 text ({err.reason} at byte {err.start})", file=str(path)
        ) from None
    if suffix == ".json":
        return from_json(text, file=str(path))
    return from_hoa(text, file=str(path))
