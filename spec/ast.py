"""The typed, immutable syntax tree of the task language.

Formulas (LTLf) and regular expressions are frozen dataclasses with slots;
equal trees compare equal and hash alike. ``Name`` nodes exist only between
parsing and name resolution (``spec.parse``); the trees handed to users and to
the compiler hold ``Atom`` leaves instead. ``to_string`` prints any tree back in
the surface syntax with the fewest parentheses, so that
``parse(to_string(f)) == f`` for every tree the parser builds.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from functools import singledispatch

from automata._deep import deep

# ----------------------------------------------------------------------------- formulas


@dataclass(frozen=True, slots=True)
class Atom:
    """An atomic proposition: true at a step iff ``name`` is in that step's letter."""

    name: str


@dataclass(frozen=True, slots=True)
class Const:
    """``true`` or ``false``."""

    value: bool


@dataclass(frozen=True, slots=True)
class Last:
    """``last``: the current step is the last one of the trace."""


@dataclass(frozen=True, slots=True)
class Name:
    """An unresolved name (an atom or a ``let`` definition), with where it was written."""

    name: str
    line: int = field(default=0, compare=False)
    column: int = field(default=0, compare=False)


@dataclass(frozen=True, slots=True)
class Not:
    """``!arg``."""

    arg: Formula


@dataclass(frozen=True, slots=True)
class And:
    """``left & right``."""

    left: Formula
    right: Formula


@dataclass(frozen=True, slots=True)
class Or:
    """``left | right``."""

    left: Formula
    right: Formula


@dataclass(frozen=True, slots=True)
class Implies:
    """``left -> right``."""

    left: Formula
    right: Formula


@dataclass(frozen=True, slots=True)
class Iff:
    """``left <-> right``."""

    left: Formula
    right: Formula


@dataclass(frozen=True, slots=True)
class Next:
    """``X arg`` (strong next): a next step exists and ``arg`` holds there."""

    arg: Formula


@dataclass(frozen=True, slots=True)
class WeakNext:
    """``WX arg`` / ``N arg`` (weak next): there is no next step, or ``arg`` holds there."""

    arg: Formula


@dataclass(frozen=True, slots=True)
class Eventually:
    """``F arg``: ``arg`` holds now or at some later step."""

    arg: Formula


@dataclass(frozen=True, slots=True)
class Always:
    """``G arg``: ``arg`` holds now and at every later step."""

    arg: Formula


@dataclass(frozen=True, slots=True)
class Until:
    """``left U right`` (strong): ``right`` holds at some step, ``left`` at every step before."""

    left: Formula
    right: Formula


@dataclass(frozen=True, slots=True)
class Release:
    """``left R right``: ``right`` holds up to and including the first step where ``left`` holds
    (or to the end of the trace)."""

    left: Formula
    right: Formula


@dataclass(frozen=True, slots=True)
class WeakUntil:
    """``left W right``: ``left U right``, or ``left`` holds to the end of the trace."""

    left: Formula
    right: Formula


@dataclass(frozen=True, slots=True)
class Match:
    """``{ regex }``: the trace from the current step to its end is a word of ``regex``."""

    regex: Regex


# ----------------------------------------------------------------------------- regular expressions


@dataclass(frozen=True, slots=True)
class Letter:
    """One step whose letter satisfies ``formula`` (propositional: atoms, constants, ! & |)."""

    formula: Formula


@dataclass(frozen=True, slots=True)
class Concat:
    """``left ; right``."""

    left: Regex
    right: Regex


@dataclass(frozen=True, slots=True)
class Union:
    """``left | right``."""

    left: Regex
    right: Regex


@dataclass(frozen=True, slots=True)
class Star:
    """``arg*``: zero or more repetitions."""

    arg: Regex


@dataclass(frozen=True, slots=True)
class Repeat:
    """``arg{low,high}``: between ``low`` and ``high`` repetitions (``high=None``: no bound).

    ``arg+`` is ``Repeat(arg, 1, None)`` and ``arg?`` is ``Repeat(arg, 0, 1)``.
    """

    arg: Regex
    low: int
    high: int | None


