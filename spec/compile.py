"""Compile formulas to minimal DFAs with symbolic transitions, and task files to ``Task``s.

The states are the progression pairs of ``spec.progression`` (a hash-consed
residual formula and whether the rest of the trace must be non-empty),
explored breadth-first from ``(strong, formula)``. Over all subsets of the atoms,
a state's transitions are a node of one decision diagram shared by all states
(``automata.transitions``), which is minimized in place and handed to the DFA,
whose guarded edges are written out on first use. Exclusive alphabets are read
letter by letter — the empty letter and one letter per atom of the state's
support (n + 1, never 2^n) — and, like a diagram that grows past its budget, by a
partition of the letters per state, minimized by ``automata.minimize``. Either way
the DFA is reachable, complete, minimal and numbered breadth-first from 0, and
each state is described by the residual formula of the first of the states it
merges.
"""

from __future__ import annotations

import contextlib
import functools
import gc
import os
import sys
from collections.abc import Callable, Iterable, Iterator, Mapping
from contextlib import contextmanager
from typing import Any

from automata._deep import deep, run_deep
from automata.dfa import DFA, Edge, Rows
from automata.guards import FALSE, TRUE, Guard, disjunction, holding_nodes
from automata.minimize import minimize_with_origins
from automata.transitions import DiagramFull, minimal_rows
from spec import ast
from spec.diagnostics import warn_if_trivial
from spec.errors import EmptySpecError, SpecError, StateLimitError
from spec.limits import read_task_file
from spec.parse import Syntax, file_syntax, parse, parse_file, read_text
from spec.progression import RELEASE, UNTIL, WUNTIL, Engine, TooManySuccessors
from spec.task import Task

__all__ = ["DEFAULT_MAX_STATES", "Progress", "compile", "compile_formula", "load", "loads"]

Progress = Callable[[str, int, int], None]
"""A progress report: ``(task name, states explored, states found)``."""

DEFAULT_MAX_STATES = 100_000
DESCRIBE_LIMIT = 2_000  # describe the states of DFAs up to this size (a text per state)
DESCRIPTION_SIZE_LIMIT = 5_000  # describe a state only by a residual of this many nodes
SIMPLIFY_LIMIT = 32  # simplify descriptions of DFAs up to this size (when asked)
PROGRESS_EVERY = 1_000  # explored states between two progress reports
DIAGRAM_NODES = 65_536  # the shared diagram's nodes before the partitions take over,
DIAGRAM_NODES_PER_STATE = 8  # or this many per state allowed, if that is more


def compile_formula(
    formula: ast.Formula,
    atoms: tuple[str, ...],
    exclusive: bool = False,
    *,
    max_states: int | None = DEFAULT_MAX_STATES,
    describe: bool = True,
    simplify_descriptions: bool = False,
    progress: Callable[[int, int], None] | None = None,
) -> DFA:
    """The minimal complete DFA of a resolved formula over ``atoms``.

    Args:
        formula: an AST whose atoms are all in ``atoms``.
        atoms: the alphabet's atoms (letters are subsets, or at most one if ``exclusive``).
        exclusive: at most one atom per step.
        max_states: stop with ``StateLimitError`` once exploration exceeds this many states
            (``None``: no limit).
        describe: attach each state's residual formula as its description (DFAs of at
            most ``DESCRIBE_LIMIT`` states; larger ones get none).
        simplify_descriptions: drop the disjuncts of a description that the others imply
            (checked by compiling both; DFAs of at most ``SIMPLIFY_LIMIT`` states). Turns
            Table 3's q1 into ``(!O3 & !OB) U (O2 & (!OB U O3))``. Costs a few ms.
        progress: called as ``progress(explored, found)`` every ``PROGRESS_EVERY``
            explored states (a large automaton takes seconds to reach ``max_states``).

    Returns:
        The minimal DFA; state 0 is initial (never accepting).

    Raises:
        StateLimitError: more than ``max_states`` states before minimization.
    """
    limit = _state_limit(max_states)
    options = {
        "describe": describe,
        "simplify_descriptions": simplify_descriptions,
        "progress": progress,
    }
    # the engine recurses as deep as the formula nests, its regexes unroll and its BDDs
    # have variables: on a deep stack at once when that is clearly over Python's limit
    run = run_deep if _depth_hint(formula, atoms) > _SHALLOW else deep
    with _collector_paused(), holding_nodes():  # the engine keeps guards' node ids
        return run(_compile, formula, atoms, exclusive, max_states=limit, **options)


