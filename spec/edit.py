"""Edit a parsed task and see what the edit changes: drop a conjunct, compare the DFAs.

The seed's "incomplete DFA" is the complete task without ``G !OB``; with this
module that is one call::

    >>> from spec.compile import compile
    >>> complete = compile("F(O1 & F(O2 & F O3)) & G !OB", exclusive=True, name="complete")
    >>> incomplete, change = drop_diff(complete, "G !OB")
    >>> incomplete.source
    'F (O1 & F (O2 & F O3))'
    >>> change.states_a, change.states_b, change.relation
    (5, 4, 'a ⊂ b')
    >>> change.only_b   # a shortest trace the edit newly allows
    [frozenset({'O1'}), frozenset({'OB'}), frozenset({'O2'}), frozenset({'O3'})]

(``todirl diff FILE --task complete --drop "G !OB"`` prints the same.)
"""

from __future__ import annotations

from collections.abc import Sequence

from automata.errors import SpecError
from automata.ops import DiffSummary, diff
from spec import ast
from spec.compile import compile_formula
from spec.parse import parse
from spec.task import Task

__all__ = ["conjuncts", "drop_conjunct", "drop_diff", "without"]


def conjuncts(formula: ast.Formula) -> list[ast.Formula]:
    """The top-level conjuncts of a formula, left to right (``a & (b & c)`` -> a, b, c).

    A formula that is not a conjunction is its own single conjunct.
    """
    if isinstance(formula, ast.And):
        return conjuncts(formula.left) + conjuncts(formula.right)
    return [formula]


def _conjoin(parts: Sequence[ast.Formula]) -> ast.Formula:
    result = parts[-1]
    for part in reversed(parts[:-1]):
        result = ast.And(part, result)
    return result


def without(formula: ast.Formula, drop: ast.Formula) -> ast.Formula:
    """The formula with the conjunct(s) ``drop`` removed.

    Args:
        formula: the formula to edit.
        drop: one conjunct of it, or a conjunction of several of its conjuncts
            (each is removed once, wherever it stands).

    Returns:
        The conjunction of the remaining conjuncts, in their order.

    Raises:
        SpecError: ``drop`` is not a conjunct, or nothing would remain.
    """
    parts = conjuncts(formula)
    remaining = list(parts)
    for target in conjuncts(drop):
        if target not in remaining:
            listed = "; ".join(f"{i}. {ast.to_string(p)}" for i, p in enumerate(parts, start=1))
            raise SpecError(f"{ast.to_string(target)!r} is not a conjunct of "
                            f"{ast.to_string(formula)!r}; its conjuncts are: {listed}")
        remaining.remove(target)
    if not remaining:
        raise SpecError(f"dropping {ast.to_string(drop)!r} from {ast.to_string(formula)!r} "
                        "leaves no formula")
    return _conjoin(remaining)


def drop_conjunct(task: Task, conjunct: str | ast.Formula | int) -> Task:
    """The task without one of its top-level conjuncts, compiled again.

    Args:
        task: a compiled task that kept its syntax tree (``task.formula``),
            as ``spec.load``, ``spec.loads`` and ``spec.compile`` make them.
        conjunct: the conjunct as text (``"G !OB"``, parsed over the task's
            atoms), as a syntax tree, or by its 1-based position.

    Returns:
        A new task over the same atoms, alphabet and labeling; its ``source``
        is the edited formula and its name says what was dropped.

    Raises:
        SpecError: the task has no syntax tree, the conjunct does not parse or
            is not a conjunct of the task, or nothing would remain.
    """
    if task.formula is None:
        raise SpecError(f"task {task.name!r} kept no syntax tree to edit")
    parts = conjuncts(task.formula)
    node_types = ast.Formula.__args__  # type: ignore[attr-defined]
    if isinstance(conjunct, bool) or not isinstance(conjunct, (str, int, *node_types)):
        raise SpecError(f"a conjunct is given as text, a syntax tree or a position, "
                        f"not {type(conjunct).__name__}")
    if isinstance(conjunct, int):
        if not 1 <= conjunct <= len(parts):
            raise SpecError(f"task {task.name!r} has {len(parts)} conjunct(s); "
                            f"there is no conjunct {conjunct}")
        target = parts[conjunct - 1]
    elif isinstance(conjunct, str):
        target = parse(conjunct, atoms=task.atoms)
    else:
        target = conjunct
    edited = without(task.formula, target)
    dfa = compile_formula(edited, task.atoms, task.exclusive)
    return Task(
        name=f"{task.name} without {ast.to_string(target)}",
        source=ast.to_string(edited),
        atoms=task.atoms,
        exclusive=task.exclusive,
        dfa=dfa,
        labeling=task.labeling,
        ignore_unknown=task.ignore_unknown,
        formula=edited,
    )


def drop_diff(task: Task, conjunct: str | ast.Formula | int) -> tuple[Task, DiffSummary]:
    """Drop a conjunct and say what changed: ``(edited task, diff(task, edited))``.

    In the summary, ``a`` is the original task and ``b`` the edited one; as
    dropping a conjunct only weakens a task, ``only_a`` is always ``None`` and
    ``only_b`` is a shortest trace the edit newly accepts (``None`` if the
    conjunct was redundant).
    """
    edited = drop_conjunct(task, conjunct)
    return edited, diff(task.dfa, edited.dfa)