Formula = (
    Atom
    | Const
    | Last
    | Name
    | Not
    | And
    | Or
    | Implies
    | Iff
    | Next
    | WeakNext
    | Eventually
    | Always
    | Until
    | Release
    | WeakUntil
    | Match
)
Regex = Letter | Concat | Union | Star | Repeat

TEMPORAL = (Last, Next, WeakNext, Eventually, Always, Until, Release, WeakUntil, Match)
_NODE_TYPES = Formula.__args__ + Regex.__args__  # type: ignore[attr-defined]


# ----------------------------------------------------------------------------- task files


@dataclass(frozen=True, slots=True)
class Definition:
    """``let name = formula`` (``formula`` resolved: its names are atoms)."""

    name: str
    formula: Formula


@dataclass(frozen=True, slots=True)
class TaskDef:
    """``task name = formula``; ``source`` is the formula as written in the file."""

    name: str
    formula: Formula
    source: str


@dataclass(frozen=True, slots=True)
class Binding:
    """``label mdp_name -> atoms``: an MDP label name that makes ``atoms`` true."""

    label: str
    atoms: tuple[str, ...]


@dataclass(frozen=True, slots=True)
class TaskFile:
    """A whole ``.task`` file, names resolved.

    Attributes:
        atoms: the declared atoms in order, or ``None`` when the file declares none
            (each task's atoms are then those of its formula, in order of appearance).
        exclusive: at most one atom holds per step.
        definitions: the ``let`` definitions, in file order.
        tasks: the tasks, in file order.
        bindings: ``label`` statements (MDP label name -> atoms).
        ignored: MDP label names that make no atom true (``ignore name``).
        ignore_unknown: ``ignore *``: unknown MDP label names are ignored instead of an error.
    """

    atoms: tuple[str, ...] | None
    exclusive: bool
    definitions: tuple[Definition, ...]
    tasks: tuple[TaskDef, ...]
    bindings: tuple[Binding, ...] = ()
    ignored: tuple[str, ...] = ()
    ignore_unknown: bool = False


# ----------------------------------------------------------------------------- helpers


def children(node: Formula | Regex) -> tuple[Formula | Regex, ...]:
    """The formula and regex nodes directly under ``node``, left to right."""
    kids = (getattr(node, name) for name in node.__slots__)
    return tuple(k for k in kids if isinstance(k, _NODE_TYPES))


def atoms_of(formula: Formula) -> tuple[str, ...]:
    """The atom names of ``formula`` in order of first appearance (left to right).

    Iterative, and each shared subtree (a ``let`` definition used twice is one object)
    is walked once: linear in the number of distinct nodes, at any depth."""
    seen: dict[str, None] = {}
    visited: set[int] = set()
    stack: list[Formula | Regex] = [formula]
    while stack:
        node = stack.pop()
        if id(node) in visited:
            continue
        visited.add(id(node))
        if isinstance(node, Atom):
            seen.setdefault(node.name, None)
        else:
            stack.extend(reversed(children(node)))
    return tuple(seen)


def tree_size(node: Formula | Regex, memo: dict[int, tuple[object, int]] | None = None) -> int:
    """The number of nodes of ``node`` as a tree (a shared subtree counts each time it
    is used, as printing writes it), computed once per distinct node, iteratively.

    Args:
        node: the formula or regex.
        memo: kept between calls on trees that share subtrees (id -> (node, size)).
    """
    sizes = {} if memo is None else memo
    stack: list[tuple[Formula | Regex, bool]] = [(node, False)]
    while stack:
        item, expanded = stack.pop()
        if id(item) in sizes:
            continue
        kids = children(item)
        if expanded:
            sizes[id(item)] = (item, 1 + sum(sizes[id(k)][1] for k in kids))
        else:
            stack.append((item, True))
            stack.extend((k, False) for k in kids)
    return sizes[id(node)][1]


def is_propositional(formula: Formula) -> bool:
    """True iff ``formula`` uses no temporal operator, ``last`` or regex.

    Iterative, each shared subtree checked once (as :func:`atoms_of`)."""
    visited: set[int] = set()
    stack: list[Formula] = [formula]
    while stack:
        node = stack.pop()
        if id(node) in visited or isinstance(node, (Atom, Const, Name)):
            continue
        if isinstance(node, TEMPORAL):
            return False
        visited.add(id(node))
        stack.extend(children(node))  # type: ignore[arg-type]
    return True