_SHALLOW = 200  # a depth hint under this compiles on the caller's stack


def _depth_hint(formula: ast.Formula, atoms: tuple[str, ...]) -> int:
    """A rough bound on the engine's recursion depth: the number of atoms, or the
    formula's nesting plus its regexes' repetition bounds along one path."""
    deepest = len(atoms)
    visited: set[int] = set()
    stack: list[tuple[ast.Formula | ast.Regex, int]] = [(formula, 0)]
    while stack:
        node, depth = stack.pop()
        if id(node) in visited:
            continue
        visited.add(id(node))
        if isinstance(node, ast.Repeat):
            depth += node.high if node.high is not None else node.low
        deepest = max(deepest, depth)
        stack.extend((child, depth + 1) for child in ast.children(node))
    return deepest


def _state_limit(max_states: object) -> int:
    """``max_states`` as a number of states: ``None`` is no limit (as in
    ``automata.product``); anything but a positive whole number is refused."""
    if max_states is None:
        return sys.maxsize
    if isinstance(max_states, bool) or not isinstance(max_states, int) or max_states < 1:
        raise SpecError(f"max_states must be a positive whole number or None, not {max_states!r}")
    return max_states


@contextmanager
def _collector_paused() -> Iterator[None]:
    """Pause Python's cyclic garbage collector, restoring its state after.

    Compiling allocates hundreds of thousands of small objects (guards, partitions,
    edges) that mostly live on, and almost no cycles; each time the collector runs
    it traverses every object the process holds, guard tables included. On
    ``F p1 & … & F p10`` that was a large part of the time (``f_conj`` in
    ``python -m benchmarks spec``). Reference counting frees the
    rest as usual; the few cycles wait for the next collection.
    """
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if enabled:
            gc.enable()


def _compile(
    formula: ast.Formula,
    atoms: tuple[str, ...],
    exclusive: bool,
    *,
    max_states: int,
    describe: bool,
    simplify_descriptions: bool,
    progress: Callable[[int, int], None] | None,
) -> DFA:
    engine = Engine(atoms)
    engine.successor_limit = max_states  # one state's successors past it: too many states
    root = engine.bdd(engine.formula(formula))
    engine.care = engine.invariants()
    init = engine.canon((root << 1) | 1)  # the trace must have a first step
    found = None
    if progress is not None:
        progress = _onwards(progress)
    # where the shared diagram grows too large, or the states past the limit, the
    # partitions explore again, raising the precise error where one is due
    if not exclusive:
        with contextlib.suppress(DiagramFull, _PastTheLimit):
            found = _explore_shared(engine, init, max_states, progress)
    if found is None:
        found = _explore_partitions(engine, init, exclusive, max_states, progress)
    edges, accepting, traps, states, origins = found
    engine.forget_progression()
    n = len(origins)
    descriptions = None
    if describe and n <= DESCRIBE_LIMIT:  # written on first use
        simplify = simplify_descriptions and n <= SIMPLIFY_LIMIT
        alphabet = (atoms, exclusive) if simplify else None

        def descriptions() -> tuple[str, ...]:  # not of the DFA: no cycle keeps it alive
            with holding_nodes():
                return deep(_describe, targets, accepting, engine, states, origins, alphabet)

        if isinstance(edges, tuple):
            rows = edges

            def targets(q: int) -> tuple[int, ...]:
                return tuple(t for _, t in rows[q])

        else:
            targets = edges.targets
    return DFA._unchecked(atoms, exclusive, edges, accepting, 0, descriptions, traps)


def _onwards(progress: Callable[[int, int], None]) -> Callable[[int, int], None]:
    """``progress``, told only of counts past those it was told: the partitions,
    exploring again after the diagram handed over, do not count up a second time."""
    told = [0]

    def report(explored: int, found: int) -> None:
        if explored > told[0]:
            told[0] = explored
            progress(explored, found)

    return report


