"""Edit a parsed task and see what the edit changes: drop a constraint, compare the DFAs.

Dropping a part of a task means: if it is one of the task's top-level
conjuncts, remove that conjunct; otherwise replace every occurrence of it in
the formula by ``true`` (inside conjunctions it simply disappears, ``true U
x`` becomes ``F x``, and so on). Where the part occurs positively — not under
``!``, not on the left of ``->`` — this only ever *weakens* the task.

The seed's "incomplete DFA" is the complete task without "never reach OB";
with this module that is one call::

    >>> from spec.compile import compile
    >>> complete = compile("F(O1 & F(O2 & F O3)) & G !OB", exclusive=True, name="complete")
    >>> incomplete, change = drop_diff(complete, "G !OB")
    >>> incomplete.source
    'F (O1 & F (O2 & F O3))'
    >>> change.states_a, change.states_b, change.relation
    (5, 4, 'a ⊂ b')
    >>> change.only_b   # a shortest trace the edit newly allows
    [frozenset({'O1'}), frozenset({'O2'}), frozenset({'O3'}), frozenset({'OB'})]

The same with the safety constraint written inside the ``U``'s::

    >>> lenient = compile("!OB U (O1 & (!OB U (O2 & (!OB U O3))))", exclusive=True)
    >>> drop_conjunct(lenient, "!OB").source
    'F (O1 & F (O2 & F O3))'

(``todirl diff FILE --task complete --drop "G !OB"`` prints the same; there
``--drop`` also takes the name of a ``let`` definition.)
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence

from automata._deep import deep
from automata.errors import SpecError
from automata.ops import DiffSummary, diff
from spec import ast
from spec.compile import compile_formula
from spec.parse import parse
from spec.task import Task

__all__ = ["conjuncts", "drop_conjunct", "drop_diff", "replace_with_true", "without"]

TRUE = ast.Const(True)
FALSE = ast.Const(False)


def conjuncts(formula: ast.Formula) -> list[ast.Formula]:
    """The top-level conjuncts of a formula, left to right (``a & (b & c)`` -> a, b, c).

    A formula that is not a conjunction is its own single conjunct. Iterative: a
    conjunction of thousands of atoms is a chain that deep.
    """
    out: list[ast.Formula] = []
    stack = [formula]
    while stack:
        node = stack.pop()
        if isinstance(node, ast.And):
            stack += (node.right, node.left)
        else:
            out.append(node)
    return out


def _conjoin(parts: Sequence[ast.Formula]) -> ast.Formula:
    if not parts:
        return TRUE
    result = parts[-1]
    for part in reversed(parts[:-1]):
        result = ast.And(part, result)
    return result


def _remove_each(
    parts: Sequence[ast.Formula], wanted: Sequence[ast.Formula]
) -> list[ast.Formula] | None:
    """``parts`` with each of ``wanted`` removed once (as a multiset), or None if one is missing."""
    rest = list(parts)
    for w in wanted:
        if w not in rest:
            return None
        rest.remove(w)
    return rest


def without(formula: ast.Formula, drop: ast.Formula) -> ast.Formula:
    """The formula with the top-level conjunct(s) ``drop`` removed.

    Args:
        formula: the formula to edit.
        drop: one top-level conjunct of it, or a conjunction of several
            (each is removed once, wherever it stands).

    Returns:
        The conjunction of the remaining conjuncts, in their order.

    Raises:
        SpecError: ``drop`` is not a conjunct, or nothing would remain.
    """
    return deep(_without, formula, drop)  # == compares whole subtrees, recursively


def _without(formula: ast.Formula, drop: ast.Formula) -> ast.Formula:
    parts = conjuncts(formula)
    remaining = list(parts)
    for target in conjuncts(drop):
        if target not in remaining:
            listed = "; ".join(f"{i}. {ast.to_string(p)}" for i, p in enumerate(parts, start=1))
            raise SpecError(
                f"{ast.to_string(target)!r} is not a conjunct of "
                f"{ast.to_string(formula)!r}; its conjuncts are: {listed}"
            )
        remaining.remove(target)
    if not remaining:
        raise SpecError(
            f"dropping {ast.to_string(drop)!r} from {ast.to_string(formula)!r} leaves no formula"
        )
    return _conjoin(remaining)


# --------------------------------------------------------------------------- replacing by true


def _simplify(node: ast.Formula) -> ast.Formula:
    """Fold the constants one replacement can create (one level: children are simplified)."""
    match node:
        case ast.Not(arg=ast.Const(value=v)):
            return ast.Const(not v)
        case (
            ast.And(left=ast.Const(value=v), right=other)
            | ast.And(left=other, right=ast.Const(value=v))
        ):
            return other if v else FALSE
        case (
            ast.Or(left=ast.Const(value=v), right=other)
            | ast.Or(left=other, right=ast.Const(value=v))
        ):
            return TRUE if v else other
        case ast.Implies(left=ast.Const(value=v), right=other):
            return other if v else TRUE
        case ast.Implies(right=ast.Const(value=True)):
            return TRUE
        case ast.Until(left=ast.Const(value=True), right=right):
            return ast.Eventually(right)
        case ast.Until(right=ast.Const(value=True)) | ast.WeakUntil(right=ast.Const(value=True)):
            return TRUE
        case ast.WeakUntil(left=ast.Const(value=True)):
            return TRUE
        case ast.Eventually(arg=ast.Const(value=True)) | ast.Always(arg=ast.Const(value=True)):
            return TRUE
        case ast.Release(right=ast.Const(value=True)):
            return TRUE
    return node


def replace_with_true(node: ast.Formula, part: ast.Formula) -> tuple[ast.Formula, int]:
    """Replace every occurrence of ``part`` in ``node`` by ``true``, folding constants.

    An occurrence is a sub-tree equal to ``part``, or a run of conjuncts of a
    conjunction that together make ``part`` when ``part`` is itself a
    conjunction (``a & b`` occurs in ``a & b & c``). Regex letters are searched
    too.

    Returns:
        The new tree and the number of occurrences replaced.
    """
    count = 0
    wanted = conjuncts(part)

    def run() -> tuple[object, int]:
        nonlocal count
        count = 0  # run again from the start if the first try ran out of frames
        return go(node), count

    def go(n: object) -> object:
        nonlocal count
        if n == part:
            count += 1
            return TRUE
        if isinstance(n, ast.And) and len(wanted) > 1:
            rest = _remove_each(conjuncts(n), wanted)
            if rest is not None:
                count += 1
                return go(_conjoin(rest)) if rest else TRUE
        if not dataclasses.is_dataclass(n) or isinstance(n, type):
            return n
        changes = {}
        for f in dataclasses.fields(n):
            child = getattr(n, f.name)
            if dataclasses.is_dataclass(child) and not isinstance(child, type):
                new = go(child)
                if new is not child:
                    changes[f.name] = new
        if not changes:
            return n
        rebuilt = dataclasses.replace(n, **changes)  # type: ignore[type-var]
        return _simplify(rebuilt) if isinstance(rebuilt, ast.Formula.__args__) else rebuilt  # type: ignore[attr-defined]

    return deep(run)  # type: ignore[return-value]  # as deep as the tree


# --------------------------------------------------------------------------- tasks


def _target(
    task: Task,
    formula: ast.Formula,
    part: str | ast.Formula | int,
    definitions: Mapping[str, ast.Formula] | None,
) -> ast.Formula:
    node_types = ast.Formula.__args__  # type: ignore[attr-defined]
    if isinstance(part, bool) or not isinstance(part, (str, int, *node_types)):
        raise SpecError(
            f"a part to drop is given as text, a syntax tree or a position, "
            f"not {type(part).__name__}"
        )
    if isinstance(part, int):
        parts = conjuncts(formula)
        if not 1 <= part <= len(parts):
            raise SpecError(
                f"task {task.name!r} has {len(parts)} conjunct(s); there is no conjunct {part}"
            )
        return parts[part - 1]
    if isinstance(part, str):
        if definitions is not None and part.strip() in definitions:
            return definitions[part.strip()]
        return parse(part, atoms=task.atoms)
    return part


def drop_conjunct(
    task: Task,
    part: str | ast.Formula | int,
    *,
    definitions: Mapping[str, ast.Formula] | None = None,
) -> Task:
    """The task without one of its constraints, compiled again.

    Args:
        task: a compiled task that kept its syntax tree (``task.formula``),
            as ``spec.load``, ``spec.loads`` and ``spec.compile`` make them.
        part: what to drop: text (``"G !OB"``, parsed over the task's atoms,
            or the name of one of ``definitions``), a syntax tree, or the
            1-based position of a top-level conjunct. A top-level conjunct is
            removed; anything else is replaced by ``true`` wherever it occurs.
        definitions: ``let`` names the text may use (name -> resolved formula,
            e.g. from ``spec.parse_file(text).definitions``).

    Returns:
        A new task over the same atoms, alphabet and labeling; its ``source``
        is the edited formula and its name says what was dropped.

    Raises:
        SpecError: the task has no syntax tree, the part does not parse or
            does not occur in the task, or nothing would remain.
    """
    if task.formula is None:
        raise SpecError(f"task {task.name!r} kept no syntax tree to edit")
    target = _target(task, task.formula, part, definitions)
    parts = conjuncts(task.formula)
    if _remove_each(parts, conjuncts(target)) is not None:
        edited = without(task.formula, target)
    else:
        edited, count = replace_with_true(task.formula, target)
        if count == 0:
            listed = "; ".join(f"{i}. {ast.to_string(p)}" for i, p in enumerate(parts, start=1))
            raise SpecError(
                f"{ast.to_string(target)!r} does not occur in task {task.name!r} "
                f"({ast.to_string(task.formula)}); its conjuncts are: {listed}"
            )
        if edited == TRUE:
            raise SpecError(
                f"dropping {ast.to_string(target)!r} leaves nothing of task {task.name!r}"
            )
    dfa = compile_formula(edited, task.atoms, task.exclusive)
    what = part.strip() if isinstance(part, str) else ast.to_string(target)
    return Task(
        name=f"{task.name} without {what}",
        source=ast.to_string(edited),
        atoms=task.atoms,
        exclusive=task.exclusive,
        dfa=dfa,
        labeling=task.labeling,
        ignore_unknown=task.ignore_unknown,
        formula=edited,
    )


def drop_diff(
    task: Task,
    part: str | ast.Formula | int,
    *,
    definitions: Mapping[str, ast.Formula] | None = None,
) -> tuple[Task, DiffSummary]:
    """Drop a part of a task and say what changed: ``(edited task, diff(task, edited))``.

    In the summary, ``a`` is the original task and ``b`` the edited one; when
    the part occurred positively the edit only weakens the task, so
    ``only_a`` is ``None`` and ``only_b`` is a shortest trace the edit newly
    accepts (``None`` if the part was redundant).
    """
    edited = drop_conjunct(task, part, definitions=definitions)
    return edited, diff(task.dfa, edited.dfa)
