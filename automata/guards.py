"""Symbolic guards: boolean functions over atom names as hash-consed BDD nodes.

A :class:`Guard` is a node of one process-wide reduced ordered binary decision
diagram (ROBDD). Nodes are hash-consed, so two guards denoting the same boolean
function are the *same object*: ``==`` and ``hash`` are O(1) and a DFA's edges
can be compared, merged and minimized without ever normalising formulas.

Variables are atom names, ordered by first use. Guards built from different
atom sets combine freely (the product of two DFAs simply conjoins guards).

Example:
    >>> a, b = Guard.atom("a"), Guard.atom("b")
    >>> g = a & ~b
    >>> g.evaluate(frozenset({"a"})), g.evaluate(frozenset({"a", "b"}))
    (True, False)
    >>> (a | b) & ~a == b & ~a
    True
    >>> g.to_formula()
    'a & !b'
"""

from __future__ import annotations

import weakref
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from functools import wraps
from typing import TYPE_CHECKING, TypeVar

from automata._deep import run_deep
from automata.bdd import BDD

if TYPE_CHECKING:
    import numpy as np

Letter = frozenset[str]
Cube = tuple[tuple[str, bool], ...]  # ((atom, polarity), ...) in variable order

# --- the manager ---------------------------------------------------------------
# One process-wide automata.bdd.BDD; variables are atom names (_NAMES[i] is
# variable i). _VAR/_LO/_HI are the manager's own lists (changed only in place).
_M = BDD()
_VAR, _LO, _HI = _M.var, _M.lo, _M.hi
_mk, _not, _and, _or, _xor = _M.mk, _M.not_, _M.and_, _M.or_, _M.xor
_NAMES: list[str] = []
_INDEX: dict[str, int] = {}
_GUARDS: list[weakref.ref[Guard] | None] = []  # node -> its guard, while one is alive
_LETTERS: dict[tuple[frozenset[str], tuple[str, ...]], Guard] = {}
_BITS: dict[tuple[str, ...], dict[int, int]] = {}
_SUPPORT: dict[int, frozenset[str]] = {0: frozenset(), 1: frozenset()}


def _var_index(name: str) -> int:
    index = _INDEX.get(name)
    if index is None:
        if not isinstance(name, str) or not name:
            raise TypeError(f"an atom name must be a non-empty string, got {name!r}")
        index = len(_NAMES)
        _NAMES.append(name)
        _INDEX[name] = index
    return index


def _support(node: int) -> frozenset[str]:
    r = _SUPPORT.get(node)
    if r is None:
        r = _support(_LO[node]) | _support(_HI[node]) | {_NAMES[_VAR[node]]}
        _SUPPORT[node] = r
    return r


def _guard(node: int) -> Guard:
    """The guard of BDD node id ``node`` (the one live object for its function)."""
    try:
        ref = _GUARDS[node]
    except IndexError:  # grown geometrically, so this stays rare
        _GUARDS.extend([None] * (node + 1))
        ref = None
    g = None if ref is None else ref()
    if g is None:
        g = object.__new__(Guard)
        object.__setattr__(g, "_node", node)
        _GUARDS[node] = weakref.ref(g)
    return g


# --- bounding the manager -------------------------------------------------------
# Guards nobody holds any more leave their nodes behind, and every operation leaves
# a memo entry: a process that compiles task after task would grow without end.
# So the manager is compacted to the nodes of the live guards, at a moment when no
# caller holds bare node ids (outside every `holding_nodes` section), once it has
# doubled since the last compaction.
MIN_COLLECT_SIZE = 1 << 18
"""Nodes plus memo entries below which the manager is never compacted: tens of MB at
most, and enough for the guards of a large task (``F p1 & … & F p10``) to survive
from one compilation of it to the next instead of being rebuilt each time."""

_holding = 0
_next_collect = MIN_COLLECT_SIZE


def manager_size() -> int:
    """Nodes plus memoised results in the process-wide manager (what compaction bounds)."""
    return len(_M) + _M.cached() + len(_SUPPORT)