def _describe(
    targets: Callable[[int], tuple[int, ...]],
    accepting: frozenset[int],
    engine: Engine,
    states: list[int],
    origins: tuple[int, ...],
    alphabet: tuple[tuple[str, ...], bool] | None,
) -> tuple[str, ...]:
    """Each state's residual (of the state it stands for), or true / false for sinks
    (``targets(q)``: the successors of the minimal DFA's state ``q``)."""
    texts = _Texts(engine)
    return tuple(
        _sink_text(targets, accepting, q) or texts.state(states[origin], alphabet)
        for q, origin in enumerate(origins)
    )


_Found = tuple[
    tuple[tuple[Edge, ...], ...] | Rows,
    frozenset[int],
    frozenset[int] | None,
    list[int],
    tuple[int, ...],
]
"""What an exploration found: the minimal DFA's edges (or rows), accepting states and
traps, the states it explored (progression results) and each minimal state's first one."""


class _PastTheLimit(Exception):
    """The shared exploration found more than ``max_states`` states."""


def _explore_shared(
    engine: Engine,
    init: int,
    max_states: int,
    progress: Callable[[int, int], None] | None,
) -> _Found:
    """Breadth-first exploration on one diagram shared by all states, minimized on it
    (automata.transitions): the minimal DFA, the states found and each minimal state's
    first one. Every inner node of the diagram is walked once, however many states
    reach it, where the partitions write a guard per state and successor.

    Raises:
        DiagramFull: the diagram grew past a multiple of ``max_states`` nodes (its
            results' state BDDs counted too), or one state's expansion made more than
            ``max_states`` results not met before (``Engine.expanding``).
        _PastTheLimit: more than ``max_states`` states.
    """
    shared = engine.start_diagram(max(DIAGRAM_NODES, DIAGRAM_NODES_PER_STATE * max_states))
    lo, hi = shared.lo, shared.hi
    states = [init]
    number = {init: 0}
    roots: list[int] = []
    walked: set[int] = set()
    diagram = engine.diagram
    for q, res in enumerate(states):  # grows while it is walked: breadth-first
        if progress is not None and q and not q % PROGRESS_EVERY:
            progress(q, len(states))
        engine.expanding(max_states)  # more new results than that: the partitions decide
        node = diagram(res >> 1)
        roots.append(node)
        stack = [node]
        while stack:
            u = stack.pop()
            if u < 0:
                if ~u not in number:
                    if len(states) >= max_states:
                        raise _PastTheLimit
                    number[~u] = len(states)
                    states.append(~u)
            elif u not in walked:
                walked.add(u)
                stack.append(hi[u])
                stack.append(lo[u])
    rows, accepting, traps, origins = minimal_rows(
        engine.atoms,
        shared,
        roots,
        number.__getitem__,
        [not res & 1 for res in states],
        walked,
    )
    return rows, accepting, traps, states, origins


