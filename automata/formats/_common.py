"""What the DFA readers and writers share: atom names and their spelling in guard
formulas, the guard constants, messages, and building the DFA (whose constructor is
the one check of the rows) with its error turned into the file's."""

from __future__ import annotations

import re

from automata.dfa import DFA
from automata.errors import AutomatonError, FormatError
from automata.guards import FALSE, TRUE, Guard, exclusive_care

IDENTIFIER = re.compile(r"[A-Za-z_][A-Za-z0-9_.']*")
"""An atom a formula may name bare; any other is written in quotes (``"door open"``)."""
CONSTANTS = {"true": TRUE, "false": FALSE}
MAX_FILE_BYTES = 256 << 20  # the largest DFA file read
ATOM_RULE = "a non-empty name without '\"' or a line break, as the task language allows"


def is_atom_name(name: str) -> bool:
    """Whether ``name`` can be an atom: what the task language accepts, bare or in
    quotes (docs/syntax-compatibility.md)."""
    return bool(name) and '"' not in name and "\n" not in name


def spelling(name: str) -> str:
    """An atom as a guard formula writes it: bare if an identifier other than a
    constant, else in quotes."""
    bare = IDENTIFIER.fullmatch(name) is not None and name not in CONSTANTS
    return name if bare else f'"{name}"'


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