def collect() -> bool:
    """Compact the process-wide manager to the nodes of the guards still alive (and
    the atoms they use), unless a :func:`holding_nodes` section is open.

    Live guards keep their identity and meaning; only node ids change, which is why
    no section that holds bare ids may be open.

    Returns:
        Whether the manager was compacted.
    """
    global _next_collect
    if _holding:
        return False
    live = [g for ref in _GUARDS if ref is not None and (g := ref()) is not None]
    _LETTERS.clear()
    node_map, old_vars = _M.compact(g._node for g in live)
    _GUARDS.clear()
    _GUARDS.extend([None] * len(_M))
    for g in live:
        node = node_map[g._node]
        object.__setattr__(g, "_node", node)
        _GUARDS[node] = weakref.ref(g)
    names = [_NAMES[v] for v in old_vars]
    _NAMES[:] = names
    _INDEX.clear()
    _INDEX.update((name, i) for i, name in enumerate(names))
    _BITS.clear()
    _SUPPORT.clear()
    _SUPPORT.update({0: frozenset(), 1: frozenset()})
    _next_collect = max(MIN_COLLECT_SIZE, 2 * manager_size())
    return True


@contextmanager
def holding_nodes() -> Iterator[None]:
    """A section in which bare node ids (:func:`node_of`, :data:`node_and`, …) may be
    kept between calls: the manager is not compacted inside it. Entering the
    outermost section compacts the manager first if it has doubled since last time."""
    global _holding
    if not _holding and manager_size() > _next_collect:
        collect()
    _holding += 1
    try:
        yield
    finally:
        _holding -= 1


_F = TypeVar("_F", bound=Callable[..., object])


def _deep_retry(fn: _F) -> _F:
    """``fn``, run again on a deep stack (``automata._deep``) if it runs out of frames.

    The BDD operations recurse once per variable on a path, so guards over more than
    about 900 atoms (``exclusive atoms p0 … p999``) go deeper than Python's default
    limit. The retry costs nothing on the usual path (a ``try`` is free until it
    raises); the compiler's own loops call :data:`node_and` and :data:`node_or`
    directly, on a deep stack where they need one.
    """

    @wraps(fn)
    def call(*args: object, **kwargs: object) -> object:
        try:
            return fn(*args, **kwargs)
        except RecursionError:
            return run_deep(fn, *args, **kwargs)

    return call  # type: ignore[return-value]