def _explore_partitions(
    engine: Engine,
    init: int,
    exclusive: bool,
    max_states: int,
    progress: Callable[[int, int], None] | None,
) -> _Found:
    """Breadth-first exploration with a partition of the letters per state (``psym``;
    letter by letter for an exclusive alphabet), minimized by automata.minimize: the
    minimal DFA, the states found and each minimal state's first one.

    Raises:
        StateLimitError: more than ``max_states`` states, or one state alone with more
            than ``max_states`` successors.
    """
    atoms = engine.atoms
    canonical = engine.canon
    states = [init]
    number = {init: 0}
    edges: list[tuple[tuple[Guard, int], ...]] = []
    atom_guards = [Guard.atom(a) for a in atoms]
    prog = engine.prog
    levels = [1]  # sizes of the breadth-first levels found so far (level 0: the initial state)
    level_end = 1  # where the last of them ends in ``states``
    q = 0
    while q < len(states):
        if progress is not None and q and not q % PROGRESS_EVERY:
            progress(q, len(states))
        if q == level_end:
            levels.append(len(states) - level_end)
            level_end = len(states)
        formula_id = states[q] >> 1
        by_target: list[tuple[int, Any]]  # (successor, letter index or guard)
        if exclusive:
            support = engine.state_support(formula_id)
            by_target = [
                (canonical(r), letter)
                for r, letter in _exclusive_successors(prog, formula_id, support)
            ]
        else:  # canonical results already, one part per result
            try:
                by_target = engine.psym(formula_id)
            except TooManySuccessors:
                whose = "the initial state" if q == 0 else f"state {q}"
                raise StateLimitError(
                    f"the automaton has more than {max_states} states ({whose} alone has "
                    f"more than {max_states} successors); simplify the formula or raise "
                    "max_states"
                ) from None
        out: list[tuple[Any, int]] = []
        for res, guard in by_target:
            target = number.get(res)
            if target is None:
                target = len(states)
                if target >= max_states:
                    raise StateLimitError(
                        f"the automaton has more than {max_states} states "
                        f"({_growth_estimate(q, levels, len(states) - level_end)}); "
                        "simplify the formula or raise max_states"
                    )
                number[res] = target
                states.append(res)
            out.append((guard, target))
        if exclusive:  # letters with one successor: one edge
            out = _exclusive_guards(out, atom_guards)
        edges.append(tuple(out))
        q += 1
    accepting = frozenset(i for i, res in enumerate(states) if not res & 1)
    dfa = DFA._unchecked(tuple(atoms), exclusive, tuple(edges), accepting, 0, None)
    small, origins = minimize_with_origins(dfa)
    return small.edges, small.accepting, small.traps, states, origins


GROWTH_LEVELS = 3  # the state-limit estimate extrapolates this many levels, at the
# growth of as many last levels


def _growth_estimate(explored: int, levels: list[int], partial: int) -> str:
    """How far the breadth-first search got when it hit the state limit, and what its
    levels' growth predicts: the states of the levels found so far and ``GROWTH_LEVELS``
    more at the rate of the last ``GROWTH_LEVELS`` (geometric mean). A rate well over 1
    is a blow-up (raising max_states buys few levels); about 1, a long chain (the states
    grow with the depth only).

    Args:
        explored: the states whose successors were computed.
        levels: the sizes of the levels found in full (level 0: the initial state).
        partial: the states of the next level found before the limit was hit.
    """
    span = min(GROWTH_LEVELS, len(levels) - 1)
    if span == 0:  # its successors come from one symbolic step, found before the limit
        return f"the initial state alone has more than {partial} successors"
    found = sum(levels) + partial
    last, first = levels[-1], levels[-1 - span]
    rate = (last / first) ** (1 / span)
    estimate = sum(levels) + sum(last * rate**j for j in range(1, GROWTH_LEVELS + 1))
    about = f"{estimate:.0f}" if estimate < 1e6 else f"{estimate:.1e}"
    return (
        f"{explored} explored, each leading to {found / (explored + 1):.1f} on average; "
        f"breadth-first level {len(levels) - 1} holds {last} (x{rate:.2f} a level over the "
        f"last {span}): at that rate about {about} states by level "
        f"{len(levels) - 1 + GROWTH_LEVELS}"
    )


def _exclusive_successors(
    prog: Callable[[int, int], int], formula_id: int, support: int
) -> list[tuple[int, int]]:
    """(successor, letter) pairs: the empty letter (-1) and one per atom of the support."""
    pairs = [(prog(formula_id, 0), -1)]
    i = 0
    while support:
        if support & 1:
            pairs.append((prog(formula_id, 1 << i), i))
        support >>= 1
        i += 1
    return pairs


def _exclusive_guards(
    out: list[tuple[int, int]], atom_guards: list[Guard]
) -> list[tuple[Guard, int]]:
    """Guards (exact on the exclusive alphabet) from (letter, target) pairs."""
    by_target: dict[int, list[int]] = {}
    for letter, target in out:
        by_target.setdefault(target, []).append(letter)
    empty_target = out[0][1]  # the empty letter comes first
    result = []
    for target, letters in by_target.items():
        if target == empty_target:
            # every letter not sent elsewhere: no atom, or an atom outside the support
            others = [atom_guards[i] for t, ls in by_target.items() if t != target for i in ls]
            guard = ~disjunction(others)
        else:
            guard = disjunction(atom_guards[i] for i in letters)
        result.append((guard, target))
    return result


