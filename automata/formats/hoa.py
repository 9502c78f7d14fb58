"""DFAs in HOA v1 (Spot, Owl).

HOA v1 (``to_hoa`` / ``from_hoa``). HOA describes ω-automata and has no
finite-word acceptance; tools disagree on how to carry a DFA in it. Spot's
own ``ltlf2dfa`` says it "does not really support any DFA output format" and
prints a DFA as a Büchi automaton over an extra ``alive`` proposition (its
``to_finite`` reads that back). We write by default the plain reading most
DFA tools use: ``acc-name: Buchi`` / ``Acceptance: 1 Inf(0)``, state-based
acceptance where set 0 marks the *final* states, read on finite words (a
trace is accepted iff its run ends in a state of set 0); ``to_hoa(dfa,
alive="alive")`` writes Spot's encoding instead (and the property
``todirl-alive``: the last AP is the alive proposition, so that ``from_hoa``
knows). Edges carry explicit labels over AP
indices (``[0&!1]``, ``[t]``). An exclusive alphabet is written as labels
that hold exactly on the edge's at-most-one letters (so the automaton is
deterministic for any tool) plus the property ``todirl-exclusive``, which
only todirl reads (HOA lets tools ignore properties they do not know; the
header ``todirl-exclusive: t`` is read as well);
a reader without it sees a DFA over all subsets of the atoms that rejects
any letter with two atoms — the same language. Those labels stay linear in
the atoms: two aliases, ``@atmost1`` (at most one AP holds; written once, as
a balanced split of the APs, n log n symbols) and ``@some`` (one AP holds),
and per edge ``@atmost1 & (3 | 7)`` or ``@atmost1 & !(0 | 2)`` and the like,
naming the fewer of the edge's atoms and the others. (Sums of products of the
letters would take n² symbols per state: a 1 000-atom DFA ran for minutes.)

``from_hoa`` accepts: one start state; state-based acceptance in set 0, or
transition-based marks (accepted iff the last edge is marked; states are then
split); state labels (conjoined with the edge labels); aliases (``@a``);
missing edges (an incomplete automaton rejects there: a sink is added). It
refuses, with the line: alternation, several start states, implicit labels,
other acceptance conditions, overlapping edge labels (non-determinism).

The text is parsed by the LALR grammar ``automata/formats/hoa.lark`` (HOA v1's
own grammar; Lark is loaded on the first read, not by ``import automata``), in
one pass: the parser's callbacks build the guards, edges and states as each
rule is reduced, and check each header as it is read. A syntax error names the
line and column, what the parser was reading (a header, a state, an edge, a
label) and what it found there, and shows the line with a caret.

Every reader validates everything before building the DFA and raises
:class:`~automata.errors.FormatError` naming what is wrong; it never returns
a half-built automaton.
"""

from __future__ import annotations

import re
from collections import deque
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextvars import ContextVar
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path
from typing import TYPE_CHECKING, Any

from automata._boolexpr import MAX_NESTING
from automata._deep import deep
from automata.dfa import DFA, show_letter
from automata.errors import FormatError
from automata.formats._common import ATOM_RULE, build, care_of, clip, is_atom_name
from automata.guards import FALSE, TRUE, Guard, conjunction, disjunction

if TYPE_CHECKING:
    import lark

__all__ = ["from_hoa", "to_hoa"]

_HOA_MAX_DIGITS = 18  # every integer of a HOA file fits in 64 bits
_HOA_SPARE_STATES = 1_000  # declared states beyond those the body defines or names