# ----------------------------------------------------------------------------- printing

# Binding strength of each formula node (higher binds tighter).
_IFF, _IMPLIES, _OR, _AND, _BINARY, _UNARY, _ATOMIC = range(1, 8)
# Regex levels: union, concatenation, & of letters, postfix, ! of letters, base.
_R_UNION, _R_CAT, _R_AND, _R_POST, _R_NOT, _R_BASE = range(1, 7)

_BINARY_OPS = {Until: "U", Release: "R", WeakUntil: "W"}
_UNARY_OPS = {Next: "X", WeakNext: "WX", Eventually: "F", Always: "G"}


# The words of spec/task.lark that no bare name may be; an atom named otherwise than
# a bare name ("door open", "task") is printed in quotes.
RESERVED_WORDS = frozenset(
    [
        "atoms",
        "exclusive",
        "let",
        "task",
        "label",
        "ignore",
        "syntax",
        "true",
        "false",
        "last",
        "xor",
        "X",
        "F",
        "G",
        "U",
        "R",
        "W",
        "M",
        "N",
        "WX",
    ]
)
_BARE_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")


def _name_text(name: str) -> str:
    return name if _BARE_NAME.fullmatch(name) and name not in RESERVED_WORDS else f'"{name}"'


Printed = dict[int, tuple[Formula | Regex, tuple[str, int]]]
"""What :func:`to_string` printed, by node identity (each node kept alive with its text)."""


def to_string(node: Formula | Regex, *, memo: Printed | None = None) -> str:
    """Print a formula (or a regex, without braces) in the surface syntax, parseable again.

    Args:
        node: the formula or regex.
        memo: kept between calls on trees that share subtrees (the same objects), so
            that each shared subtree is printed once.

    >>> to_string(Until(Not(Atom("a")), And(Atom("b"), Eventually(Atom("c")))))
    '!a U (b & F c)'
    """
    if isinstance(node, Regex):
        return deep(lambda: _rx(node, memo)[0])  # as deep as the tree: spec.limits.MAX_NESTING
    return deep(lambda: _sub(node, memo)[0])


def _sub(node: Formula, memo: Printed | None) -> tuple[str, int]:
    """A subformula's text and binding strength, through ``memo`` where there is one."""
    if memo is None:
        return _fm(node, None)
    done = memo.get(id(node))
    if done is None:
        done = memo[id(node)] = (node, _fm(node, memo))
    return done[1]


def _wrap(pair: tuple[str, int], need: int) -> str:
    text, level = pair
    return text if level >= need else f"({text})"


@singledispatch
def _fm(node: object, memo: Printed | None) -> tuple[str, int]:
    raise TypeError(f"not a formula node: {node!r}")


@_fm.register
def _(node: Atom, memo: Printed | None) -> tuple[str, int]:
    return _name_text(node.name), _ATOMIC


@_fm.register
def _(node: Name, memo: Printed | None) -> tuple[str, int]:
    return node.name, _ATOMIC


@_fm.register
def _(node: Const, memo: Printed | None) -> tuple[str, int]:
    return ("true" if node.value else "false"), _ATOMIC


@_fm.register
def _(node: Last, memo: Printed | None) -> tuple[str, int]:
    return "last", _ATOMIC


@_fm.register
def _(node: Not, memo: Printed | None) -> tuple[str, int]:
    return "!" + _wrap(_sub(node.arg, memo), _UNARY), _UNARY


@_fm.register(Next)
@_fm.register(WeakNext)
@_fm.register(Eventually)
@_fm.register(Always)
def _(node: Next | WeakNext | Eventually | Always, memo: Printed | None) -> tuple[str, int]:
    return f"{_UNARY_OPS[type(node)]} {_wrap(_sub(node.arg, memo), _UNARY)}", _UNARY


@_fm.register(Until)
@_fm.register(Release)
@_fm.register(WeakUntil)
def _(node: Until | Release | WeakUntil, memo: Printed | None) -> tuple[str, int]:
    left = _wrap(_sub(node.left, memo), _UNARY)
    right = _wrap(_sub(node.right, memo), _BINARY)
    return f"{left} {_BINARY_OPS[type(node)]} {right}", _BINARY


