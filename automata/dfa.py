"""Complete deterministic finite automata with symbolic guards over atoms.

A :class:`DFA` reads *letters* — sets of atoms that hold at one step — and has,
per state, one edge per successor whose :class:`~automata.guards.Guard` says on
which letters it is taken. Guards of a state are disjoint and cover the
alphabet, so the automaton is complete and deterministic by construction (it is
checked once, when the DFA is built, and the DFA is immutable after that).

Alphabets: by default every subset of the atoms is a letter (2^n letters). An
*exclusive* alphabet allows at most one atom at a time (n + 1 letters: no atom,
or exactly one); its ``care`` guard says which assignments are letters.

Traces follow docs/semantics.md, Semantics 1: a trace is the list of labels of the visited states,
the DFA starts in ``initial`` before reading the first letter, and a trace is
accepted iff the state after reading all of it is accepting. The empty trace is
never accepted.

Example:
    >>> from automata.guards import Guard
    >>> a = Guard.atom("a")
    >>> dfa = DFA(atoms=("a",), exclusive=False,
    ...           edges=(((a, 1), (~a, 0)), ((a | ~a, 1),)), accepting=frozenset({1}))
    >>> dfa.run([set(), {"a"}, set()])
    [0, 0, 1, 1]
    >>> dfa.accepts([{"a"}]), dfa.accepts([]), dfa.accepts([None])
    (True, False, False)
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable, Hashable, Iterable, Mapping, Sequence
from dataclasses import FrozenInstanceError, dataclass
from itertools import combinations
from typing import Any, Protocol

from automata.errors import AutomatonError, LabelError
from automata.guards import FALSE, TRUE, Guard, Letter, disjunction, exclusive_care

Label = Iterable[str] | str | None
"""What a user passes for one step: atom names, or (exclusive) one name or None."""

Trace = Sequence[Label]
Edge = tuple[Guard, int]


class Rows(Protocol):
    """Transitions held elsewhere, whose edges a :class:`DFA` builds on first use (the
    compiler's shared transition diagram, :mod:`automata.transitions`)."""

    @property
    def num_states(self) -> int: ...

    def row(self, q: int) -> tuple[Edge, ...]:
        """State ``q``'s edges, as :attr:`DFA.edges` holds them (sorted by target)."""
        ...

    def step(self, q: int, letter: Letter) -> int:
        """The successor of ``q`` on a letter of the alphabet."""
        ...

    def targets(self, q: int) -> tuple[int, ...]:
        """The successors of ``q``, ascending."""
        ...

    def release(self) -> None:
        """Every row is written out: drop what writing them kept."""
        ...


class DFA:
    """A complete DFA over the letters of ``atoms``; immutable.

    Attributes:
        atoms: the alphabet's atoms, in declaration order.
        exclusive: whether at most one atom holds per letter.
        edges: ``edges[q]`` = ``((guard, target), ...)``: one edge per target,
            guards non-false, pairwise disjoint on the alphabet, covering it.
        accepting: the accepting states.
        initial: the initial state (0 for compiled and minimized DFAs).
        descriptions: optional text per state, e.g. the residual formula that
            the state stands for ("O1 reached, now F(O2 & F O3)").

    A compiled DFA keeps its transitions as one diagram shared by its states
    (:mod:`automata.transitions`): its edges, and its descriptions, are written out
    on first use, row by row where a method needs only some (:meth:`step`,
    :meth:`targets`, :meth:`guard`). Equality, hashing and pickling see the edges
    and descriptions themselves.
    """

    __slots__ = (
        "_cache",
        "_care",
        "_describe",
        "_descriptions",
        "_edges",
        "_num_states",
        "_row_cache",
        "_rows",
        "_traps",
        "accepting",
        "atoms",
        "exclusive",
        "initial",
    )

    atoms: tuple[str, ...]
    exclusive: bool
    accepting: frozenset[int]
    initial: int
    _edges: tuple[tuple[Edge, ...], ...] | None  # None until a compiled DFA writes them out
    _rows: Rows | None  # where a compiled DFA's rows come from
    _row_cache: dict[int, tuple[Edge, ...]]  # rows written out one at a time
    _num_states: int
    _descriptions: tuple[str, ...] | None
    _describe: Callable[[], tuple[str, ...]] | None  # writes the descriptions on first use
    _care: Guard
    _traps: frozenset[int] | None
    _cache: dict[tuple[int, Letter], int]  # step's answers

    def __init__(
        self,
        atoms: Sequence[str],
        exclusive: bool,
        edges: Iterable[Iterable[tuple[Guard, int]]],
        accepting: Iterable[int],
        initial: int = 0,
        descriptions: Sequence[str] | None = None,
    ) -> None:
        atoms = tuple(atoms)
        if len(set(atoms)) != len(atoms):
            raise AutomatonError(f"duplicate atoms in {list(atoms)}")
        rows = tuple(tuple((g, int(t)) for g, t in state) for state in edges)
        accepting = frozenset(int(q) for q in accepting)
        n = len(rows)
        if n == 0:
            raise AutomatonError("a DFA needs at least one state")
        if not 0 <= initial < n:
            raise AutomatonError(f"initial state {initial} is not among the {n} states")
        bad = sorted(q for q in accepting if not 0 <= q < n)
        if bad:
            raise AutomatonError(f"accepting states {bad} are not among the {n} states")
        if descriptions is not None:
            descriptions = tuple(str(d) for d in descriptions)
            if len(descriptions) != n:
                raise AutomatonError(f"{len(descriptions)} descriptions for {n} states")
        exclusive = bool(exclusive)
        _check_edges(rows, atoms, exclusive_care(atoms) if exclusive else TRUE)
        self._fill(atoms, exclusive, rows, accepting, initial, descriptions, None)

    def _fill(
        self,
        atoms: tuple[str, ...],
        exclusive: bool,
        edges: tuple[tuple[Edge, ...], ...] | Rows,
        accepting: frozenset[int],
        initial: int,
        descriptions: tuple[str, ...] | Callable[[], tuple[str, ...]] | None,
        traps: frozenset[int] | None,
    ) -> None:
        put = object.__setattr__
        put(self, "atoms", atoms)
        put(self, "exclusive", exclusive)
        put(self, "accepting", accepting)
        put(self, "initial", initial)
        if isinstance(edges, tuple):
            put(self, "_edges", edges)
            put(self, "_rows", None)
            put(self, "_num_states", len(edges))
        else:
            put(self, "_edges", None)
            put(self, "_rows", edges)
            put(self, "_num_states", edges.num_states)
        put(self, "_row_cache", {})
        if callable(descriptions):
            put(self, "_descriptions", None)
            put(self, "_describe", descriptions)
        else:
            put(self, "_descriptions", descriptions)
            put(self, "_describe", None)
        put(self, "_care", exclusive_care(atoms) if exclusive else TRUE)
        put(self, "_traps", traps)
        put(self, "_cache", {})

    @classmethod
    def _unchecked(
        cls,
        atoms: tuple[str, ...],
        exclusive: bool,
        edges: tuple[tuple[Edge, ...], ...] | Rows,
        accepting: frozenset[int],
        initial: int = 0,
        descriptions: tuple[str, ...] | Callable[[], tuple[str, ...]] | None = None,
        traps: frozenset[int] | None = None,
    ) -> DFA:
        """Build without the edge checks, for algorithms whose output is correct by
        construction from a checked DFA (minimization, products, the compiler). Not
        for user data. ``edges`` may be :class:`Rows` (written out on first use) and
        ``descriptions`` a function that writes them (called on first use);
        ``traps``, where the caller knows them, saves computing them."""
        dfa = object.__new__(cls)
        dfa._fill(atoms, exclusive, edges, accepting, initial, descriptions, traps)
        return dfa

    # --- the value ------------------------------------------------------------
    @property
    def edges(self) -> tuple[tuple[Edge, ...], ...]:
        edges = self._edges
        if edges is None:
            edges = tuple(self._row(q) for q in range(self._num_states))
            object.__setattr__(self, "_edges", edges)
            object.__setattr__(self, "_row_cache", {})
            assert self._rows is not None
            self._rows.release()
        return edges

    def _row(self, q: int) -> tuple[Edge, ...]:
        """``edges[q]``, without writing out the other rows of a compiled DFA."""
        if self._edges is not None:
            return self._edges[q]
        row = self._row_cache.get(q)
        if row is None:
            assert self._rows is not None
            row = self._row_cache[q] = self._rows.row(q)
        return row

    @property
    def descriptions(self) -> tuple[str, ...] | None:
        descriptions = self._descriptions
        if descriptions is None and self._describe is not None:
            descriptions = self._describe()
            object.__setattr__(self, "_descriptions", descriptions)
            object.__setattr__(self, "_describe", None)
        return descriptions

    def _key(self) -> tuple[Any, ...]:
        """The value: what equality, hashing and pickling see (``_unchecked``'s order)."""
        return (
            self.atoms,
            self.exclusive,
            self.edges,
            self.accepting,
            self.initial,
            self.descriptions,
        )

    def __eq__(self, other: object) -> bool:
        if other.__class__ is not self.__class__:
            return NotImplemented
        assert isinstance(other, DFA)
        return self is other or self._key() == other._key()

    def __hash__(self) -> int:
        return hash(self._key())

    def __repr__(self) -> str:
        return (
            f"DFA(atoms={self.atoms!r}, exclusive={self.exclusive!r}, edges={self.edges!r},"
            f" accepting={self.accepting!r}, initial={self.initial!r},"
            f" descriptions={self.descriptions!r})"
        )

    def __setattr__(self, name: str, value: object) -> None:
        raise FrozenInstanceError(f"cannot assign to field {name!r}")

    def __delattr__(self, name: str) -> None:
        raise FrozenInstanceError(f"cannot delete field {name!r}")

    def __reduce__(self) -> tuple[Any, ...]:
        """Pickled by value: the edges and descriptions written out."""
        return (DFA._unchecked, (*self._key(), self._traps))

    # --- the alphabet ---------------------------------------------------------
    @property
    def num_states(self) -> int:
        return self._num_states

    @property
    def care(self) -> Guard:
        """The assignments that are letters: TRUE, or at-most-one atom when exclusive."""
        return self._care

    def letter(self, label: Label) -> Letter:
        """Normalise a label to a letter, checking it belongs to the alphabet.

        Args:
            label: an iterable of atom names; a single atom name; or ``None`` /
                an empty set for no atom.

        Raises:
            LabelError: an unknown atom, or two atoms under an exclusive alphabet.
        """
        if label is None:
            return frozenset()
        letter = frozenset((label,)) if isinstance(label, str) else frozenset(label)
        unknown = letter.difference(self.atoms)
        if unknown:
            raise LabelError(
                f"unknown atom(s) {sorted(map(str, unknown))} in label {sorted(map(str, letter))};"
                f" the atoms are {list(self.atoms)}"
            )
        if self.exclusive and len(letter) > 1:
            raise LabelError(
                f"label {sorted(letter)} has {len(letter)} atoms, but the atoms"
                f" {list(self.atoms)} are exclusive (at most one per step)"
            )
        return letter

    def letters(self) -> list[Letter]:
        """Every letter of the alphabet: n + 1 when exclusive, else all 2^n subsets."""
        if self.exclusive:
            return [frozenset(), *(frozenset((a,)) for a in self.atoms)]
        return [
            frozenset(c) for k in range(len(self.atoms) + 1) for c in combinations(self.atoms, k)
        ]

    # --- running --------------------------------------------------------------
    def step(self, q: int, label: Label) -> int:
        """The successor of state ``q`` on one label."""
        letter = self.letter(label)
        key = (q, letter)
        target = self._cache.get(key)
        if target is None:
            if not 0 <= q < self._num_states:
                raise AutomatonError(f"state {q} is not among the {self._num_states} states")
            if self._rows is not None:
                target = self._rows.step(q, letter)
            else:
                for guard, t in self._row(q):
                    if guard.evaluate(letter):
                        target = t
                        break
                else:  # unreachable for a validated DFA
                    raise AutomatonError(f"state {q} has no edge for letter {sorted(letter)}")
            self._cache[key] = target
        return target

    def run(self, trace: Trace) -> list[int]:
        """The states q0, q1, …, qk visited while reading a trace of k labels."""
        if isinstance(trace, str):
            raise LabelError(f"a trace is a list of labels, not the string {trace!r}")
        q = self.initial
        states = [q]
        for label in trace:
            q = self.step(q, label)
            states.append(q)
        return states

    def accepts(self, trace: Trace) -> bool:
        """Whether the trace is accepted; the empty trace never is (docs/semantics.md,
        Semantics 3)."""
        states = self.run(trace)
        return len(states) > 1 and states[-1] in self.accepting

    # --- structure ------------------------------------------------------------
    @property
    def traps(self) -> frozenset[int]:
        """States from which no accepting state can be reached (found on first use)."""
        traps = self._traps
        if traps is None:
            traps = _traps(self.edges, self.accepting)
            object.__setattr__(self, "_traps", traps)
        return traps

    def targets(self, q: int) -> tuple[int, ...]:
        """The successors of ``q``, one per edge."""
        if self._edges is None and self._rows is not None:
            return self._rows.targets(q)
        return tuple(t for _, t in self._row(q))

    def guard(self, q: int, target: int) -> Guard:
        """The guard of the edge from ``q`` to ``target`` (FALSE if there is none)."""
        for g, t in self._row(q):
            if t == target:
                return g
        return FALSE

    @property
    def num_edges(self) -> int:
        return sum(len(e) for e in self.edges)

    def with_descriptions(self, descriptions: Sequence[str] | None) -> DFA:
        """The same automaton with other state descriptions."""
        return DFA(
            self.atoms,
            self.exclusive,
            self.edges,
            self.accepting,
            self.initial,
            None if descriptions is None else tuple(descriptions),
        )

    # --- construction from tables -------------------------------------------
    @classmethod
    def from_table(
        cls,
        table: Sequence[Mapping[Any, int]],
        accepting: Iterable[int],
        atoms: Sequence[str],
        *,
        exclusive: bool = False,
        initial: int = 0,
        descriptions: Sequence[str] | None = None,
        complete: bool = False,
    ) -> DFA:
        """Build a DFA from an explicit transition table.

        Args:
            table: ``table[q]`` maps letters to successors. A key is a
                :class:`Guard`, or a label (a set of atoms, one atom name, or
                ``None`` for no atom) standing for exactly that letter, or the
                string ``"else"`` for every letter not otherwise listed.
            accepting: the accepting states.
            atoms: the atoms, in order.
            exclusive: whether the alphabet is exclusive.
            initial: the initial state.
            descriptions: optional text per state.
            complete: send letters missing from a row to a new non-accepting
                sink instead of raising.

        Raises:
            AutomatonError: overlapping keys, missing letters (unless
                ``complete``), or successors out of range.
            LabelError: a key naming an unknown atom.
        """
        atoms = tuple(atoms)
        care = exclusive_care(atoms) if exclusive else TRUE
        probe = _Alphabet(atoms, exclusive)
        n = len(table)
        rows: list[dict[int, Guard]] = []
        sink_needed = False
        for q, row in enumerate(table):
            merged: dict[int, Guard] = {}
            covered = FALSE
            rest: int | None = None
            for key, target in row.items():
                if isinstance(key, str) and key == "else":
                    rest = int(target)
                    continue
                g = (
                    key & care
                    if isinstance(key, Guard)
                    else Guard.of_letter(probe.letter(key), atoms)
                )
                if not (g & covered).is_false:
                    raise AutomatonError(f"state {q}: letter {key!r} is listed twice")
                covered = covered | g
                merged[int(target)] = merged.get(int(target), FALSE) | g
            missing = care & ~covered
            if not missing.is_false:
                if rest is not None:
                    merged[rest] = merged.get(rest, FALSE) | missing
                elif complete:
                    sink_needed = True
                    merged[n] = merged.get(n, FALSE) | missing
                else:
                    raise AutomatonError(
                        f"state {q} has no successor for letter {sorted(missing.pick() or ())}"
                        " (pass complete=True to add a sink)"
                    )
            rows.append(merged)
        if sink_needed:
            rows.append({n: care})
            if descriptions is not None:
                descriptions = [*descriptions, "sink"]
        for q, successors in enumerate(rows):
            for t in successors:
                if not 0 <= t < len(rows):
                    raise AutomatonError(f"state {q} goes to {t}, which is not a state")
        return cls(
            atoms,
            exclusive,
            tuple(tuple((g, t) for t, g in sorted(row.items())) for row in rows),
            frozenset(accepting),
            initial,
            None if descriptions is None else tuple(descriptions),
        )


@dataclass(frozen=True, slots=True)
class _Alphabet:
    """Letter handling without a DFA (used while building one)."""

    atoms: tuple[str, ...]
    exclusive: bool

    def letter(self, label: Label) -> Letter:
        return DFA.letter(self, label)  # type: ignore[arg-type]


def _check_edges(edges: tuple[tuple[Edge, ...], ...], atoms: tuple[str, ...], care: Guard) -> None:
    """Every state deterministic, complete and with one edge per target; the error
    names the state and the edge (its index in the row), so that a reader can point
    at the line that wrote them."""
    n = len(edges)
    alphabet = frozenset(atoms)
    for q, state in enumerate(edges):
        seen: set[int] = set()
        union = FALSE
        for i, (g, t) in enumerate(state):
            problem = None
            if not isinstance(g, Guard):
                problem = f": guard {g!r} is not a Guard"
            elif not 0 <= t < n:
                problem = f" goes to {t}, which is not a state"
            elif t in seen:
                problem = f" has two edges to state {t} (merge their guards with '|')"
            elif not g.support <= alphabet:
                problem = f": guard uses atoms {sorted(g.support - alphabet)} not in {list(atoms)}"
            elif (g & care).is_false:
                problem = f": the edge to {t} has a guard that is false on every letter"
            elif not (g & care & union).is_false:
                letter = show_letter((g & care & union).pick(atoms))
                problem = (
                    f" is not deterministic: the edge to {t} overlaps an earlier edge"
                    f" on letter {letter}"
                )
            if problem is not None:
                raise AutomatonError(f"state {q}{problem}", state=q, edge=i)
            seen.add(t)
            union = union | (g & care)
        if union is not care:
            missing = show_letter((care & ~union).pick(atoms))
            raise AutomatonError(
                f"state {q} is not complete: no edge for letter {missing}", state=q
            )


def show_letter(letter: Iterable[str] | None) -> str:
    """A letter as the messages write it: ``{}``, ``{a, b}``."""
    return "{" + ", ".join(sorted(letter or ())) + "}"


def _traps(edges: tuple[tuple[Edge, ...], ...], accepting: frozenset[int]) -> frozenset[int]:
    predecessors: list[list[int]] = [[] for _ in edges]
    for q, state in enumerate(edges):
        for _, t in state:
            predecessors[t].append(q)
    alive = set(accepting)
    queue = deque(accepting)
    while queue:
        t = queue.popleft()
        for q in predecessors[t]:
            if q not in alive:
                alive.add(q)
                queue.append(q)
    return frozenset(range(len(edges))) - alive


def fingerprint_key(dfa: DFA) -> tuple[Hashable, ...]:
    """A hashable, process-independent description of the automaton's structure.

    Guards are written canonically in the order of ``dfa.atoms``, so the key is
    equal for equal DFAs (same numbering) in any process; hash its ``repr`` for
    a checkpoint fingerprint.
    """
    return (
        dfa.atoms,
        dfa.exclusive,
        dfa.initial,
        tuple(sorted(dfa.accepting)),
        tuple(
            tuple(
                (t, (g & dfa.care).canonical(dfa.atoms))
                for g, t in sorted(state, key=lambda e: e[1])
            )
            for state in dfa.edges
        ),
    )


__all__ = [
    "DFA",
    "Edge",
    "Label",
    "Letter",
    "Trace",
    "disjunction",
    "fingerprint_key",
    "show_letter",
]
