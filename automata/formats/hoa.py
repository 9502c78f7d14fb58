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

Every reader validates everything before building the DFA and raises
:class:`~automata.errors.FormatError` naming what is wrong; it never returns
a half-built automaton.
"""

from __future__ import annotations

import re
from collections import deque
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from automata._boolexpr import ExprError, Token, parse
from automata._deep import deep
from automata.dfa import DFA, show_letter
from automata.errors import FormatError
from automata.formats._common import ATOM_RULE, build, care_of, clip, is_atom_name
from automata.guards import FALSE, TRUE, Guard, disjunction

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


_HOA_TOKEN = re.compile(
    r"""(?P<ws>[ \t\r\f\v]+)|(?P<nl>\n)|(?P<comment>/\*.*?\*/)
    |(?P<string>"(?:[^"\\]|\\.)*")
    |(?P<body>--BODY--)|(?P<end>--END--)|(?P<abort>--ABORT--)
    |(?P<header>[A-Za-z_][0-9A-Za-z_\-]*:)
    |(?P<ident>[A-Za-z_][0-9A-Za-z_\-]*)
    |(?P<alias>@[0-9A-Za-z_\-]+)
    |(?P<int>\d+)
    |(?P<punct>[\[\]{}()!&|])""",
    re.VERBOSE | re.DOTALL,
)


@dataclass(frozen=True, slots=True)
class _Tok:
    kind: str
    text: str
    line: int


def _hoa_tokens(text: str, file: str | None) -> list[_Tok]:
    tokens: list[_Tok] = []
    pos, line = 0, 1
    while pos < len(text):
        m = _HOA_TOKEN.match(text, pos)
        if m is None:
            snippet = text[pos : pos + 10].split("\n")[0]
            raise FormatError(f"HOA: unexpected text {snippet!r}", file=file, line=line)
        kind = m.lastgroup or ""
        value = m.group(0)
        if kind not in ("ws", "nl", "comment"):
            tokens.append(_Tok(kind, value, line))
        line += value.count("\n")
        pos = m.end()
    tokens.append(_Tok("eof", "", tokens[-1].line if tokens else 1))
    return tokens


def _unquote(s: str) -> str:
    return re.sub(r"\\(.)", r"\1", s[1:-1])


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


class _HoaReader:
    """Recursive-descent reader of one HOA v1 automaton (see the module docstring)."""

    def __init__(self, text: str, file: str | None) -> None:
        self.tokens = _hoa_tokens(text, file)
        self.pos = 0
        self.file = file
        self.aps: list[str] = []
        self.aliases: dict[str, Guard] = {}

    # ---- token helpers
    def peek(self) -> _Tok:
        return self.tokens[self.pos]

    def next(self) -> _Tok:
        tok = self.tokens[self.pos]
        self.pos += 1
        return tok

    def error(self, message: str, tok: _Tok | None = None) -> FormatError:
        tok = tok or self.peek()
        return FormatError(f"HOA: {message}", file=self.file, line=tok.line)

    def expect_int(self, what: str) -> tuple[int, _Tok]:
        tok = self.next()
        if tok.kind != "int":
            raise self.error(f"expected {what} (an integer), found {tok.text or 'the end'!r}", tok)
        return self.integer(tok, what), tok

    def integer(self, tok: _Tok, what: str) -> int:
        """An integer token's value; more than ``_HOA_MAX_DIGITS`` digits is refused
        (no HOA count or number is that large, and Python refuses 4 300 digits)."""
        if len(tok.text) > _HOA_MAX_DIGITS:
            raise self.error(f"{what} {tok.text[:12]}... has {len(tok.text)} digits", tok)
        return int(tok.text)

    # ---- labels
    def label(self) -> Guard:
        """Parse ``[ ... ]`` (the '[' already consumed) into a guard over the APs."""
        start = self.peek()
        parts: list[_Tok] = []
        while self.peek().text != "]":
            tok = self.next()
            if tok.kind in ("eof", "body", "end", "header") or tok.text == "[":
                raise self.error("a label '[' is not closed by ']'", start)
            parts.append(tok)
        self.next()
        text = " ".join(t.text for t in parts)

        def resolve(tok: Token) -> Guard:
            if tok.kind == "name" and tok.text == "t":
                return TRUE
            if tok.kind == "name" and tok.text == "f":
                return FALSE
            if tok.kind == "int":
                i = int(tok.text) if len(tok.text) <= _HOA_MAX_DIGITS else len(self.aps)
                if i >= len(self.aps):
                    raise ExprError(
                        f"AP index {i} out of range (AP: {len(self.aps)} propositions)", tok.column
                    )
                return Guard.atom(self.aps[i])
            if tok.kind == "alias":
                if tok.text not in self.aliases:
                    raise ExprError(f"unknown alias {tok.text}", tok.column)
                return self.aliases[tok.text]
            raise ExprError(f"unexpected {tok.text!r} in a label", tok.column)

        try:
            return parse(text, resolve)
        except ExprError as err:
            raise self.error(f"bad label [{clip(text)}]: {err.message}", start) from None

    def acc_sig(self) -> bool:
        """Parse ``{ ... }`` (the '{' already consumed); True iff set 0 is listed."""
        start = self.tokens[self.pos - 1]
        sets = []
        while self.peek().text != "}":
            value, _ = self.expect_int("an acceptance set")
            sets.append(value)
        self.next()
        bad = [s for s in sets if s != 0]
        if bad:
            raise self.error(
                f"acceptance set {bad[0]} does not exist (Acceptance: 1 Inf(0) has only set 0)",
                start,
            )
        return 0 in sets

    # ---- header
    def header(self) -> dict[str, Any]:
        first = self.next()
        if first.text != "HOA:":
            raise self.error("a HOA file starts with 'HOA: v1'", first)
        version = self.next()
        if version.text != "v1":
            raise self.error(f"only HOA version v1 is supported, got {version.text!r}", version)
        info: dict[str, Any] = {"start": [], "exclusive": False, "states": None, "alive": None}
        acceptance_seen = False
        while True:
            tok = self.next()
            if tok.kind == "body":
                body_tok = tok
                break
            if tok.kind != "header":
                raise self.error(f"expected a header item or --BODY--, found {tok.text!r}", tok)
            name = tok.text[:-1]
            values: list[_Tok] = []
            while self.peek().kind not in ("header", "body", "eof", "end"):
                values.append(self.next())
            if name == "States":
                if len(values) != 1 or values[0].kind != "int":
                    raise self.error("'States:' takes one integer", tok)
                info["states"] = self.integer(values[0], "the number of states")
            elif name == "Start":
                if len(values) != 1 or values[0].kind != "int":
                    raise self.error(
                        "'Start:' must name one state (a DFA has one initial "
                        "state, no conjunctions)",
                        tok,
                    )
                info["start"].append((self.integer(values[0], "the start state"), tok))
            elif name == "AP":
                if not values or values[0].kind != "int":
                    raise self.error("'AP:' takes a count and that many quoted names", tok)
                count = self.integer(values[0], "the number of propositions")
                names = values[1:]
                if any(v.kind != "string" for v in names):
                    raise self.error("'AP:' names must be quoted strings", tok)
                if len(names) != count:
                    raise self.error(
                        f"'AP:' announces {count} propositions but lists {len(names)}", tok
                    )
                self.aps = [_unquote(v.text) for v in names]
                for ap in self.aps:
                    if not is_atom_name(ap):
                        raise self.error(f"AP name {ap!r} is not an atom name ({ATOM_RULE})", tok)
                if len(set(self.aps)) != len(self.aps):
                    raise self.error("'AP:' lists a proposition twice", tok)
            elif name == "Alias":
                if not values or values[0].kind != "alias":
                    raise self.error("'Alias:' takes @name and a label expression", tok)
                saved_tokens, saved_pos = self.tokens, self.pos
                self.tokens = [*values[1:], _Tok("punct", "]", tok.line), _Tok("eof", "", tok.line)]
                self.pos = 0
                try:
                    self.aliases[values[0].text] = self.label()
                finally:
                    self.tokens, self.pos = saved_tokens, saved_pos
            elif name == "Acceptance":
                acceptance_seen = True
                got = " ".join(v.text for v in values)
                if got.replace(" ", "") not in ("1Inf(0)",):
                    raise self.error(
                        f"unsupported acceptance {got!r}: a finite-word DFA is "
                        "written 'Acceptance: 1 Inf(0)' (set 0 marks final "
                        "states)",
                        tok,
                    )
            elif name == "todirl-alive":
                if len(values) != 1 or values[0].kind != "string":
                    raise self.error("'todirl-alive:' takes one quoted proposition name", tok)
                info["alive"] = _unquote(values[0].text)
            elif name == "todirl-exclusive":
                if len(values) != 1 or values[0].text not in ("t", "f"):
                    raise self.error("'todirl-exclusive:' takes t or f", tok)
                info["exclusive"] = values[0].text == "t"
            elif name == "properties":
                props = {v.text for v in values}
                info["exclusive"] = info["exclusive"] or "todirl-exclusive" in props
                info["alive_last"] = info.get("alive_last", False) or "todirl-alive" in props
                if "implicit-labels" in props:
                    raise self.error(
                        "implicit labels are not supported; write explicit [labels]", tok
                    )
            elif name[0].isupper() and name not in ("HOA",):
                raise self.error(
                    f"unknown header {name!r} (header names starting with an "
                    "upper-case letter must be understood)",
                    tok,
                )
            # other lowercase headers (name, tool, acc-name, ...) are ignored, as HOA allows
        if not acceptance_seen:
            raise self.error(
                "missing 'Acceptance:' header (write 'Acceptance: 1 Inf(0)')", body_tok
            )
        if not info["start"]:
            raise self.error("missing 'Start:' header")
        if len(info["start"]) > 1:
            raise self.error(
                "several 'Start:' headers: a DFA has one initial state", info["start"][1][1]
            )
        return info

    # ---- body
    def body(self) -> dict[int, _HoaState]:
        states: dict[int, _HoaState] = {}
        current: _HoaState | None = None
        while True:
            tok = self.next()
            if tok.kind == "end":
                return states
            if tok.kind == "abort":
                raise self.error("the automaton was aborted (--ABORT--)", tok)
            if tok.kind == "eof":
                raise self.error("missing --END--", tok)
            if tok.text == "State:":
                label = TRUE
                if self.peek().text == "[":
                    self.next()
                    label = self.label()
                q, qtok = self.expect_int("a state number")
                if q in states:
                    raise self.error(f"state {q} is defined twice", qtok)
                current = _HoaState(line=tok.line, label=label)
                states[q] = current
                if self.peek().kind == "string":
                    current.name = _unquote(self.next().text)
                if self.peek().text == "{":
                    self.next()
                    current.marked = self.acc_sig()
                continue
            if current is None:
                raise self.error(f"expected 'State:', found {tok.text!r}", tok)
            if tok.text == "[":
                label = self.label() & current.label
            elif tok.kind == "int":
                raise self.error("implicit labels are not supported; write explicit [labels]", tok)
            else:
                raise self.error(
                    f"expected an edge '[label] target' or 'State:', found {tok.text!r}", tok
                )
            target, ttok = self.expect_int("an edge target")
            if self.peek().text == "&":
                raise self.error(
                    "alternating automata (conjunctions of targets) are not DFAs", self.peek()
                )
            marked = False
            if self.peek().text == "{":
                self.next()
                marked = self.acc_sig()
            current.edges.append(_HoaEdge(label, target, marked, ttok.line))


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
    reader = _HoaReader(text, file)
    info = reader.header()
    hoa_states = reader.body()
    extra = reader.peek()
    if extra.kind != "eof":
        raise reader.error("only one automaton per file is read; found more after --END--", extra)
    exclusive = bool(info["exclusive"])
    n = info["states"]
    if n is None:
        n = max([*hoa_states, info["start"][0][0]], default=-1) + 1
    # the declared count (or the largest number) is trusted only as far as the body
    # goes: every state is built, so States: 10^8 in a short file would take minutes
    named = len(hoa_states) + sum(len(st.edges) for st in hoa_states.values()) + 1
    if n > named + _HOA_SPARE_STATES:
        raise reader.error(
            f"{n} states (States:, or the largest state number + 1), but the body defines "
            f"and names at most {named}; number the states from 0 without large gaps",
            reader.tokens[0],
        )
    if alive is None:
        alive = info["alive"]
    if alive is None and info.get("alive_last") and reader.aps:
        alive = reader.aps[-1]
    if alive is not None and alive not in reader.aps:
        raise reader.error(
            f"the alive proposition {alive!r} is not among the APs {reader.aps}", reader.tokens[0]
        )
    atoms = tuple(a for a in reader.aps if a != alive)
    care = care_of(atoms, exclusive)
    start, start_tok = info["start"][0]
    if not 0 <= start < n:
        raise reader.error(f"Start: state {start} is out of range (States: {n})", start_tok)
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