def _sink_text(
    targets: Callable[[int], tuple[int, ...]], accepting: frozenset[int], q: int
) -> str | None:
    """ "true" for a state that accepts whatever follows, "false" for the trap (whichever
    residual of theirs the minimizer kept); None for the others."""
    if targets(q) != (q,):
        return None
    return "true" if q in accepting else "false"


Cube = tuple[tuple[int, bool], ...]  # ((leaf formula id, polarity), ...)


class _Texts:
    """Residuals as text, for one compilation: its states share leaves and BDD nodes,
    so each leaf is written, and each node's cover found, once."""

    def __init__(self, engine: Engine) -> None:
        self.engine = engine
        self.covers: dict[int, list[Cube] | None] = {}
        self.leaves: dict[tuple[int, bool], str] = {}
        self.printed: ast.Printed = {}  # the leaves' ASTs share subtrees (Engine.to_ast)
        self.sizes: dict[int, tuple[object, int]] = {}  # their tree sizes (ast.tree_size)
        # the covers of a state's BDD nodes share their products: each written, and its
        # size counted, once
        self.cube_texts: dict[Cube, str] = {}
        self.cube_sizes: dict[Cube, int] = {}

    def state(self, res: int, alphabet: tuple[tuple[str, ...], bool] | None = None) -> str:
        """A state's residual: its BDD written as a short sum of products of leaves
        (with ``alphabet``: minus the products that the others imply there)."""
        node, strong = res >> 1, res & 1
        if node == 0:
            return "false" if strong else "end here"
        if node == 1:
            return "one more step" if strong else "true"
        cubes = _monotone_cover(self.engine, node, self.covers)
        if cubes is None or len(cubes) > 64:
            cubes = _isop_cover(self.engine, node)
        size = sum([self.cube_size(c) for c in cubes])
        if size > DESCRIPTION_SIZE_LIMIT:  # (a?){1000}: a union of 1000 suffixes per state
            return f"(a residual of {size} operators and atoms, too long to show)"
        if alphabet is not None and 1 < len(cubes) <= 6:
            cubes = _drop_implied(cubes, self, alphabet)
        return " | ".join([self.cube(c) for c in cubes])

    def cube(self, cube: Cube) -> str:
        """Leaves are atoms, unary or U/R/W nodes, which bind tighter than & and |: only
        a U/R/W leaf under ! needs parentheses."""
        text = self.cube_texts.get(cube)
        if text is None:
            text = " & ".join([self.literal(leaf, positive) for leaf, positive in cube]) or "true"
            self.cube_texts[cube] = text
        return text

    def cube_size(self, cube: Cube) -> int:
        """The operators and atoms of a product's leaves (``ast.tree_size``)."""
        size = self.cube_sizes.get(cube)
        if size is None:
            to_ast, sizes = self.engine.to_ast, self.sizes
            size = sum([ast.tree_size(to_ast(leaf), sizes) for leaf, _ in cube])
            self.cube_sizes[cube] = size
        return size

    def literal(self, leaf: int, positive: bool) -> str:
        text = self.leaves.get((leaf, positive))
        if text is None:
            engine = self.engine
            text = ast.to_string(engine.to_ast(leaf), memo=self.printed)
            if not positive:
                binary = engine.kind[leaf] in (UNTIL, RELEASE, WUNTIL)
                text = "!" + (f"({text})" if binary else text)
            self.leaves[leaf, positive] = text
        return text


def _monotone_cover(
    engine: Engine, u: int, memo: dict[int, list[Cube] | None]
) -> list[Cube] | None:
    """The prime products of a BDD that is monotone in its leaves (None if it is not):
    cover(u) = cover(lo) + leaf & cover(hi), minus the products cover(lo) subsumes."""
    if u < 2:
        return [()] if u == 1 else []
    if u in memo:
        return memo[u]
    lo, hi = engine.blo[u], engine.bhi[u]
    out: list[Cube] | None = None
    if engine.band(lo, engine.bnot(hi)) == 0:  # lo implies hi: monotone at this node
        low, high = _monotone_cover(engine, lo, memo), _monotone_cover(engine, hi, memo)
        if low is not None and high is not None:
            leaf = engine.var_leaf[engine.bvar[u]]
            low_sets = [frozenset(c) for c in low]
            out = list(low)
            for cube in high:
                if not any(ls <= frozenset(cube) for ls in low_sets):
                    out.append(((leaf, True), *cube))
    memo[u] = out
    return out


