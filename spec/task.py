"""``Task``: a compiled task — its minimal DFA and the map from MDP labels to DFA letters."""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import TYPE_CHECKING

from automata.dfa import DFA
from automata.errors import LabelError
from spec import ast

if TYPE_CHECKING:
    from spec.parse import Syntax

__all__ = ["Task"]


@dataclass(frozen=True, slots=True)
class Task:
    """A named task compiled to a minimal, complete DFA (see docs/CONTRACTS.md).

    Attributes:
        name: the task's name (``task NAME = ...``; ``"task"`` for ``spec.compile``).
        source: the formula as written.
        atoms: the alphabet's atoms, in declaration order.
        exclusive: whether at most one atom holds per step.
        dfa: the minimal complete DFA; state 0 is initial and never accepting.
        labeling: MDP label name -> the atoms it makes true (``label`` statements; an
            ``ignore`` statement maps a name to no atom). Names not in it that are atoms
            map to themselves; any other name raises ``LabelError`` unless
            ``ignore_unknown``.
        ignore_unknown: ``ignore *`` in the task file: unknown label names are ignored.
        formula: the formula's syntax tree, names resolved (``None`` if not kept).
        syntax: how ``source`` reads: ``"todirl"``, ``"spot"`` or ``"ltlf2dfa"``
            (docs/syntax-compatibility.md).
    """

    name: str
    source: str
    atoms: tuple[str, ...]
    exclusive: bool
    dfa: DFA
    labeling: Mapping[str, frozenset[str]] = field(default_factory=dict)
    ignore_unknown: bool = False
    formula: ast.Formula | None = field(default=None, compare=False)
    syntax: Syntax = "todirl"

    def __post_init__(self) -> None:
        labeling = MappingProxyType({str(k): frozenset(v) for k, v in self.labeling.items()})
        object.__setattr__(self, "labeling", labeling)
        object.__setattr__(self, "atoms", tuple(self.atoms))

    @property
    def accepting(self) -> frozenset[int]:
        """The DFA's accepting states (success: absorbing in the product)."""
        return self.dfa.accepting

    @property
    def traps(self) -> frozenset[int]:
        """The DFA's states that cannot reach acceptance (failure: absorbing in the product)."""
        return self.dfa.traps

    def letter(self, mdp_label: Iterable[str] | str | None) -> frozenset[str]:
        """The DFA letter of an MDP state's label set (its event names).

        Args:
            mdp_label: the names an MDP state emits: an iterable of names, a single name,
                or ``None`` for none.

        Returns:
            The atoms that hold, as a letter of ``self.dfa``.

        Raises:
            LabelError: a name that is neither bound, ignored nor an atom (unless the task
                file says ``ignore *``), or two atoms under ``exclusive``.
        """
        if mdp_label is None:
            names: Iterable[str] = ()
        elif isinstance(mdp_label, str):
            names = (mdp_label,)
        else:
            names = mdp_label
        atoms: set[str] = set()
        atom_set = self.atoms
        for name in names:
            bound = self.labeling.get(name)
            if bound is not None:
                atoms.update(bound)
            elif name in atom_set:
                atoms.add(name)
            elif not self.ignore_unknown:
                raise LabelError(
                    f"label {name!r} is neither an atom of task '{self.name}' "
                    f"({', '.join(self.atoms)}) nor bound in the task file; add "
                    f"'label {name} -> ATOM' or 'ignore {name}' (or 'ignore *') to it"
                )
        if self.exclusive and len(atoms) > 1:
            raise LabelError(
                f"label {sorted(names) if not isinstance(names, tuple) else list(names)} makes "
                f"{len(atoms)} atoms true ({', '.join(sorted(atoms))}), but the atoms of task "
                f"'{self.name}' are exclusive (at most one per step)"
            )
        return frozenset(atoms)

    def step(self, q: int, mdp_label: Iterable[str] | str | None) -> int:
        """The DFA state after ``q`` on an MDP state's label set."""
        return self.dfa.step(q, self.letter(mdp_label))