class Guard:
    """A boolean function over atom names; equal functions are the same object.

    Build guards with :data:`TRUE`, :data:`FALSE`, :meth:`Guard.atom` and the
    operators ``&``, ``|``, ``~``, ``^``. Never instantiate directly.
    """

    __slots__ = ("__weakref__", "_node")
    _node: int

    def __new__(cls, *args: object, **kwargs: object) -> Guard:
        raise TypeError("build guards with Guard.atom, TRUE, FALSE and the operators & | ~ ^")

    def __setattr__(self, name: str, value: object) -> None:
        raise AttributeError("Guard is immutable")

    def __reduce__(self) -> tuple[object, tuple[object, ...]]:
        # Pickling goes through cubes, so an unpickled guard is hash-consed again.
        return (Guard.from_cubes, (tuple(self.cubes()),))

    # --- construction ---------------------------------------------------------
    @staticmethod
    def atom(name: str) -> Guard:
        """The guard that holds exactly when atom ``name`` holds."""
        return _guard(_mk(_var_index(name), 0, 1))

    @staticmethod
    def from_cubes(cubes: Iterable[Iterable[tuple[str, bool]]]) -> Guard:
        """The disjunction of cubes, each a conjunction of ``(atom, polarity)`` literals."""
        node = 0
        for cube in cubes:
            term = 1
            for name, polarity in cube:
                lit = _mk(_var_index(name), 0, 1)
                term = _and(term, lit if polarity else _not(lit))
            node = _or(node, term)
        return _guard(node)

    @staticmethod
    def of_letter(letter: Iterable[str], atoms: Iterable[str]) -> Guard:
        """The guard true exactly on ``letter`` among assignments to ``atoms``."""
        key = (frozenset(letter), tuple(atoms))
        g = _LETTERS.get(key)
        if g is None:
            g = Guard.from_cubes([[(a, a in key[0]) for a in key[1]]])
            _LETTERS[key] = g
        return g

    # --- boolean operators ----------------------------------------------------
    @_deep_retry
    def __and__(self, other: Guard) -> Guard:
        return _guard(_and(self._node, other._node))

    @_deep_retry
    def __or__(self, other: Guard) -> Guard:
        return _guard(_or(self._node, other._node))

    @_deep_retry
    def __xor__(self, other: Guard) -> Guard:
        return _guard(_xor(self._node, other._node))

    @_deep_retry
    def __invert__(self) -> Guard:
        return _guard(_not(self._node))

    @_deep_retry
    def implies(self, other: Guard) -> bool:
        """Whether ``self`` implies ``other`` everywhere (``self & ~other`` is false)."""
        return _and(self._node, _not(other._node)) == 0

    @property
    def is_true(self) -> bool:
        return self._node == 1

    @property
    def is_false(self) -> bool:
        return self._node == 0

    def __bool__(self) -> bool:
        raise TypeError("a Guard has no truth value; use .is_true / .is_false / .evaluate")

    # --- queries --------------------------------------------------------------
    def evaluate(self, letter: Letter | Iterable[str]) -> bool:
        """Whether the guard holds on a letter (the set of atoms that are true)."""
        node = self._node
        while node > 1:
            node = _HI[node] if _NAMES[_VAR[node]] in letter else _LO[node]
        return node == 1

    @property
    @_deep_retry
    def support(self) -> frozenset[str]:
        """The atoms the guard depends on."""
        return _support(self._node)

    @_deep_retry
    def restrict(self, values: Mapping[str, bool]) -> Guard:
        """The guard with some atoms fixed to constants."""
        fixed = {_INDEX[name]: bool(v) for name, v in values.items() if name in _INDEX}
        memo: dict[int, int] = {}

        def go(node: int) -> int:
            if node < 2:
                return node
            r = memo.get(node)
            if r is None:
                var = _VAR[node]
                if var in fixed:
                    r = go(_HI[node] if fixed[var] else _LO[node])
                else:
                    r = _mk(var, go(_LO[node]), go(_HI[node]))
                memo[node] = r
            return r

        return _guard(go(self._node))

    def pick(self, atoms: Iterable[str] = ()) -> Letter | None:
        """One letter satisfying the guard (atoms off the chosen path are false), or None."""
        del atoms  # atoms outside the support are simply false
        node = self._node
        if node == 0:
            return None
        true: set[str] = set()
        while node > 1:
            # prefer the low branch (fewer atoms true) when it can still reach TRUE
            if _LO[node] != 0:
                node = _LO[node]
            else:
                true.add(_NAMES[_VAR[node]])
                node = _HI[node]
        return frozenset(true)

    def letters(self, atoms: Sequence[str]) -> Iterator[Letter]:
        """All letters over ``atoms`` (which must cover the support) on which the guard holds."""
        missing = self.support - set(atoms)
        if missing:
            raise ValueError(f"atoms {sorted(missing)} of the guard are not among {list(atoms)}")
        order = sorted(atoms, key=_var_index)

        def go(node: int, i: int, true: tuple[str, ...]) -> Iterator[Letter]:
            if node == 0:
                return
            if i == len(order):
                yield frozenset(true)
                return
            name = order[i]
            if node > 1 and _NAMES[_VAR[node]] == name:
                yield from go(_LO[node], i + 1, true)
                yield from go(_HI[node], i + 1, (*true, name))
            else:
                yield from go(node, i + 1, true)
                yield from go(node, i + 1, (*true, name))

        return go(self._node, 0, ())

    @_deep_retry
    def truth_table(self, atoms: Sequence[str]) -> np.ndarray:
        """Truth values on all ``2**len(atoms)`` letters, letter ``m`` = {atoms[i] : bit i of m}.

        Returns:
            bool array of shape (2**len(atoms),).
        """
        import numpy as np  # only here: guards are used where numpy is not loaded

        n = len(atoms)
        position = {name: i for i, name in enumerate(atoms)}
        missing = self.support - position.keys()
        if missing:
            raise ValueError(f"atoms {sorted(missing)} of the guard are not among {list(atoms)}")
        index = np.arange(1 << n, dtype=np.int64)
        memo: dict[int, np.ndarray] = {
            0: np.zeros(1 << n, dtype=bool),
            1: np.ones(1 << n, dtype=bool),
        }

        def go(node: int) -> np.ndarray:
            r = memo.get(node)
            if r is None:
                bit = (index >> position[_NAMES[_VAR[node]]]) & 1
                r = np.where(bit.astype(bool), go(_HI[node]), go(_LO[node]))
                memo[node] = r
            return r

        return go(self._node)

    @_deep_retry
    def count(self, atoms: Sequence[str]) -> int:
        """How many letters over ``atoms`` satisfy the guard (``atoms`` must cover the support)."""
        levels = sorted(_var_index(a) for a in set(atoms))
        rank = {v: i for i, v in enumerate(levels)}
        n = len(levels)
        if not self.support <= set(atoms):
            raise ValueError("atoms must cover the guard's support")
        memo: dict[int, int] = {}

        def level(node: int) -> int:
            return n if node < 2 else rank[_VAR[node]]

        def go(node: int) -> int:  # models over the variables from level(node) on
            if node < 2:
                return node
            r = memo.get(node)
            if r is None:
                lv = level(node)
                lo, hi = _LO[node], _HI[node]
                r = go(lo) * (1 << (level(lo) - lv - 1)) + go(hi) * (1 << (level(hi) - lv - 1))
                memo[node] = r
            return r

        return go(self._node) * (1 << level(self._node))

    @_deep_retry
    def canonical(self, atoms: Sequence[str]) -> str:
        """A text that is equal for equal guards in *any* process: the reduced
        Shannon expansion in the order of ``atoms`` (independent of this
        process's BDD variable order). ``atoms`` must cover the support."""
        if not self.support <= set(atoms):
            raise ValueError("atoms must cover the guard's support")
        memo: dict[tuple[int, int], str] = {}

        def go(g: Guard, i: int) -> str:
            if g._node < 2:
                return str(g._node)
            key = (g._node, i)
            text = memo.get(key)
            if text is None:
                name = atoms[i]
                lo, hi = g.restrict({name: False}), g.restrict({name: True})
                text = go(lo, i + 1) if lo is hi else f"{name}?{go(hi, i + 1)}:{go(lo, i + 1)}"
                memo[key] = text
            return text

        return go(self, 0)

    def cubes(self) -> Iterator[Cube]:
        """The BDD's paths to TRUE as disjoint cubes (not minimal; see :meth:`cover`)."""

        def go(node: int, path: Cube) -> Iterator[Cube]:
            if node == 1:
                yield path
            elif node > 1:
                name = _NAMES[_VAR[node]]
                yield from go(_LO[node], (*path, (name, False)))
                yield from go(_HI[node], (*path, (name, True)))

        return go(self._node, ())

    def cube_bits(self, atoms: Sequence[str]) -> list[tuple[int, int]]:
        """The BDD's paths to TRUE as ``(mask, value)`` pairs over bit ``i`` = ``atoms[i]``.

        A letter (as a bitmask) satisfies the guard iff ``letter & mask == value``
        for one of the (disjoint) pairs. ``atoms`` must cover the support.
        """
        return cube_bits_of((self,), atoms)[self]

    @_deep_retry
    def cover(self, care: Guard | None = None) -> list[Cube]:
        """An irredundant sum of products equal to the guard wherever ``care`` holds.

        Minato–Morreale ISOP on the interval [guard & care, guard | ~care]: outside
        ``care`` (e.g. letters with two atoms under an exclusive alphabet) the
        cover may be anything, which is what keeps rendered guards short.
        """
        care_node = 1 if care is None else care._node
        lower = _and(self._node, care_node)
        upper = _or(self._node, _not(care_node))
        memo: dict[tuple[int, int], tuple[list[Cube], int]] = {}
        return _isop(lower, upper, memo)[0]

    @_deep_retry
    def to_formula(self, care: Guard | None = None, atoms: Sequence[str] | None = None) -> str:
        """A short readable formula (``O1``, ``!O1 & !OB``, ``a | b``, ``true``) for the guard.

        Args:
            care: the letters that matter (e.g. :func:`exclusive_care`); outside it
                the formula may differ from the guard.
            atoms: the order in which to write atoms (default: by name).

        Returns:
            The shorter of a sum of products of the guard and the negation of a
            sum of products of its complement.
        """
        care = TRUE if care is None else care
        if _and(self._node, care._node) == 0:
            return "false"
        if care.implies(self):
            return "true"
        rank = {name: i for i, name in enumerate(atoms)} if atoms is not None else {}

        def key(name: str) -> tuple[int, str]:
            return (rank.get(name, len(rank)), name)

        def sop(cover: list[Cube]) -> tuple[int, str]:
            terms = []
            literals = 0
            for cube in sorted(cover, key=lambda c: [key(n) for n, _ in c]):
                lits = [
                    ("" if pol else "!") + name
                    for name, pol in sorted(cube, key=lambda lit: key(lit[0]))
                ]
                literals += len(lits)
                terms.append(lits)
            if len(terms) == 1:
                text = " & ".join(terms[0])
            else:
                text = " | ".join(
                    " & ".join(t) if len(t) == 1 else "(" + " & ".join(t) + ")" for t in terms
                )
            return literals, text

        pos_lits, pos_text = sop(self.cover(care))
        neg_lits, neg_text = sop((~self).cover(care))
        # "!(...)" costs one more symbol; on a tie the positive form reads better
        if neg_lits + 1 < pos_lits:
            return f"!({neg_text})"
        return pos_text

    def __repr__(self) -> str:
        return f"Guard({self.to_formula()!r})"