def _isop_cover(engine: Engine, node: int) -> list[Cube]:
    """An irredundant sum of products of any BDD (through ``Guard.cover``)."""
    guards: dict[int, Guard] = {0: FALSE, 1: TRUE}

    def guard(u: int) -> Guard:
        g = guards.get(u)
        if g is None:
            v = Guard.atom(f"§{engine.var_leaf[engine.bvar[u]]}")  # never an atom's name
            g = (v & guard(engine.bhi[u])) | (~v & guard(engine.blo[u]))
            guards[u] = g
        return g

    return [
        tuple((int(name[1:]), positive) for name, positive in cube) for cube in guard(node).cover()
    ]


def _drop_implied(
    cubes: list[Cube], texts: _Texts, alphabet: tuple[tuple[str, ...], bool]
) -> list[Cube]:
    """Drop products implied by the others: same minimal DFA without them."""
    atoms, exclusive = alphabet
    engine = texts.engine

    def formula(products: list[Cube]) -> ast.Formula:
        terms = []
        for cube in products:
            lits = [
                engine.to_ast(leaf) if positive else ast.Not(engine.to_ast(leaf))
                for leaf, positive in cube
            ]
            term = lits[0] if lits else ast.Const(True)
            for lit in lits[1:]:
                term = ast.And(term, lit)
            terms.append(term)
        out = terms[0]
        for term in terms[1:]:
            out = ast.Or(out, term)
        return out

    def language(products: list[Cube]) -> tuple:
        dfa = compile_formula(formula(products), atoms, exclusive, describe=False)
        return dfa.edges, dfa.accepting

    keep = list(cubes)
    reference = language(keep)
    for cube in sorted(cubes, key=lambda c: -len(texts.cube(c))):
        trial = [c for c in keep if c != cube]
        if trial and language(trial) == reference:
            keep = trial
    return keep


# ----------------------------------------------------------------------------- public API


def compile(
    formula: str,
    atoms: Iterable[str] | None = None,
    exclusive: bool = False,
    *,
    max_states: int | None = DEFAULT_MAX_STATES,
    name: str = "task",
    syntax: Syntax = "todirl",
    progress: Progress | None = None,
) -> Task:
    """Compile one formula to a ``Task`` with a minimal, complete DFA.

    Args:
        formula: LTLf and/or regex text, e.g. ``"F(O1 & F O2) & G !OB"``.
        atoms: the alphabet's atoms; default: the formula's, in order of appearance.
            Names in the formula must be among them.
        exclusive: at most one atom holds per step (n + 1 letters).
        max_states: the most states the construction may explore (``None``: no limit).
        name: the task's name.
        syntax: whose conventions the formula follows: ``"todirl"``, ``"spot"`` or
            ``"ltlf2dfa"`` (docs/syntax-compatibility.md).
        progress: called with ``(name, explored, found)`` while a large automaton is
            explored (see :func:`compile_formula`).

    Returns:
        The compiled task.

    Raises:
        SpecError: a syntax error, an unknown atom, or too many states.

    Warns:
        AmbiguousSyntaxWarning: a form the other tools read otherwise (``spec.parse``).
        TrivialTaskWarning: the task is unsatisfiable or valid.

    >>> task = compile("F a & G !b")
    >>> task.dfa.num_states, task.dfa.accepts([{"a"}]), task.dfa.accepts([{"a"}, {"b"}])
    (3, True, False)
    """
    declared = None if atoms is None else _atom_names(atoms)
    tree = parse(formula, atoms=declared, syntax=syntax)
    alphabet = declared if declared is not None else ast.atoms_of(tree)
    try:
        dfa = compile_formula(
            tree,
            alphabet,
            bool(exclusive),
            max_states=max_states,
            progress=None if progress is None else functools.partial(progress, name),
        )
    except RecursionError:
        raise SpecError("the formula is nested too deeply to compile") from None
    task = Task(
        name=name,
        source=formula.strip(),
        atoms=alphabet,
        exclusive=bool(exclusive),
        dfa=dfa,
        formula=tree,
        syntax=syntax,
    )
    warn_if_trivial(name, dfa)
    return task


