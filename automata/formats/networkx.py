"""DFAs as ``networkx.DiGraph`` (networkx is imported by the functions, not with the module)."""

from __future__ import annotations

from typing import TYPE_CHECKING

from automata.dfa import DFA
from automata.errors import FormatError
from automata.formats._common import build
from automata.guards import Guard

if TYPE_CHECKING:  # networkx is slow to import: only the functions load it
    import networkx as nx

__all__ = ["from_networkx", "to_networkx"]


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
    descriptions = tuple(graph.nodes[q].get("description") or "" for q in range(n))
    has_desc = any(graph.nodes[q].get("description") is not None for q in range(n))
    accepting = frozenset(q for q in range(n) if graph.nodes[q].get("accepting"))
    return build(
        atoms,
        exclusive,
        tuple(edges),
        accepting,
        int(graph.graph["initial"]),
        descriptions if has_desc else None,
        None,
    )