def _operand(pair: tuple[str, int], need: int) -> str:
    """An operand of & | -> <->: U/R/W operands get parentheses too, for the reader."""
    return f"({pair[0]})" if pair[1] == _BINARY else _wrap(pair, need)


@_fm.register
def _(node: And, memo: Printed | None) -> tuple[str, int]:
    left, right = _sub(node.left, memo), _sub(node.right, memo)
    return f"{_operand(left, _AND)} & {_operand(right, _BINARY)}", _AND


@_fm.register
def _(node: Or, memo: Printed | None) -> tuple[str, int]:
    left, right = _sub(node.left, memo), _sub(node.right, memo)
    return f"{_operand(left, _OR)} | {_operand(right, _AND)}", _OR


@_fm.register
def _(node: Implies, memo: Printed | None) -> tuple[str, int]:
    left = _operand(_sub(node.left, memo), _OR)
    right = _operand(_sub(node.right, memo), _IMPLIES)
    return f"{left} -> {right}", _IMPLIES


@_fm.register
def _(node: Iff, memo: Printed | None) -> tuple[str, int]:
    left = _operand(_sub(node.left, memo), _IFF)
    right = _operand(_sub(node.right, memo), _IMPLIES)
    return f"{left} <-> {right}", _IFF


@_fm.register
def _(node: Match, memo: Printed | None) -> tuple[str, int]:
    return "{" + _rx(node.regex, memo)[0] + "}", _ATOMIC


def _letter(node: Formula) -> tuple[str, int]:
    """A propositional formula printed as a regex letter."""
    if isinstance(node, (Atom, Name, Const)):
        return _fm(node, None)[0], _R_BASE
    if isinstance(node, Not):
        return "!" + _wrap(_letter(node.arg), _R_NOT), _R_NOT
    if isinstance(node, And):
        left, right = _wrap(_letter(node.left), _R_AND), _wrap(_letter(node.right), _R_POST)
        return f"{left} & {right}", _R_AND
    if isinstance(node, Or):
        left, right = _wrap(_letter(node.left), _R_UNION), _wrap(_letter(node.right), _R_CAT)
        return f"{left} | {right}", _R_UNION
    # -> and <-> have no regex spelling: write them with ! & |.
    if isinstance(node, Implies):
        return _letter(Or(Not(node.left), node.right))
    if isinstance(node, Iff):
        return _letter(Or(And(node.left, node.right), And(Not(node.left), Not(node.right))))
    raise TypeError(f"not a propositional letter: {node!r}")


def _rx(node: Regex, memo: Printed | None = None) -> tuple[str, int]:
    """A regex's text and binding strength, through ``memo`` where there is one (the
    residuals of ``{r{1000}}`` share their suffixes: each is printed once)."""
    if memo is None:
        return _rx_node(node, None)
    done = memo.get(id(node))
    if done is None:
        done = memo[id(node)] = (node, _rx_node(node, memo))  # type: ignore[assignment]
    return done[1]


def _rx_node(node: Regex, memo: Printed | None) -> tuple[str, int]:
    if isinstance(node, Letter):
        return _letter(node.formula)
    if isinstance(node, Union):
        left, right = _wrap(_rx(node.left, memo), _R_UNION), _wrap(_rx(node.right, memo), _R_CAT)
        return f"{left} | {right}", _R_UNION
    if isinstance(node, Concat):
        left, right = _wrap(_rx(node.left, memo), _R_CAT), _wrap(_rx(node.right, memo), _R_AND)
        return f"{left} ; {right}", _R_CAT
    inner = _wrap(_rx(node.arg, memo), _R_POST)
    if isinstance(node, Star):
        return inner + "*", _R_POST
    if isinstance(node, Repeat):
        low, high = node.low, node.high
        if (low, high) == (1, None):
            return inner + "+", _R_POST
        if (low, high) == (0, 1):
            return inner + "?", _R_POST
        if high is None:
            return f"{inner}{{{low},}}", _R_POST
        if low == high:
            return f"{inner}{{{low}}}", _R_POST
        return f"{inner}{{{low},{high}}}", _R_POST
    raise TypeError(f"not a regex node: {node!r}")