def _atom_names(atoms: Iterable[str]) -> tuple[str, ...]:
    if isinstance(atoms, str):
        atoms = atoms.replace(",", " ").split()
    try:
        names = tuple(atoms)
    except TypeError:
        raise SpecError(
            f"atoms must be a list of names or a string of names, not {atoms!r}"
        ) from None
    for a in names:
        if not isinstance(a, str) or not a or '"' in a or "\n" in a:
            raise SpecError(
                f"atom names must be non-empty strings without quotes or newlines, not {a!r} "
                '(a name that is not an identifier is written in quotes: F "door open")'
            )
    if len(set(names)) != len(names):
        raise SpecError(f"duplicate atoms in {list(names)}")
    return names


def loads(
    text: str,
    *,
    file: str | None = None,
    max_states: int | None = DEFAULT_MAX_STATES,
    syntax: Syntax = "todirl",
    progress: Progress | None = None,
) -> dict[str, Task]:
    """Compile every task of a ``.task`` file's text.

    ``syntax`` is how the formulas read unless the file starts with a ``syntax``
    statement (``syntax spot``); warnings as for :func:`compile`. ``progress`` is called
    with ``(task name, explored, found)`` while a large automaton is explored.

    Returns:
        Task name -> ``Task``, in file order.

    Raises:
        SpecError: anything wrong in the text, with file, line, column and caret.
    """
    syntax = file_syntax(text, syntax, file)  # type: ignore[assignment]
    spec = parse_file(text, file, syntax=syntax)
    labeling: dict[str, frozenset[str]] = {b.label: frozenset(b.atoms) for b in spec.bindings}
    labeling.update({name: frozenset() for name in spec.ignored})
    tasks = {}
    for task in spec.tasks:
        atoms = spec.atoms if spec.atoms is not None else _task_atoms(task.formula, labeling)
        try:
            dfa = compile_formula(
                task.formula,
                atoms,
                spec.exclusive,
                max_states=max_states,
                simplify_descriptions=True,
                progress=None if progress is None else functools.partial(progress, task.name),
            )
        except StateLimitError as err:
            raise StateLimitError(f"task '{task.name}': {err.message}", file=file) from None
        except RecursionError:
            raise SpecError(
                f"task '{task.name}' is nested too deeply to compile", file=file
            ) from None
        tasks[task.name] = Task(
            name=task.name,
            source=task.source,
            atoms=atoms,
            exclusive=spec.exclusive,
            dfa=dfa,
            labeling=labeling,
            ignore_unknown=spec.ignore_unknown,
            formula=task.formula,
            syntax=syntax,
        )
        warn_if_trivial(task.name, dfa, file=file)
    return tasks


def _task_atoms(formula: ast.Formula, labeling: Mapping[str, frozenset[str]]) -> tuple[str, ...]:
    names = dict.fromkeys(ast.atoms_of(formula))
    for atoms in labeling.values():
        for a in sorted(atoms):
            names.setdefault(a, None)
    return tuple(names)


def load(
    path: str | os.PathLike[str],
    *,
    max_states: int | None = DEFAULT_MAX_STATES,
    syntax: Syntax = "todirl",
    progress: Progress | None = None,
) -> dict[str, Task]:
    """Compile every task of a ``.task`` file. Errors name the file; ``progress`` as
    for :func:`loads`.

    Raises:
        SpecError: the file cannot be read, is not a regular file, is larger than
            ``spec.limits.MAX_FILE_BYTES``, is not UTF-8, or has a mistake in it.
    """
    name = str(path)
    text = read_text(read_task_file(path), name)
    if not text.strip():
        raise EmptySpecError("empty file: no atoms, definitions or tasks", file=name)
    return loads(text, file=name, max_states=max_states, syntax=syntax, progress=progress)
