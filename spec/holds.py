"""The reference evaluator: does a finite trace satisfy a formula?

docs/semantics.md, Semantics 3–4.

A direct, recursive reading of the LTLf semantics of De Giacomo & Vardi
(IJCAI 2013) on finite, non-empty traces, with regular expressions matched
against whole suffixes. It is written independently of the compiler and
serves as its oracle in the tests: slow (polynomial in the trace length per
node) and obviously right.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from functools import cache

from spec import ast
from spec.parse import Syntax, parse

__all__ = ["holds"]

Letter = frozenset[str]


def _letter(label: object) -> Letter:
    if label is None:
        return frozenset()
    if isinstance(label, str):
        return frozenset((label,))
    return frozenset(label)  # type: ignore[call-overload]


def holds(
    formula: str | ast.Formula, trace: Iterable[object], *, syntax: Syntax = "todirl"
) -> bool:
    """True iff the finite trace satisfies the formula at its first step.

    Args:
        formula: a formula (text in the task language, or an AST).
        syntax: how a formula given as text reads (see ``spec.parse``).
        trace: labels, one per step; a label is an iterable of atom names, a single
            atom name, or ``None`` (no atom). The empty trace satisfies nothing.

    Returns:
        Whether ``trace, 0 |= formula``.

    >>> holds("F b", [{"a"}, {"b"}]), holds("X a", [{"a"}]), holds("WX a", [{"a"}])
    (True, False, True)
    >>> holds("X a", [{"a"}], syntax="spot")  # Spot's LTLf: X is the weak next
    True
    """
    node = parse(formula, syntax=syntax) if isinstance(formula, str) else formula
    word = tuple(_letter(label) for label in trace)
    if not word:
        return False
    evaluator = _Evaluator(word)
    return evaluator.at(node, 0)


class _Evaluator:
    """Memoised truth of (node, position) on one word; position ``i`` always < len(word)."""

    def __init__(self, word: Sequence[Letter]) -> None:
        self.word = word
        self.n = len(word)
        self.at = cache(self._at)
        self.ends = cache(self._ends)

    def _at(self, node: ast.Formula, i: int) -> bool:
        n = self.n
        at = self.at
        match node:
            case ast.Atom(name):
                return name in self.word[i]
            case ast.Const(value):
                return value
            case ast.Last():
                return i == n - 1
            case ast.Not(arg):
                return not at(arg, i)
            case ast.And(left, right):
                return at(left, i) and at(right, i)
            case ast.Or(left, right):
                return at(left, i) or at(right, i)
            case ast.Implies(left, right):
                return (not at(left, i)) or at(right, i)
            case ast.Iff(left, right):
                return at(left, i) == at(right, i)
            case ast.Next(arg):
                return i + 1 < n and at(arg, i + 1)
            case ast.WeakNext(arg):
                return i + 1 >= n or at(arg, i + 1)
            case ast.Eventually(arg):
                return any(at(arg, j) for j in range(i, n))
            case ast.Always(arg):
                return all(at(arg, j) for j in range(i, n))
            case ast.Until(left, right):
                return any(
                    at(right, j) and all(at(left, k) for k in range(i, j)) for j in range(i, n)
                )
            case ast.WeakUntil(left, right):
                return any(
                    at(right, j) and all(at(left, k) for k in range(i, j)) for j in range(i, n)
                ) or all(at(left, j) for j in range(i, n))
            case ast.Release(left, right):
                # right holds at every j until (and including) the first j where left holds.
                for j in range(i, n):
                    if not at(right, j):
                        return False
                    if at(left, j):
                        return True
                return True
            case ast.Match(regex):
                return n in self.ends(regex, i)
            case ast.Name(name):
                raise ValueError(f"unresolved name {name!r}: parse with spec.parse first")
        raise TypeError(f"not a formula node: {node!r}")

    def _ends(self, regex: ast.Regex, i: int) -> frozenset[int]:
        """All j with word[i:j] in the language of ``regex`` (0 <= i <= j <= n)."""
        match regex:
            case ast.Letter(formula):
                return frozenset((i + 1,)) if i < self.n and self.at(formula, i) else frozenset()
            case ast.Concat(left, right):
                return frozenset(k for j in self.ends(left, i) for k in self.ends(right, j))
            case ast.Union(left, right):
                return self.ends(left, i) | self.ends(right, i)
            case ast.Star(arg):
                return self._repeat(arg, i, 0, None)
            case ast.Repeat(arg, low, high):
                return self._repeat(arg, i, low, high)
        raise TypeError(f"not a regex node: {regex!r}")

    def _repeat(self, arg: ast.Regex, i: int, low: int, high: int | None) -> frozenset[int]:
        frontier = frozenset((i,))  # ends after exactly k repetitions
        result: set[int] = set(frontier) if low == 0 else set()
        seen_at: dict[frozenset[int], int] = {}
        k = 0
        while high is None or k < high:
            frontier = frozenset(e for j in frontier for e in self.ends(arg, j))
            k += 1
            if not frontier:
                break
            if k >= low:
                result |= frontier
            if high is None and k >= low:
                if frontier in seen_at:  # the frontiers cycle: nothing new from here on
                    break
                seen_at[frontier] = k
        return frozenset(result)