def _isop(
    lower: int, upper: int, memo: dict[tuple[int, int], tuple[list[Cube], int]]
) -> tuple[list[Cube], int]:
    if lower == 0:
        return [], 0
    if upper == 1:
        return [()], 1
    key = (lower, upper)
    hit = memo.get(key)
    if hit is not None:
        return hit
    var = min(_VAR[lower], _VAR[upper])
    name = _NAMES[var]
    l0, l1 = (_LO[lower], _HI[lower]) if _VAR[lower] == var else (lower, lower)
    u0, u1 = (_LO[upper], _HI[upper]) if _VAR[upper] == var else (upper, upper)
    c0, f0 = _isop(_and(l0, _not(u1)), u0, memo)
    c1, f1 = _isop(_and(l1, _not(u0)), u1, memo)
    rest_lower = _or(_and(l0, _not(f0)), _and(l1, _not(f1)))
    cs, fs = _isop(rest_lower, _and(u0, u1), memo)
    cover = [((name, False), *c) for c in c0] + [((name, True), *c) for c in c1] + cs
    lit = _mk(var, 0, 1)
    func = _or(_or(_and(_not(lit), f0), _and(lit, f1)), fs)
    memo[key] = (cover, func)
    return cover, func


TRUE: Guard = _guard(1)
FALSE: Guard = _guard(0)


