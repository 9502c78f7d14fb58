"""Hypothesis strategies: random formulas (every operator, regexes included) and traces."""

from __future__ import annotations

from hypothesis import strategies as st

from spec import ast

ATOMS = ("a", "b", "c", "d")


def letters(atoms: tuple[str, ...]) -> st.SearchStrategy[ast.Formula]:
    """Propositional letters as the parser builds them inside regexes (! & only)."""
    base = st.one_of(
        st.sampled_from([ast.Atom(a) for a in atoms]),
        st.sampled_from([ast.Const(True), ast.Const(False)]),
    )
    return st.recursive(
        base,
        lambda inner: st.one_of(st.builds(ast.Not, inner), st.builds(ast.And, inner, inner)),
        max_leaves=3,
    )


def regexes(atoms: tuple[str, ...]) -> st.SearchStrategy[ast.Regex]:
    base = st.builds(ast.Letter, letters(atoms))

    def extend(inner: st.SearchStrategy[ast.Regex]) -> st.SearchStrategy[ast.Regex]:
        bounds = st.tuples(st.integers(0, 2), st.integers(0, 2)).map(sorted)
        return st.one_of(
            st.builds(ast.Concat, inner, inner),
            st.builds(ast.Union, inner, inner),
            st.builds(ast.Star, inner),
            st.builds(lambda r, b: ast.Repeat(r, b[0], b[1]), inner, bounds),
            st.builds(lambda r, low: ast.Repeat(r, low, None), inner, st.integers(0, 2)),
        )

    return st.recursive(base, extend, max_leaves=4)


def formulas(atoms: tuple[str, ...] = ATOMS, max_leaves: int = 8) -> st.SearchStrategy[ast.Formula]:
    """Random LTLf+regex formulas over ``atoms`` (depth ≤ 6 with these sizes)."""
    base: st.SearchStrategy[ast.Formula] = st.one_of(
        st.sampled_from([ast.Atom(a) for a in atoms]),
        st.sampled_from([ast.Const(True), ast.Const(False), ast.Last()]),
        st.builds(ast.Match, regexes(atoms)),
    )
    unary = (ast.Not, ast.Next, ast.WeakNext, ast.Eventually, ast.Always)
    binary = (ast.And, ast.Or, ast.Implies, ast.Iff, ast.Until, ast.Release, ast.WeakUntil)

    def extend(inner: st.SearchStrategy[ast.Formula]) -> st.SearchStrategy[ast.Formula]:
        return st.one_of(
            st.builds(lambda op, x: op(x), st.sampled_from(unary), inner),
            st.builds(lambda op, x, y: op(x, y), st.sampled_from(binary), inner, inner),
        )

    return st.recursive(base, extend, max_leaves=max_leaves)


def depth(node: object) -> int:
    kids = [getattr(node, s) for s in getattr(node, "__slots__", ())]
    kids = [k for k in kids if hasattr(k, "__slots__")]
    return 1 + max((depth(k) for k in kids), default=0)


def traces(
    atoms: tuple[str, ...] = ATOMS, exclusive: bool = False, max_size: int = 8
) -> st.SearchStrategy[list[frozenset[str]]]:
    """Non-empty traces of letters over ``atoms`` (one atom or none when exclusive)."""
    if exclusive:
        letter = st.sampled_from([frozenset(), *(frozenset((a,)) for a in atoms)])
    else:
        letter = st.frozensets(st.sampled_from(atoms))
    return st.lists(letter, min_size=1, max_size=max_size)
