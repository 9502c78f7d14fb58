"""DFAs as JSON: the ``todirl-dfa`` document (exact round trip, descriptions included).

Schema (``to_json`` / ``from_json``)::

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

An atom is any non-empty name without ``"`` or a line break, as in the task
language. An edge's guard is either ``"guard"``, a formula over the atoms (``!``,
``&``, ``|``, parentheses, ``true``, ``false``; an atom that is not an identifier,
or is named ``true`` or ``false``, in double quotes: ``"door open" & !O1``; written
*exactly*, not simplified under the exclusive rule, so that reading it back gives
the same guard), or
``"cubes"``, a list of conjunctions, each an object ``{atom: polarity}``
(``[]`` is false, ``[{}]`` is true). ``to_json(dfa, guards="cubes")`` writes
the second form. Guards must be pairwise disjoint and cover every letter of
the alphabet (deterministic and complete), one edge per target.

Every reader validates everything before building the DFA and raises
:class:`~automata.errors.FormatError` naming what is wrong; it never returns
a half-built automaton.
"""

from __future__ import annotations

import json
from collections import Counter
from collections.abc import Mapping
from typing import Any, Literal

from automata._boolexpr import ExprError, Token, parse
from automata._deep import deep
from automata.dfa import DFA
from automata.errors import FormatError
from automata.formats._common import ATOM_RULE, CONSTANTS, build, clip, is_atom_name, spelling
from automata.guards import Guard

__all__ = ["FORMAT_NAME", "FORMAT_VERSION", "from_json", "to_json"]

FORMAT_NAME = "todirl-dfa"
FORMAT_VERSION = 1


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
                edges.append({"guard": _formula(guard, dfa.atoms), "target": target})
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


def _formula(guard: Guard, atoms: tuple[str, ...]) -> str:
    """``guard`` as an exact formula, atoms that are not identifiers (or are named like
    a constant) in quotes: ``!"door open" & O1``.

    :meth:`Guard.to_formula` writes names as they are; for a guard over such atoms it
    is given the same guard over variables spelled with their quotes (no atom
    contains a quote, so none is spelled like another), rebuilt from its exact cover.
    """
    quoted = {a: spelling(a) for a in guard.support if spelling(a) != a}
    if not quoted:
        return guard.to_formula(atoms=atoms)
    spelled = Guard.from_cubes(
        [(quoted.get(name, name), polarity) for name, polarity in cube] for cube in guard.cover()
    )
    return spelled.to_formula(atoms=[quoted.get(a, a) for a in atoms])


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
            if tok.kind == "name" and tok.text in CONSTANTS:
                return CONSTANTS[tok.text]
            if tok.kind in ("name", "quoted") and tok.text in known:
                return Guard.atom(tok.text)
            if tok.kind in ("name", "quoted"):
                listed = ", ".join(map(spelling, atoms))
                raise ExprError(f"unknown atom {tok.text!r} (atoms: {listed})", tok.column)
            raise ExprError(f"unexpected {tok.text!r} in a guard", tok.column)

        try:
            return parse(text, resolve)
        except ExprError as err:
            raise _fail(
                f"{where}: guard {clip(text)!r}, column {err.column}: {err.message}", file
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
        if not is_atom_name(a):
            raise _fail(f"'atoms': {a!r} is not an atom name ({ATOM_RULE})", file)
    if len(set(atoms_raw)) != len(atoms_raw):
        dup = sorted(a for a, times in Counter(atoms_raw).items() if times > 1)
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
    return build(
        atoms,
        exclusive,
        tuple(edges),
        frozenset(accepting),
        initial,
        tuple(descriptions) if any_description else None,
        file,
    )