def disjunction(guards: Iterable[Guard]) -> Guard:
    """The OR of many guards (FALSE for none)."""
    return _guard(_fold(_or, 0, [g._node for g in guards]))


def conjunction(guards: Iterable[Guard]) -> Guard:
    """The AND of many guards (TRUE for none)."""
    return _guard(_fold(_and, 1, [g._node for g in guards]))


@_deep_retry
def _fold(op: Callable[[int, int], int], node: int, nodes: list[int]) -> int:
    """``op`` over ``nodes`` from ``node`` on, bottom variables first: each step then puts
    its operand above what is built (n atoms: n steps, not n^2 down a growing chain)."""
    nodes.sort(key=lambda u: _VAR[u] if u > 1 else -1, reverse=True)
    for other in nodes:
        node = op(node, other)
    return node


# A fast path for loops that combine many guards (the compiler's products of
# partitions): they work on BDD node ids and wrap only what they keep. Bare ids
# stay valid only inside a `holding_nodes` section.
node_and = _and
node_or = _or
guard_of = _guard


def node_of(guard: Guard) -> int:
    """The BDD node id of a guard (0 false, 1 true), for :data:`node_and`,
    :data:`node_or` and :data:`guard_of`."""
    return guard._node


def node_branches(node: int) -> tuple[str, int, int]:
    """The atom that inner node ``node`` (not 0 or 1) tests, and its low (atom false)
    and high children."""
    return _NAMES[_VAR[node]], _LO[node], _HI[node]


