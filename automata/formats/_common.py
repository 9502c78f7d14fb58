"""What the DFA readers share: atom names, guard constants, messages, and building
the DFA with its errors mapped to where the reader found them."""

from __future__ import annotations

import re

from automata.dfa import DFA
from automata.errors import AutomatonError, FormatError
from automata.guards import FALSE, TRUE, Guard, exclusive_care

ATOM_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_.']*$")
CONSTANTS = {"true": TRUE, "false": FALSE}
MAX_FILE_BYTES = 256 << 20  # the largest DFA file read

Rows = tuple[tuple[tuple[Guard, int], ...], ...]


def care_of(atoms: tuple[str, ...], exclusive: bool) -> Guard:
    """The assignments that are letters (see :attr:`DFA.care`)."""
    return exclusive_care(atoms) if exclusive else TRUE


def clip(text: str, width: int = 60) -> str:
    """``text`` shortened for a one-line message."""
    return text if len(text) <= width else text[: width - 3] + "..."


def build(
    atoms: tuple[str, ...],
    exclusive: bool,
    edges: Rows,
    accepting: frozenset[int],
    initial: int,
    descriptions: tuple[str, ...] | None,
    file: str | None,
) -> DFA:
    """The DFA, checked by its own constructor (the one check of the rows: complete,
    deterministic, one edge per target); its error names the state and the edge,
    and becomes a :class:`FormatError` of the file.

    Raises:
        FormatError: the parts do not make a DFA (overlapping or missing guards, ...).
    """
    try:
        return DFA(
            atoms=atoms,
            exclusive=exclusive,
            edges=edges,
            accepting=accepting,
            initial=initial,
            descriptions=descriptions,
        )
    except AutomatonError as err:
        raise FormatError(f"not a valid DFA: {err}", file=file) from None
