"""Save and load DFAs: JSON, HOA v1 (Spot, Owl) and networkx.

JSON schema (``to_json`` / ``from_json``; exact round trip, descriptions included)::

    {
      "format": "todirl-dfa",          # required, this exact string
      "version": 1,                    # required
      "atoms": ["O1", "O2", "O3", "OB"],
      "exclusive": true,               # at most one atom per letter
      "initial": 0,                    # index into "states"; never accepting
      "accepting": [3],                # state indices
      "states": [                      # state i is the i-th entry
        {"description": "F(O1 & F(O2 & F O3)) & G !OB",    # optional text
         "edges": [{"guard": "O1", "target": 1},
                   {"guard": "!O1 & !OB", "target": 0},
                   {"cubes": [{"OB": true}], "target": 4}]}
      ]
    }

An edge's guard is either ``"guard"``, a formula over the atoms (``!``, ``&``,
``|``, parentheses, ``true``, ``false``; written *exactly*, not simplified
under the exclusive rule, so that reading it back gives the same guard), or
``"cubes"``, a list of conjunctions, each an object ``{atom: polarity}``
(``[]`` is false, ``[{}]`` is true). ``to_json(dfa, guards="cubes")`` writes
the second form. Guards must be pairwise disjoint and cover every letter of
the alphabet (deterministic and complete), one edge per target.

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
that are exact on the at-most-one letters (so the automaton is
deterministic for any tool) plus the property ``todirl-exclusive``, which
only todirl reads (HOA lets tools ignore properties they do not know; the
header ``todirl-exclusive: t`` is read as well);
a reader without it sees a DFA over all subsets of the atoms that rejects
any letter with two atoms — the same language.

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

import json
import os
import re
from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

from automata._boolexpr import ExprError, Token, parse
from automata._deep import deep
from automata._reading import read_input_file
from automata.atomic import write_atomic
from automata.dfa import DFA
from automata.errors import AutomatonError, FormatError
from automata.guards import FALSE, TRUE, Guard, disjunction, exclusive_care

if TYPE_CHECKING:  # networkx takes ~0.4 s to import: only the networkx functions load it
    import networkx as nx

__all__ = [
    "from_hoa",
    "from_json",
    "from_networkx",
    "load",
    "save",
    "to_hoa",
    "to_json",
    "to_networkx",
]

FORMAT_NAME = "todirl-dfa"
FORMAT_VERSION = 1
_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_.']*$")
_HOA_MAX_DIGITS = 18  # every integer of a HOA file fits in 64 bits
_HOA_SPARE_STATES = 1_000  # declared states beyond those the body defines or names
MAX_FILE_BYTES = 256 << 20  # the largest DFA file read
_CONSTANTS = {"true": TRUE, "false": FALSE}


def _care(atoms: tuple[str, ...], exclusive: bool) -> Guard:
    return exclusive_care(atoms) if exclusive else TRUE


# =========================================================================== JSON


def _cubes_of(guard: Guard) -> list[dict[str, bool]]:
    return [dict(cube) for cube in guard.cover()]


def to_json(dfa: DFA, *, guards: Literal["formula", "cubes"] = "formula", indent: int = 2) -> str:
    """The DFA as JSON text (schema in the module docstring).

    Args:
        dfa: the automaton.
        guards: write each guard as an exact ``"formula"`` or as ``"cubes"``.
        indent: JSON indentation.

    Returns:
        The JSON document; ``from_json(to_json(dfa)) == dfa``.
    """
    if guards not in ("formula", "cubes"):
        raise ValueError(f"guards must be 'formula' or 'cubes', got {guards!r}")
    states = []
    for q in range(dfa.num_states):
        edges: list[dict[str, Any]] = []
        for guard, target in dfa.edges[q]:
            if guards == "formula":
                edges.append({"guard": guard.to_formula(atoms=dfa.atoms), "target": target})
            else:
                edges.append({"cubes": _cubes_of(guard), "target": target})
        entry: dict[str, Any] = {}
        if dfa.descriptions is not None:
            entry["description"] = dfa.descriptions[q]
        entry["edges"] = edges
        states.append(entry)
    doc = {
        "format": FORMAT_NAME,
        "version": FORMAT_VERSION,
        "atoms": list(dfa.atoms),
        "exclusive": dfa.exclusive,
        "initial": dfa.initial,
        "accepting": sorted(dfa.accepting),
        "states": states,
    }
    return json.dumps(doc, indent=indent, ensure_ascii=False) + "\n"


def _clip(text: str, width: int = 60) -> str:
    """``text`` shortened for a one-line message."""
    return text if len(text) <= width else text[: width - 3] + "..."


def _fail(message: str, file: str | None = None, line: int | None = None) -> FormatError:
    return FormatError(message, file=file, line=line)


def _json_guard(
    edge: Mapping[str, Any], atoms: tuple[str, ...], where: str, file: str | None
) -> Guard:
    known = set(atoms)
    if ("guard" in edge) == ("cubes" in edge):
        raise _fail(f"{where}: give exactly one of 'guard' (a formula) or 'cubes'", file)
    if "guard" in edge:
        text = edge["guard"]
        if not isinstance(text, str):
            raise _fail(f"{where}: 'guard' must be a string formula, got {text!r}", file)

        def resolve(tok: Token) -> Guard:
            if tok.kind == "name" and tok.text in _CONSTANTS:
                return _CONSTANTS[tok.text]
            if tok.kind == "name" and tok.text in known:
                return Guard.atom(tok.text)
            raise ExprError(f"unknown atom {tok.text!r} (atoms: {', '.join(atoms)})", tok.column)

        try:
            return parse(text, resolve)
        except ExprError as err:
            raise _fail(
                f"{where}: guard {_clip(text)!r}, column {err.column}: {err.message}", file
            ) from None
    cubes = edge["cubes"]
    if not isinstance(cubes, list):
        raise _fail(f"{where}: 'cubes' must be a list of objects {{atom: true|false}}", file)
    literal_cubes = []
    for i, cube in enumerate(cubes):
        if not isinstance(cube, dict):
            raise _fail(
                f"{where}: cube {i} must be an object {{atom: true|false}}, got {cube!r}", file
            )
        for name, polarity in cube.items():
            if name not in known:
                raise _fail(
                    f"{where}: cube {i} names unknown atom {name!r} (atoms: {', '.join(atoms)})",
                    file,
                )
            if not isinstance(polarity, bool):
                raise _fail(
                    f"{where}: cube {i}: atom {name!r} must map to true or false, got {polarity!r}",
                    file,
                )
        literal_cubes.append(list(cube.items()))
    return Guard.from_cubes(literal_cubes)


def _is_int(x: object) -> bool:
    return isinstance(x, int) and not isinstance(x, bool)


def from_json(text: str, *, file: str | None = None) -> DFA:
    """Read a DFA from JSON text (schema in the module docstring).

    Args:
        text: the JSON document.
        file: the file name, for error messages.

    Returns:
        The DFA.

    Raises:
        FormatError: the text is not JSON, or not a valid DFA; the message
            names the field (and the JSON line for syntax errors).
    """
    return deep(_from_json, text, file)  # BDD operations recurse once per atom


def _from_json(text: str, file: str | None) -> DFA:
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as err:
        raise FormatError(
            f"not valid JSON: {err.msg}", file=file, line=err.lineno, column=err.colno
        ) from None
    except RecursionError:
        raise FormatError(
            "not a DFA document: arrays or objects nested too deeply", file=file
        ) from None
    except ValueError:  # a number beyond Python's integer digit limit
        raise FormatError(
            "not a DFA document: a number has more digits than any state index", file=file
        ) from None
    if not isinstance(doc, dict):
        raise _fail("a DFA document must be a JSON object", file)
    if doc.get("format") != FORMAT_NAME:
        raise _fail(f"'format' must be {FORMAT_NAME!r}, got {doc.get('format')!r}", file)
    if doc.get("version") != FORMAT_VERSION:
        raise _fail(
            f"unsupported 'version' {doc.get('version')!r} (this reader knows {FORMAT_VERSION})",
            file,
        )
    unknown = set(doc) - {
        "format",
        "version",
        "atoms",
        "exclusive",
        "initial",
        "accepting",
        "states",
    }
    if unknown:
        raise _fail(f"unknown field(s) {sorted(unknown)}", file)
    for key in ("atoms", "exclusive", "initial", "accepting", "states"):
        if key not in doc:
            raise _fail(f"missing field {key!r}", file)
    atoms_raw = doc["atoms"]
    if not isinstance(atoms_raw, list) or not all(isinstance(a, str) for a in atoms_raw):
        raise _fail("'atoms' must be a list of strings", file)
    for a in atoms_raw:
        if not _NAME.match(a) or a in _CONSTANTS:
            raise _fail(f"'atoms': {a!r} is not a valid atom name", file)
    if len(set(atoms_raw)) != len(atoms_raw):
        dup = sorted({a for a in atoms_raw if atoms_raw.count(a) > 1})
        raise _fail(f"'atoms' lists {dup} more than once", file)
    atoms = tuple(atoms_raw)
    exclusive = doc["exclusive"]
    if not isinstance(exclusive, bool):
        raise _fail(f"'exclusive' must be true or false, got {exclusive!r}", file)
    states = doc["states"]
    if not isinstance(states, list) or not states:
        raise _fail("'states' must be a non-empty list", file)
    n = len(states)
    initial = doc["initial"]
    if not _is_int(initial) or not 0 <= initial < n:
        raise _fail(f"'initial' must be a state index in 0..{n - 1}, got {initial!r}", file)
    accepting = doc["accepting"]
    if not isinstance(accepting, list) or not all(_is_int(q) for q in accepting):
        raise _fail("'accepting' must be a list of state indices", file)
    for q in accepting:
        if not 0 <= q < n:
            raise _fail(f"'accepting': {q} is not a state index in 0..{n - 1}", file)
    if initial in accepting:
        raise _fail(
            f"the initial state {initial} is accepting, but the empty trace is never "
            "accepted (give the initial state no incoming edges and make it rejecting)",
            file,
        )
    edges = []
    descriptions: list[str] = []
    any_description = False
    for q, state in enumerate(states):
        if not isinstance(state, dict):
            raise _fail(f"state {q} must be an object with 'edges'", file)
        extra = set(state) - {"edges", "description"}
        if extra:
            raise _fail(f"state {q}: unknown field(s) {sorted(extra)}", file)
        if "description" in state:
            if not isinstance(state["description"], str):
                raise _fail(f"state {q}: 'description' must be a string", file)
            any_description = True
        descriptions.append(state.get("description", ""))
        raw_edges = state.get("edges")
        if not isinstance(raw_edges, list):
            raise _fail(f"state {q}: 'edges' must be a list", file)
        row = []
        for i, edge in enumerate(raw_edges):
            where = f"state {q}, edge {i}"
            if not isinstance(edge, dict):
                raise _fail(f"{where} must be an object with 'guard' and 'target'", file)
            extra = set(edge) - {"guard", "cubes", "target"}
            if extra:
                raise _fail(f"{where}: unknown field(s) {sorted(extra)}", file)
            target = edge.get("target")
            if not isinstance(target, int) or isinstance(target, bool) or not 0 <= target < n:
                raise _fail(
                    f"{where}: 'target' must be a state index in 0..{n - 1}, got {target!r}", file
                )
            row.append((_json_guard(edge, atoms, where, file), target))
        edges.append(tuple(row))
    _check_rows(edges, atoms, exclusive, file)
    return _build(
        atoms,
        exclusive,
        tuple(edges),
        frozenset(accepting),
        initial,
        tuple(descriptions) if any_description else None,
        file,
    )


def _check_rows(
    edges: list[tuple[tuple[Guard, int], ...]],
    atoms: tuple[str, ...],
    exclusive: bool,
    file: str | None,
    lines: list[int] | None = None,
) -> None:
    """Deterministic, complete, one edge per target: say which state breaks it."""
    care = _care(atoms, exclusive)
    for q, row in enumerate(edges):
        line = lines[q] if lines is not None else None
        seen_targets: set[int] = set()
        covered = FALSE
        for guard, target in row:
            if target in seen_targets:
                raise _fail(
                    f"state {q} has two edges to state {target} (merge their guards with '|')",
                    file,
                    line,
                )
            seen_targets.add(target)
            g = guard & care
            if g.is_false:
                raise _fail(
                    f"state {q}: the edge to {target} has a guard that is false on every letter",
                    file,
                    line,
                )
            overlap = g & covered
            if not overlap.is_false:
                letter = overlap.pick(atoms)
                raise _fail(
                    f"state {q} is not deterministic: the edge to {target} overlaps an "
                    f"earlier edge on letter {_show(letter)}",
                    file,
                    line,
                )
            covered = covered | g
        missing = care & ~covered
        if not missing.is_false:
            letter = missing.pick(atoms)
            raise _fail(
                f"state {q} is not complete: no edge for letter {_show(letter)}", file, line
            )


def _show(letter: frozenset[str] | None) -> str:
    if not letter:
        return "{}"
    return "{" + ", ".join(sorted(letter)) + "}"


_Rows = tuple[tuple[tuple[Guard, int], ...], ...]


def _build(
    atoms: tuple[str, ...],
    exclusive: bool,
    edges: _Rows,
    accepting: frozenset[int],
    initial: int,
    descriptions: tuple[str, ...] | None,
    file: str | None,
) -> DFA:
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
        raise _fail(f"not a valid DFA: {err}", file) from None


# =========================================================================== networkx


def to_networkx(dfa: DFA) -> nx.DiGraph:
    """The DFA as a ``networkx.DiGraph``.

    Nodes are the state indices with attributes ``accepting``, ``initial``,
    ``trap`` (bool) and ``description`` (str or None). Each edge ``q -> t``
    has ``guard`` (a readable formula string, simplified under the alphabet's
    care set) and ``guard_obj`` (the :class:`~automata.guards.Guard`). Graph
    attributes: ``atoms``, ``exclusive``, ``initial``.

    Args:
        dfa: the automaton.

    Returns:
        A new directed graph; :func:`from_networkx` reads it back.
    """
    import networkx as nx

    graph = nx.DiGraph(atoms=tuple(dfa.atoms), exclusive=dfa.exclusive, initial=dfa.initial)
    traps = dfa.traps
    for q in range(dfa.num_states):
        graph.add_node(
            q,
            accepting=q in dfa.accepting,
            initial=q == dfa.initial,
            trap=q in traps,
            description=dfa.descriptions[q] if dfa.descriptions is not None else None,
        )
    for q in range(dfa.num_states):
        for guard, target in dfa.edges[q]:
            graph.add_edge(
                q, target, guard=guard.to_formula(care=dfa.care, atoms=dfa.atoms), guard_obj=guard
            )
    return graph


def from_networkx(graph: nx.DiGraph) -> DFA:
    """Read back a graph made by :func:`to_networkx` (nodes must be 0..n-1).

    Raises:
        FormatError: a node, attribute or edge is missing or wrong.
    """
    n = graph.number_of_nodes()
    if sorted(graph.nodes) != list(range(n)):
        raise FormatError("graph nodes must be the integers 0..n-1")
    for key in ("atoms", "exclusive", "initial"):
        if key not in graph.graph:
            raise FormatError(f"graph attribute {key!r} is missing")
    atoms = tuple(graph.graph["atoms"])
    exclusive = bool(graph.graph["exclusive"])
    edges = []
    for q in range(n):
        row = []
        for _, target, data in graph.out_edges(q, data=True):
            guard = data.get("guard_obj")
            if not isinstance(guard, Guard):
                raise FormatError(f"edge {q} -> {target} has no 'guard_obj' Guard")
            row.append((guard, target))
        edges.append(tuple(row))
    _check_rows(edges, atoms, exclusive, None)
    descriptions = tuple(graph.nodes[q].get("description") or "" for q in range(n))
    has_desc = any(graph.nodes[q].get("description") is not None for q in range(n))
    accepting = frozenset(q for q in range(n) if graph.nodes[q].get("accepting"))
    return _build(
        atoms,
        exclusive,
        tuple(edges),
        accepting,
        int(graph.graph["initial"]),
        descriptions if has_desc else None,
        None,
    )


# =========================================================================== HOA out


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
        The HOA text; ``from_hoa`` reads it back to an equal DFA.

    Raises:
        ValueError: ``alive`` is one of the DFA's atoms.
    """
    if alive is not None and (alive in dfa.atoms or not _NAME.match(alive)):
        raise ValueError(
            f"alive proposition {alive!r} must be a new atom name, not one of {list(dfa.atoms)}"
        )
    index = {a: i for i, a in enumerate(dfa.atoms)}
    care = dfa.care
    if alive is not None:
        return _to_hoa_alive(dfa, name, alive, index)
    lines = ["HOA: v1"]
    if name is not None:
        lines.append(f"name: {_hoa_string(name)}")
    lines.append('tool: "todirl"')
    lines.append(f"States: {dfa.num_states}")
    lines.append(f"Start: {dfa.initial}")
    lines.append(f"AP: {len(dfa.atoms)}" + "".join(" " + _hoa_string(a) for a in dfa.atoms))
    lines.append("acc-name: Buchi")
    lines.append("Acceptance: 1 Inf(0)")
    props = "properties: trans-labels explicit-labels state-acc deterministic"
    props += " todirl-exclusive" if dfa.exclusive else " complete"
    lines.append(props)
    lines.append("--BODY--")
    for q in range(dfa.num_states):
        head = f"State: {q}"
        if dfa.descriptions is not None:
            head += " " + _hoa_string(dfa.descriptions[q])
        if q in dfa.accepting:
            head += " {0}"
        lines.append(head)
        for guard, target in dfa.edges[q]:
            lines.append(f"[{_hoa_label(guard & care, index)}] {target}")
    lines.append("--END--")
    return "\n".join(lines) + "\n"