@_deep_retry
def cube_bits_of(
    guards: Iterable[Guard], atoms: Sequence[str]
) -> dict[Guard, list[tuple[int, int]]]:
    """:meth:`Guard.cube_bits` of many guards at once, sharing the work on common BDD nodes.

    The guards of one automaton share most of their nodes (a state's edges are
    cofactors of one another), so each node's paths are listed once.
    """
    bit = _bits(atoms)
    memo: dict[int, list[tuple[int, int]]] = {0: [], 1: [(0, 0)]}

    def go(node: int) -> list[tuple[int, int]]:
        b = _bit(bit, node, atoms)
        lo, hi = _LO[node], _HI[node]
        out = [(m | b, v) for m, v in (memo[lo] if lo in memo else go(lo))] if lo else []
        if hi:
            out += [(m | b, v | b) for m, v in (memo[hi] if hi in memo else go(hi))]
        memo[node] = out
        return out

    return {g: memo[g._node] if g._node in memo else go(g._node) for g in guards}


@_deep_retry
def first_letters_of(guards: Iterable[Guard], atoms: Sequence[str]) -> dict[Guard, int]:
    """The smallest letter of each non-false guard, as a bit mask over ``atoms`` (bit
    ``i`` = ``atoms[i]``): the smallest value of its :meth:`Guard.cube_bits`, found
    without listing the paths (per node, the smaller of its low branch's and its high
    branch's with the node's bit set)."""
    bit = _bits(atoms)
    memo: dict[int, int] = {1: 0}

    def go(node: int) -> int:
        b = _bit(bit, node, atoms)
        lo, hi = _LO[node], _HI[node]
        best = (memo[lo] if lo in memo else go(lo)) if lo else None
        if hi:
            high = (memo[hi] if hi in memo else go(hi)) | b
            best = high if best is None or high < best else best
        memo[node] = best  # type: ignore[assignment]  # a non-false node has a letter
        return best  # type: ignore[return-value]

    return {g: memo[g._node] if g._node in memo else go(g._node) for g in guards}


@_deep_retry
def exclusive_letters_of(guards: Iterable[Guard], atoms: Sequence[str]) -> dict[Guard, int]:
    """The letters of an exclusive alphabet on which each guard holds, as a bit mask:
    bit 0 is the empty letter, bit ``i + 1`` the letter ``{atoms[i]}`` (the order of
    ``DFA.letters()``). Letters with two atoms are not letters there and count for
    nothing. Per node: the low branch's letters but the node's own atom's, which holds
    iff the high branch holds on the empty letter (its bit 0)."""
    bit = {_var_index(name): 2 << i for i, name in enumerate(atoms)}
    memo: dict[int, int] = {0: 0, 1: (2 << len(atoms)) - 1}

    def go(node: int) -> int:
        b = bit.get(_VAR[node])
        if b is None:
            raise ValueError(f"atom {_NAMES[_VAR[node]]!r} of the guard is not among {list(atoms)}")
        lo, hi = _LO[node], _HI[node]
        low = memo[lo] if lo in memo else go(lo)
        high = memo[hi] if hi in memo else go(hi)  # bit 0: every atom below false
        out = (low & ~b) | (b if high & 1 else 0)
        memo[node] = out
        return out

    return {g: memo[g._node] if g._node in memo else go(g._node) for g in guards}


def _bits(atoms: Sequence[str]) -> dict[int, int]:
    """Variable index -> bit of its atom in ``atoms`` (cached per atom tuple)."""
    key = tuple(atoms)
    bit = _BITS.get(key)
    if bit is None:
        bit = _BITS[key] = {_var_index(name): 1 << i for i, name in enumerate(key)}
    return bit


def _bit(bit: dict[int, int], node: int, atoms: Sequence[str]) -> int:
    b = bit.get(_VAR[node])
    if b is None:
        raise ValueError(f"atom {_NAMES[_VAR[node]]!r} of the guard is not among {list(atoms)}")
    return b


def exclusive_care(atoms: Sequence[str]) -> Guard:
    """The letters of an exclusive alphabet: at most one of ``atoms`` holds."""
    # Built from the last variable up: none[i] = no atom from i on, one[i] = at most one.
    ordered = sorted(set(atoms), key=_var_index)
    none_node, atmost_node = 1, 1
    for name in reversed(ordered):
        var = _var_index(name)
        atmost_node = _mk(var, atmost_node, none_node)
        none_node = _mk(var, none_node, 0)
    return _guard(atmost_node)