def _hoa_string(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _hoa_label(guard: Guard, index: Mapping[str, int]) -> str:
    """An exact label over AP indices: ``t``, ``f``, or a sum of products like ``0&!1 | 2``."""
    if guard.is_true:
        return "t"
    if guard.is_false:
        return "f"
    cover = sorted(guard.cover(), key=lambda c: [index[n] for n, _ in c])
    terms = []
    for cube in cover:
        lits = [
            ("" if pol else "!") + str(index[name])
            for name, pol in sorted(cube, key=lambda lit: index[lit[0]])
        ]
        terms.append("&".join(lits) if lits else "t")
    if len(terms) == 1:
        return terms[0]
    return " | ".join(t if "&" not in t else f"({t})" for t in terms)


def to_hoa(dfa: DFA, *, name: str | None = None, alive: str | None = None) -> str:
    """The DFA in HOA v1 (finite-word reading: set 0 marks the final states).

    Args:
        dfa: the automaton.
        name: the automaton's ``name:`` header (optional).
        alive: write instead Spot's encoding of a finite-word automaton as a
            Büchi automaton over one more proposition ``alive``: a trace
            ``w`` is accepted iff the ω-word ``w`` (with ``alive``) followed
            by ``!alive`` forever is (``spot.to_finite(aut, alive)`` turns it
            back into a DFA). States are those of the DFA plus one accepting
            sink reached on ``!alive`` from the final states.

    Returns:
        The HOA text; ``from_hoa`` reads it back to an equal DFA. Its size is
        linear in the atoms for exclusive alphabets (see the module docstring).

    Raises:
        ValueError: ``alive`` is one of the DFA's atoms, or not an atom name.
    """
    if alive is not None and (alive in dfa.atoms or not is_atom_name(alive)):
        raise ValueError(
            f"alive proposition {alive!r} must be a new atom name, not one of {list(dfa.atoms)}"
        )
    n, k = dfa.num_states, len(dfa.atoms)
    aliases, label = _labels(dfa)
    aps = (*dfa.atoms, alive) if alive is not None else dfa.atoms
    props = ["trans-labels", "explicit-labels", "state-acc", "deterministic"]
    if alive is not None:
        props.append("todirl-alive")
    if dfa.exclusive:
        props.append("todirl-exclusive")
    elif alive is None:
        props.append("complete")
    lines = ["HOA: v1"]
    if name is not None:
        lines.append(f"name: {_hoa_string(name)}")
    lines += [
        'tool: "todirl"',
        f"States: {n if alive is None else n + 1}",
        f"Start: {dfa.initial}",
        f"AP: {len(aps)}" + "".join(" " + _hoa_string(a) for a in aps),
        *aliases,
        "acc-name: Buchi",
        "Acceptance: 1 Inf(0)",
        "properties: " + " ".join(props),
        "--BODY--",
    ]
    for q in range(n):
        head = f"State: {q}"
        if dfa.descriptions is not None:
            head += " " + _hoa_string(dfa.descriptions[q])
        if alive is None and q in dfa.accepting:
            head += " {0}"
        lines.append(head)
        for guard, target in dfa.edges[q]:
            text = label(guard)
            if alive is not None:  # Spot's encoding: every letter of the trace has alive
                text = str(k) if text == "t" else f"({text}) & {k}"
            lines.append(f"[{text}] {target}")
        if alive is not None and q in dfa.accepting:
            lines.append(f"[!{k}] {n}")
    if alive is not None:
        lines.append(f'State: {n} "end of the trace" {{0}}')
        lines.append(f"[!{k}] {n}")
    lines.append("--END--")
    return "\n".join(lines) + "\n"


def _labels(dfa: DFA) -> tuple[list[str], Callable[[Guard], str]]:
    """The ``Alias:`` headers and the edge-label writer of ``dfa``: sums of products
    for a full alphabet, and for an exclusive one the aliases and edge labels of the
    module docstring, whose size is linear in the atoms."""
    index = {a: i for i, a in enumerate(dfa.atoms)}
    if not dfa.exclusive:
        return [], lambda guard: _hoa_label(guard, index)
    if len(dfa.atoms) <= 1:  # every assignment is a letter: nothing to exclude
        return [], lambda guard: _hoa_label(guard & dfa.care, index)
    every = list(range(len(dfa.atoms)))
    aliases = [f"Alias: @atmost1 {_at_most_one(every)}", f"Alias: @some {_any(every)}"]

    def label(guard: Guard) -> str:
        singles, none = _exclusive_letters(guard, dfa.atoms)
        inside = sorted(index[a] for a in singles)
        outside = sorted(set(every).difference(inside))
        if not outside:  # every letter but perhaps the empty one
            return "@atmost1" if none else "@atmost1 & @some"
        if len(outside) <= len(inside) or not inside:  # name the atoms the edge excludes
            return "@atmost1 & " + ("" if none else "@some & ") + f"!{_any(outside)}"
        return "@atmost1 & " + _any([*(["!@some"] if none else []), *map(str, inside)])

    return aliases, label


def _exclusive_letters(guard: Guard, atoms: tuple[str, ...]) -> tuple[set[str], bool]:
    """The atoms ``p`` such that the letter ``{p}`` satisfies ``guard``, and whether the
    empty letter does. An atom outside the guard's support reads like the empty
    letter, so only the support is tried one by one."""
    none = guard.evaluate(frozenset())
    support = guard.support
    singles = {p for p in support if guard.evaluate(frozenset((p,)))}
    if none:
        singles.update(a for a in atoms if a not in support)
    return singles, none


def _any(terms: Sequence[int | str]) -> str:
    """``(0 | 3 | 7)``: one of them holds (in parentheses when more than one)."""
    text = " | ".join(map(str, terms))
    return text if len(terms) == 1 else f"({text})"


def _at_most_one(indices: Sequence[int]) -> str:
    """At most one of the APs holds, split in halves: none of the low half and at
    most one of the high, or the other way round (n log n symbols; the pairwise form
    would be n²). Every part says "at most one of these, none of those", whose BDD
    is linear in any variable order, so a reader builds it in n log n steps."""
    if len(indices) <= 1:
        return "t"
    if len(indices) == 2:
        return f"!({indices[0]} & {indices[1]})"
    half = len(indices) // 2
    low, high = indices[:half], indices[half:]

    def none_and_one(none: Sequence[int], one: Sequence[int]) -> str:
        rest = _at_most_one(one)
        if rest == "t":
            return f"!{_any(none)}"
        return f"!{_any(none)} & " + (f"({rest})" if " | " in rest else rest)

    return f"({none_and_one(low, high)}) | ({none_and_one(high, low)})"


# ----------------------------------------------------------------------------- reading

_GRAMMAR = Path(__file__).with_name("hoa.lark")


@cache
def _parser() -> lark.Lark:
    """The LALR parser of ``hoa.lark``, built on the first read (``import automata``
    does not load Lark) and once per process. Its callbacks (:class:`_Build`) turn each
    rule into guards, edges and states as it is reduced: no parse tree is built."""
    import lark

    return lark.Lark(
        _GRAMMAR.read_text(encoding="utf-8"),
        parser="lalr",
        lexer="contextual",
        transformer=_Build(),
        postlex=_Nesting(),
        maybe_placeholders=False,
        cache=True,  # LALR tables cached in the temp dir: not rebuilt in every process
    )


class _Misread(Exception):
    """A mistake found while parsing, at ``token``; :func:`_from_hoa` names the file."""

    def __init__(self, message: str, token: lark.Token) -> None:
        super().__init__(message)
        self.message = message
        self.token = token


@dataclass(slots=True)
class _HoaEdge:
    label: Guard
    target: int
    marked: bool
    line: int


@dataclass(slots=True)
class _HoaState:
    line: int
    name: str | None = None
    marked: bool = False
    label: Guard = TRUE
    edges: list[_HoaEdge] = field(default_factory=list)


@dataclass(slots=True)
class _Reading:
    """What the parser's callbacks have read of one file so far, in the file's order."""

    aps: list[str] = field(default_factory=list)
    atoms: list[Guard] = field(default_factory=list)  # indexed like aps
    aliases: dict[str, Guard] = field(default_factory=dict)
    first_line: int = 1
    declared: int | None = None  # States:
    start: tuple[int, lark.Token] | None = None
    acceptance: bool = False
    exclusive: bool = False
    alive: str | None = None  # the todirl-alive: header
    alive_last: bool = False  # the todirl-alive property
    states: dict[int, _HoaState] = field(default_factory=dict)


_READING: ContextVar[_Reading] = ContextVar("_READING")


def _line(tok: lark.Token) -> int:
    """A token's line (every token Lark reads from the text has one)."""
    return tok.line or 1


def _integer(tok: lark.Token, what: str) -> int:
    """An INT token's value; more than ``_HOA_MAX_DIGITS`` digits is refused (no HOA
    count or number is that large, and Python refuses 4 300 digits)."""
    if len(tok) > _HOA_MAX_DIGITS:
        raise _Misread(f"{what} {tok[:12]}... has {len(tok)} digits", tok)
    return int(tok)


def _unquote(s: str) -> str:
    return re.sub(r"\\(.)", r"\1", s[1:-1])


def _unknown_header(name: str) -> str | None:
    """The error for a header named ``name`` that is not read, if HOA requires it to be
    understood (its name starts with an upper-case letter); None if it may be ignored."""
    if name[0].isupper() and name != "HOA":
        return (
            f"unknown header {name!r} (header names starting with an upper-case letter "
            "must be understood)"
        )
    return None


class _Build:
    """The callbacks of ``hoa.lark``'s rules, by name: each gets the rule's children
    (its kept tokens and what the callbacks of its sub-rules returned). Headers are
    recorded in the :class:`_Reading` of the file being parsed (``_READING``) and
    checked as they are read; labels become guards over the APs read so far."""

    # ---- header
    def version(self, children: list[lark.Token]) -> None:
        (tok,) = children
        if tok != "v1":
            raise _Misread(f"only HOA version v1 is supported, got {str(tok)!r}", tok)
        _READING.get().first_line = _line(tok)

    def header(self, children: list[Any]) -> None:
        body, reading = children[-1], _READING.get()
        if not reading.acceptance:
            raise _Misread("missing 'Acceptance:' header (write 'Acceptance: 1 Inf(0)')", body)
        if reading.start is None:
            raise _Misread("missing 'Start:' header", body)

    def states(self, children: list[lark.Token]) -> None:
        _READING.get().declared = _integer(children[0], "the number of states")

    def start_state(self, children: list[list[lark.Token]]) -> None:
        (targets,) = children
        if len(targets) > 1:
            raise _Misread(
                "'Start:' must name one state (a DFA has one initial state, no conjunctions)",
                targets[1],
            )
        reading = _READING.get()
        if reading.start is not None:
            raise _Misread("several 'Start:' headers: a DFA has one initial state", targets[0])
        reading.start = (_integer(targets[0], "the start state"), targets[0])

    def aps(self, children: list[lark.Token]) -> None:
        count_tok, *names = children
        count = _integer(count_tok, "the number of propositions")
        if len(names) != count:
            raise _Misread(
                f"'AP:' announces {count} propositions but lists {len(names)}", count_tok
            )
        aps = [_unquote(tok) for tok in names]
        for ap, tok in zip(aps, names, strict=True):
            if not is_atom_name(ap):
                raise _Misread(f"AP name {ap!r} is not an atom name ({ATOM_RULE})", tok)
        if len(set(aps)) != len(aps):
            raise _Misread("'AP:' lists a proposition twice", count_tok)
        reading = _READING.get()
        reading.aps = aps
        reading.atoms = [Guard.atom(ap) for ap in aps]

    def alias(self, children: list[Any]) -> None:
        name, guard = children
        _READING.get().aliases[str(name)] = guard

    def acceptance(self, children: list[Any]) -> None:
        count, condition = children
        _READING.get().acceptance = True
        got = f"{count} {condition}"
        if got != "1 Inf(0)":
            raise _Misread(
                f"unsupported acceptance {clip(got)!r}: a finite-word DFA is written "
                "'Acceptance: 1 Inf(0)' (set 0 marks final states)",
                count,
            )

    def other_header(self, children: list[lark.Token]) -> None:
        head, *values = children
        name, reading = head[:-1], _READING.get()
        if name == "todirl-alive":
            if len(values) != 1 or values[0].type != "STRING":
                raise _Misread("'todirl-alive:' takes one quoted proposition name", head)
            reading.alive = _unquote(values[0])
        elif name == "todirl-exclusive":
            if len(values) != 1 or values[0] not in ("t", "f"):
                raise _Misread("'todirl-exclusive:' takes t or f", head)
            reading.exclusive = values[0] == "t"
        elif name == "properties":
            props = set(values)
            reading.exclusive = reading.exclusive or "todirl-exclusive" in props
            reading.alive_last = reading.alive_last or "todirl-alive" in props
            if "implicit-labels" in props:
                raise _Misread("implicit labels are not supported; write explicit [labels]", head)
        elif (unknown := _unknown_header(name)) is not None:
            raise _Misread(unknown, head)
        # other lowercase headers (name, tool, acc-name, ...) are ignored, as HOA allows

    # ---- acceptance conditions, written back as text: only "1 Inf(0)" is read
    def acc_set(self, children: list[lark.Token]) -> str:
        return f"{children[0]}({children[1]})"

    def acc_set_negated(self, children: list[lark.Token]) -> str:
        return f"{children[0]}(!{children[1]})"

    def acc_and(self, children: list[str]) -> str:
        return " & ".join(children)

    def acc_or(self, children: list[str]) -> str:
        return " | ".join(children)

    def acc_group(self, children: list[str]) -> str:
        return f"({children[0]})"

    def acc_true(self, children: list[lark.Token]) -> str:
        return "t"

    def acc_false(self, children: list[lark.Token]) -> str:
        return "f"

    # ---- labels
    def ap_index(self, children: list[lark.Token]) -> Guard:
        (tok,) = children
        atoms = _READING.get().atoms
        if len(tok) > _HOA_MAX_DIGITS or int(tok) >= len(atoms):
            raise _Misread(
                f"bad label: AP index {clip(tok, 20)} out of range (AP: {len(atoms)} propositions)",
                tok,
            )
        return atoms[int(tok)]

    def alias_ref(self, children: list[lark.Token]) -> Guard:
        (tok,) = children
        guard = _READING.get().aliases.get(tok)
        if guard is None:
            raise _Misread(f"bad label: unknown alias {tok}", tok)
        return guard

    def label_true(self, children: list[lark.Token]) -> Guard:
        return TRUE

    def label_false(self, children: list[lark.Token]) -> Guard:
        return FALSE

    def label_neg(self, children: list[Guard]) -> Guard:
        return ~children[0]

    def label_and(self, children: list[Guard]) -> Guard:
        return conjunction(children)

    def label_or(self, children: list[Guard]) -> Guard:
        return disjunction(children)

    # ---- body
    def state_conj(self, children: list[lark.Token]) -> list[lark.Token]:
        return children

    def acc_sig(self, children: list[lark.Token]) -> bool:
        """Whether set 0 is listed (``{0}``; ``{}`` lists none)."""
        for tok in children:
            if _integer(tok, "an acceptance set") != 0:
                raise _Misread(
                    f"acceptance set {int(tok)} does not exist (Acceptance: 1 Inf(0) has only "
                    "set 0)",
                    tok,
                )
        return bool(children)

    def edge(self, children: list[Any]) -> _HoaEdge:
        label: Guard | None = None
        marked = False
        targets: list[lark.Token] = []
        for child in children:
            if isinstance(child, Guard):
                label = child
            elif isinstance(child, list):
                targets = child
            else:
                marked = child
        if label is None:
            raise _Misread("implicit labels are not supported; write explicit [labels]", targets[0])
        if len(targets) > 1:
            raise _Misread(
                "alternating automata (conjunctions of targets) are not DFAs", targets[1]
            )
        target = _integer(targets[0], "an edge target")
        return _HoaEdge(label, target, marked, _line(targets[0]))

    def state(self, children: list[Any]) -> None:
        rest = iter(children)
        label, number = TRUE, next(rest)
        if isinstance(number, Guard):  # State: [label] n
            label, number = number, next(rest)
        q = _integer(number, "a state number")
        reading = _READING.get()
        if q in reading.states:
            raise _Misread(f"state {q} is defined twice", number)
        state = _HoaState(line=_line(number), label=label)
        for child in rest:
            if isinstance(child, _HoaEdge):
                if label is not TRUE:  # a state label holds on every edge
                    child.label = child.label & label
                state.edges.append(child)
            elif isinstance(child, bool):
                state.marked = child
            else:
                state.name = _unquote(child)
        reading.states[q] = state


class _Nesting:
    """A Lark post-lexer that refuses labels nested deeper than ``MAX_NESTING``, as the
    JSON guards are (the ``!`` and ``(`` whose operand is not complete yet), before the
    parser's stack holds them all."""

    always_accept: tuple[str, ...] = ()

    def process(self, stream: Iterator[lark.Token]) -> Iterator[lark.Token]:
        open_: list[str] = []  # the '!' and '(' whose operand is not complete, innermost last
        for tok in stream:
            kind = tok.type
            if kind == "_BANG" or kind == "_LPAR":
                open_.append(kind)
                if len(open_) > MAX_NESTING:
                    raise _Misread(
                        f"bad label: nested too deeply: more than {MAX_NESTING} '!' and '(' "
                        "inside one another",
                        tok,
                    )
            elif open_ and kind != "_AMP" and kind != "_BAR":
                if kind == "_RPAR":
                    if open_[-1] == "_LPAR":
                        open_.pop()
                elif kind not in _ATOMS:  # the formula ended (a syntax error follows)
                    open_.clear()
                while open_ and open_[-1] == "_BANG":  # an operand completes the '!' before it
                    open_.pop()
            yield tok


_ATOMS = frozenset(["INT", "ANAME", "TRUE", "FALSE"])

# ----------------------------------------------------------------------------- syntax errors

# The tokens that start a header item (or the body), ...
_KEYWORDS = frozenset(
    ["_HOA", "_STATES", "_START", "_AP", "_ALIAS", "_ACCEPTANCE", "HEADERNAME", "BODY"]
)
# ... and those that open (or, _RSQB and _RBRACE, just closed) a construct: the innermost
# on the parser's stack says what the parser was reading when it stopped.
_ANCHORS = _KEYWORDS | {"_STATE", "_LSQB", "_RSQB", "_LBRACE", "_RBRACE", "_END"}
# What a header's values may be made of; any other token ends the header (for the
# words of the error: "expected a header item" rather than "'AP:' names must be ...").
_VALUES = frozenset(
    ["INT", "STRING", "IDENTIFIER", "TRUE", "FALSE", "ANAME", "_AMP", "_BAR", "_BANG", "_LPAR"]
) | {"_RPAR", "_LBRACE", "_RBRACE", "_LSQB", "_RSQB"}
# The tokens a label cannot run into: a label that reaches one before ']' is not closed.
_UNCLOSING = _KEYWORDS | {"_STATE", "_END", "_LSQB"}
_HEADER_WORDS = {
    "_STATES": "'States:' takes one integer",
    "_START": "'Start:' must name one state (a DFA has one initial state, no conjunctions)",
    "_ACCEPTANCE": "unsupported acceptance: a finite-word DFA is written 'Acceptance: 1 Inf(0)' "
    "(set 0 marks final states)",
}


def _located(
    message: str, line: int | None, column: int | None, *, text: str, file: str | None
) -> FormatError:
    """The error of ``file`` at ``line`` (and ``column``, drawn under the line)."""
    source = None
    if line is not None and column is not None:
        start = 0
        for _ in range(line - 1):
            start = text.index("\n", start) + 1
        end = text.find("\n", start)
        source = text[start : end if end >= 0 else len(text)]
    return FormatError(f"HOA: {message}", file=file, line=line, column=column, source_line=source)


def _syntax_error(err: lark.exceptions.UnexpectedInput, text: str) -> tuple[str, int, int | None]:
    """What a Lark syntax error means, in words, with its line and column (none at the
    end of the text). The words follow from the innermost construct open on the
    parser's stack (a header item, a state, an edge, a label, an acceptance signature)
    and the token found there."""
    import lark

    if not isinstance(err, lark.exceptions.UnexpectedToken):  # no token matches here
        pos = err.pos_in_stream or 0
        if text.startswith("--ABORT--", pos):
            return "the automaton was aborted (--ABORT--)", err.line, err.column
        snippet = text[pos : pos + 10].split("\n")[0]
        return f"unexpected text {snippet!r}", err.line, err.column
    token, stack = err.token, err.state.value_stack
    at_end = token.type == "$END"
    found = "the end" if at_end else repr(clip(str(token), 20))
    line, column = token.line, None if at_end else token.column
    at = len(stack) - 1
    while at >= 0 and not (isinstance(stack[at], lark.Token) and stack[at].type in _ANCHORS):
        at -= 1
    if at < 0:
        return "a HOA file starts with 'HOA: v1'", line, column
    anchor = stack[at]
    if anchor.type == "HEADERNAME" and (unknown := _unknown_header(anchor[:-1])) is not None:
        return unknown, anchor.line, anchor.column
    if anchor.type in _KEYWORDS and anchor.type != "BODY":
        message = _header_words(err, stack, at, found)
        if message is None:  # the item is complete: what follows starts no other
            return f"expected a header item or --BODY--, found {found}", line, column
        if token.type not in _VALUES:  # the item ended early: point at the item
            line, column = anchor.line, anchor.column
        return message, line, column
    if anchor.type == "_LSQB" and not _closed(text, anchor):
        return "a label '[' is not closed by ']'", anchor.line, anchor.column
    return _body_words(err, stack, at, found), line, column


def _header_words(
    err: lark.exceptions.UnexpectedToken, stack: list[Any], at: int, found: str
) -> str | None:
    """The words for an error inside the header item that ``stack[at]`` starts; None when
    that item is complete and the token found cannot continue it."""
    anchor, top = stack[at], stack[-1]
    kind = anchor.type
    if kind == "_HOA":
        return f"only HOA version v1 is supported, got {found}" if top is anchor else None
    if "BODY" in err.expected and err.token.type not in _VALUES:
        return None
    if kind == "_ALIAS":
        if at >= len(stack) - 2:  # no @name, or nothing after it
            return f"'Alias:' takes @name and a label expression; found {found}"
        return _label_words(err, stack, at, found, "or the next header")
    if kind == "_AP" and top is anchor:
        return f"'AP:' takes a count and that many quoted names; found {found}"
    if kind == "_AP":
        return f"'AP:' names must be quoted strings; found {found}"
    if kind == "HEADERNAME":
        return f"header {str(anchor)!r} takes integers, strings, identifiers, t or f; found {found}"
    return f"{_HEADER_WORDS[kind]}; found {found}"


def _body_words(err: lark.exceptions.UnexpectedToken, stack: list[Any], at: int, found: str) -> str:
    """The words for an error in the body, inside what ``stack[at]`` opens or closes."""
    import lark

    anchor, top = stack[at], stack[-1]
    kind = anchor.type
    if kind == "_LSQB":
        return _label_words(err, stack, at, found, "or ']'")
    if kind == "_END":
        return "only one automaton per file is read; found more after --END--"
    if kind == "_LBRACE":
        return f"expected an acceptance set (an integer), found {found}"
    if kind == "_RSQB":  # a label was read: a number must follow
        bracket = max(
            i for i in range(at) if isinstance(stack[i], lark.Token) and stack[i].type == "_LSQB"
        )
        if isinstance(stack[bracket - 1], lark.Token) and stack[bracket - 1].type == "_STATE":
            return f"expected a state number (an integer), found {found}"
        return f"expected an edge target (an integer), found {found}"
    if kind == "_STATE" and not any(
        isinstance(v, lark.Token) and v.type == "INT" for v in stack[at + 1 :]
    ):
        return f"expected a state number (an integer), found {found}"
    if err.token.type == "$END":
        return "missing --END--"
    if kind == "BODY":
        return f"expected 'State:', found {found}"
    if isinstance(top, lark.Token) and top.type == "_AMP":
        return "alternating automata (conjunctions of targets) are not DFAs"
    return f"expected an edge '[label] target' or 'State:', found {found}"


def _label_words(
    err: lark.exceptions.UnexpectedToken, stack: list[Any], at: int, found: str, end: str
) -> str:
    """The words for a label (or alias) opened at ``stack[at]`` that stops parsing at
    ``err.token``; ``end`` says what may close it."""
    import lark

    top = stack[-1]
    if "INT" in err.expected:  # an operand was due
        return f"bad label: expected a formula after {str(top)!r}, found {found}"
    inside = [v for v in stack[at + 1 :] if isinstance(v, lark.Token)]
    opened = [v for v in inside if v.type == "_LPAR"]
    closed = sum(v.type == "_RPAR" for v in inside)  # a ')' not reduced yet: only on top
    if len(opened) > closed:
        paren = opened[len(opened) - closed - 1]
        return f"bad label: missing ')' to close the '(' at column {paren.column}, found {found}"
    if err.token.type == "_RPAR":
        return "bad label: unbalanced ')': there is no '(' to close"
    return f"bad label: expected '&', '|' {end} after a complete formula, found {found}"


def _closed(text: str, bracket: lark.Token) -> bool:
    """Whether the label opened by ``bracket`` ends with ']' before anything that cannot
    be inside a label (a header, ``State:``, ``--END--``, another '[', the end)."""
    import lark

    try:
        for tok in _parser().lex(text[bracket.end_pos :]):
            if tok.type == "_RSQB":
                return True
            if tok.type in _UNCLOSING:
                return False
    except (lark.exceptions.UnexpectedInput, _Misread):  # the first stray text ends it
        return True
    return False


def from_hoa(text: str, *, file: str | None = None, alive: str | None = None) -> DFA:
    """Read a deterministic finite-word automaton from HOA v1 text.

    Args:
        text: the HOA document (one automaton).
        file: the file name, for error messages.
        alive: read Spot's finite-word encoding (see :func:`to_hoa`) with this
            proposition; when not given, the last AP if the ``todirl-alive``
            property is listed (or the AP a ``todirl-alive: "name"`` header names).
            A state is final iff an edge allowing ``!alive`` leads from it to an
            accepting state that only ``!alive`` edges leave; those end states
            are dropped.

    Returns:
        The DFA. Our own output reads back exactly (same numbering); other
        inputs may gain a sink state (incomplete automata) or be re-numbered
        (transition-based acceptance, an accepting start state).

    Raises:
        FormatError: anything not a valid HOA DFA, with the line.
    """
    return deep(_from_hoa, text, file, alive)  # BDD operations recurse once per atom


def _from_hoa(text: str, file: str | None, alive: str | None) -> DFA:
    import lark

    reading = _Reading()
    context = _READING.set(reading)
    try:
        _parser().parse(text)
    except _Misread as err:
        where = err.token.line, err.token.column
        raise _located(err.message, *where, text=text, file=file) from None
    except lark.exceptions.UnexpectedInput as err:
        raise _located(*_syntax_error(err, text), text=text, file=file) from None
    finally:
        _READING.reset(context)
    hoa_states, aps = reading.states, reading.aps
    assert reading.start is not None  # the header's callback refuses a file without one
    start, start_tok = reading.start
    n = reading.declared
    if n is None:
        n = max([*hoa_states, start], default=-1) + 1
    # the declared count (or the largest number) is trusted only as far as the body
    # goes: every state is built, so States: 10^8 in a short file would take minutes
    named = len(hoa_states) + sum(len(st.edges) for st in hoa_states.values()) + 1
    if n > named + _HOA_SPARE_STATES:
        raise FormatError(
            f"HOA: {n} states (States:, or the largest state number + 1), but the body "
            f"defines and names at most {named}; number the states from 0 without large gaps",
            file=file,
            line=reading.first_line,
        )
    if alive is None:
        alive = reading.alive
    if alive is None and reading.alive_last and aps:
        alive = aps[-1]
    if alive is not None and alive not in aps:
        raise FormatError(
            f"HOA: the alive proposition {alive!r} is not among the APs {aps}",
            file=file,
            line=reading.first_line,
        )
    exclusive = reading.exclusive
    atoms = tuple(a for a in aps if a != alive)
    care = care_of(atoms, exclusive)
    if not 0 <= start < n:
        raise _located(
            f"Start: state {start} is out of range (States: {n})",
            start_tok.line,
            start_tok.column,
            text=text,
            file=file,
        )
    for q, st in hoa_states.items():
        if not 0 <= q < n:
            raise FormatError(
                f"HOA: state {q} is out of range (States: {n})", file=file, line=st.line
            )
        for e in st.edges:
            if not 0 <= e.target < n:
                raise FormatError(
                    f"HOA: edge target {e.target} is out of range (States: {n})",
                    file=file,
                    line=e.line,
                )
    if alive is not None:
        hoa_states, start, n = _strip_alive(hoa_states, start, n, alive, file)
    # Merge parallel edges, check determinism; missing states have no edges.
    rows: list[list[tuple[Guard, int, bool]]] = []
    need_sink = False
    for q in range(n):
        st = hoa_states.get(q, _HoaState(line=0))
        merged: dict[tuple[int, bool], Guard] = {}
        covered = FALSE
        for e in st.edges:
            g = e.label & care
            overlap = g & covered
            if not overlap.is_false:
                raise FormatError(
                    f"HOA: state {q} is not deterministic: this edge overlaps an "
                    f"earlier one on letter {show_letter(overlap.pick(atoms))}",
                    file=file,
                    line=e.line,
                )
            covered = covered | g
            if not g.is_false:
                pair = (e.target, e.marked)
                merged[pair] = merged.get(pair, FALSE) | g
        if not (care & ~covered).is_false:
            need_sink = True
        rows.append([(g, t, m) for (t, m), g in merged.items()])
    marked_state = [hoa_states[q].marked if q in hoa_states else False for q in range(n)]
    names = [hoa_states[q].name if q in hoa_states else None for q in range(n)]
    any_edge_mark = any(m for row in rows for _, _, m in row)

    if not any_edge_mark and not marked_state[start]:
        # Direct reading, numbering kept (our own output takes this path).
        sink = n
        edges = []
        for q in range(n):
            row = [(g, t) for g, t, _ in rows[q]]
            missing = care & ~disjunction(g for g, _ in row)
            if not missing.is_false:
                row.append((missing, sink))
            edges.append(tuple(row))
        accepting = frozenset(q for q in range(n) if marked_state[q])
        descriptions: list[str] = [name or "" for name in names]
        if need_sink:
            edges.append(((care, sink),))
            descriptions.append("")
        has_names = any(name is not None for name in names)
        return build(
            atoms,
            exclusive,
            tuple(edges),
            accepting,
            start,
            tuple(descriptions) if has_names else None,
            file,
        )

    # General reading: a state is (q, accepted-on-arrival); the start is fresh.
    key_start: tuple[int | None, bool] = (start, False)
    index: dict[tuple[int | None, bool], int] = {key_start: 0}
    order = [key_start]
    queue: deque[tuple[int | None, bool]] = deque([key_start])
    out_rows: list[tuple[tuple[Guard, int], ...]] = []
    while queue:
        here, _ = queue.popleft()
        succ: dict[tuple[int | None, bool], Guard] = {}
        if here is None:
            succ[(None, False)] = care
        else:
            covered = FALSE
            for g, t, m in rows[here]:
                key: tuple[int | None, bool] = (t, m or marked_state[t])
                succ[key] = succ.get(key, FALSE) | g
                covered = covered | g
            missing = care & ~covered
            if not missing.is_false:
                succ[(None, False)] = succ.get((None, False), FALSE) | missing
        row = []
        for key, g in succ.items():
            if key not in index:
                index[key] = len(order)
                order.append(key)
                queue.append(key)
            row.append((g, index[key]))
        out_rows.append(tuple(row))
    accepting = frozenset(i for i, (q, acc) in enumerate(order) if acc and i != 0)
    return build(atoms, exclusive, tuple(out_rows), accepting, 0, None, file)


def _strip_alive(
    states: dict[int, _HoaState], start: int, n: int, alive: str, file: str | None
) -> tuple[dict[int, _HoaState], int, int]:
    """Spot's finite-word encoding -> a state-marked automaton over the other atoms."""
    on, off = {alive: True}, {alive: False}

    def is_end(t: int) -> bool:
        st = states.get(t)
        if st is None or not st.edges:
            return False
        only_dead = all((e.label & st.label).restrict(on).is_false for e in st.edges)
        return only_dead and (st.marked or any(e.marked for e in st.edges))

    ends = {t for t in range(n) if is_end(t)}
    if start in ends:
        raise FormatError(
            "HOA: the start state is an end state (only !alive leaves it)",
            file=file,
            line=states[start].line,
        )
    keep = [q for q in range(n) if q not in ends]
    number = {q: i for i, q in enumerate(keep)}
    result: dict[int, _HoaState] = {}
    for q in keep:
        st = states.get(q, _HoaState(line=0))
        new = _HoaState(line=st.line, name=st.name, marked=False)
        for e in st.edges:
            label = e.label & st.label
            if not label.restrict(off).is_false and e.target in ends:
                new.marked = True
            live = label.restrict(on)
            if not live.is_false and e.target not in ends:
                new.edges.append(_HoaEdge(live, number[e.target], False, e.line))
        result[number[q]] = new
    return result, number[start], len(keep)