def _to_hoa_alive(dfa: DFA, name: str | None, alive: str, index: dict[str, int]) -> str:
    n, k = dfa.num_states, len(dfa.atoms)
    lines = ["HOA: v1"]
    if name is not None:
        lines.append(f"name: {_hoa_string(name)}")
    lines += [
        'tool: "todirl"',
        f"States: {n + 1}",
        f"Start: {dfa.initial}",
        f"AP: {k + 1}" + "".join(" " + _hoa_string(a) for a in (*dfa.atoms, alive)),
        "acc-name: Buchi",
        "Acceptance: 1 Inf(0)",
        "properties: trans-labels explicit-labels state-acc deterministic todirl-alive"
        + (" todirl-exclusive" if dfa.exclusive else ""),
    ]
    lines.append("--BODY--")
    for q in range(n):
        head = f"State: {q}"
        if dfa.descriptions is not None:
            head += " " + _hoa_string(dfa.descriptions[q])
        lines.append(head)
        for guard, target in dfa.edges[q]:
            label = _hoa_label(guard & dfa.care, index)
            label = str(k) if label == "t" else f"({label}) & {k}"
            lines.append(f"[{label}] {target}")
        if q in dfa.accepting:
            lines.append(f"[!{k}] {n}")
    lines.append(f'State: {n} "end of the trace" {{0}}')
    lines.append(f"[!{k}] {n}")
    lines.append("--END--")
    return "\n".join(lines) + "\n"


# =========================================================================== HOA in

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
            raise self.error(f"bad label [{_clip(text)}]: {err.message}", start) from None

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
                    if not _NAME.match(ap) or ap in _CONSTANTS:
                        raise self.error(f"AP name {ap!r} is not a valid atom name", tok)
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
    care = _care(atoms, exclusive)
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
    lines: list[int] = []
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
                    f"earlier one on letter {_show(overlap.pick(atoms))}",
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
        lines.append(st.line)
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
        return _build(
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
    return _build(atoms, exclusive, tuple(out_rows), accepting, 0, None, file)


# =========================================================================== files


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
