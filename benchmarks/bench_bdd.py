"""Benchmark: the project's BDD manager (``automata.bdd``) against the ``dd`` package.

The same operations, in the same order, on three managers: ours (nodes are ints,
operations closures over lists), ``dd.autoref`` (dd's pure-Python BDD, nodes
wrapped in reference-counted ``Function`` objects) and ``dd.cudd`` (CUDD in C, if
dd was built with it). Workloads:

- ``cubes``: the compiler's shape — every cube over n variables (3^n of them, as
  the edges of ``F p1 & … & F pn``) built literal by literal, then OR-ed in groups;
  many small operations, most of them answered by the memo tables.
- ``queens``: the N-queens constraints conjoined (few large operations).
- ``3-cnf``: random clauses over 20 variables conjoined (seeded).

Each row checks that all managers agree (the number of satisfying assignments) and
prints seconds and ``dd/ours`` (> 1: ours is faster). Run:
``python -m benchmarks bdd`` (needs ``pip install "todirl[bench]"`` for dd).
"""

from __future__ import annotations

import itertools
import random
import time
from collections.abc import Callable
from typing import Any

from automata.bdd import BDD


class _Ours:
    """Our manager behind the small interface the workloads use."""

    name = "ours"

    def __init__(self, n: int) -> None:
        self.m = BDD()
        self.true, self.false = 1, 0
        self.n = n

    def var(self, i: int) -> int:
        return self.m.mk(i, 0, 1)

    def and_(self, u: int, v: int) -> int:
        return self.m.and_(u, v)

    def or_(self, u: int, v: int) -> int:
        return self.m.or_(u, v)

    def not_(self, u: int) -> int:
        return self.m.not_(u)

    def count(self, u: int) -> int:
        m, memo = self.m, {0: 0, 1: 1}

        def level(x: int) -> int:
            return self.n if x < 2 else m.var[x]

        def go(x: int) -> int:  # models over the variables from level(x) on
            if x not in memo:
                lo, hi = m.lo[x], m.hi[x]
                memo[x] = go(lo) * (1 << (level(lo) - level(x) - 1)) + go(hi) * (
                    1 << (level(hi) - level(x) - 1)
                )
            return memo[x]

        return go(u) << level(u)


class _DD:
    """A ``dd`` manager (``dd.autoref`` or ``dd.cudd``) behind the same interface."""

    def __init__(self, module: Any, name: str, n: int) -> None:
        self.name = name
        self.b = module.BDD()
        self.names = [f"x{i}" for i in range(n)]
        self.b.declare(*self.names)
        self.true, self.false = self.b.true, self.b.false
        self.n = n

    def var(self, i: int) -> Any:
        return self.b.var(self.names[i])

    def and_(self, u: Any, v: Any) -> Any:
        return u & v

    def or_(self, u: Any, v: Any) -> Any:
        return u | v

    def not_(self, u: Any) -> Any:
        return ~u

    def count(self, u: Any) -> int:
        return int(self.b.count(u, nvars=self.n))


def cubes(m: Any, n: int) -> Any:
    """Every cube over n variables (a literal or nothing per variable), OR-ed by the
    number of positive literals; returns the OR of the groups' conjunctions of pairs."""
    lits = [(m.var(i), m.not_(m.var(i))) for i in range(n)]
    groups: dict[int, Any] = {}
    for signs in itertools.product((0, 1, 2), repeat=n):
        cube = m.true
        for i in reversed(range(n)):  # bottom variable first, as the compiler builds
            if signs[i] < 2:
                cube = m.and_(lits[i][signs[i]], cube)
        k = signs.count(0)
        groups[k] = m.or_(groups.get(k, m.false), cube)
    out = m.false
    for a, b in itertools.pairwise(groups.values()):
        out = m.or_(out, m.and_(b, m.not_(a)))  # exactly k true
    return out


def queens(m: Any, n: int) -> Any:
    """The N-queens problem on variables x[r * n + c] (one queen per row, no attacks)."""
    x = [[m.var(r * n + c) for c in range(n)] for r in range(n)]
    out = m.true
    for r in range(n):
        row = m.false
        for c in range(n):
            row = m.or_(row, x[r][c])
        out = m.and_(out, row)
    for r, c in itertools.product(range(n), repeat=2):
        for r2, c2 in itertools.product(range(n), repeat=2):
            if (r, c) < (r2, c2) and (r == r2 or c == c2 or abs(r - r2) == abs(c - c2)):
                out = m.and_(out, m.not_(m.and_(x[r][c], x[r2][c2])))
    return out


def cnf(m: Any, n: int, clauses: int = 80, seed: int = 2026) -> Any:
    """A conjunction of random 3-clauses over n variables."""
    rng = random.Random(seed)
    out = m.true
    for _ in range(clauses):
        clause = m.false
        for i in rng.sample(range(n), 3):
            v = m.var(i)
            clause = m.or_(clause, v if rng.random() < 0.5 else m.not_(v))
        out = m.and_(out, clause)
    return out


def managers() -> dict[str, Callable[[int], Any]]:
    """Name -> a function making a fresh manager over n variables."""
    out: dict[str, Callable[[int], Any]] = {"ours": _Ours}
    try:
        import dd.autoref
    except ImportError:
        print('dd is not installed: pip install "todirl[bench]"')
        return out
    out["dd.autoref"] = lambda n: _DD(dd.autoref, "dd.autoref", n)
    try:
        import dd.cudd
    except ImportError:
        print("dd was built without CUDD: dd.cudd is skipped")
    else:
        out["dd.cudd"] = lambda n: _DD(dd.cudd, "dd.cudd", n)
    return out


def row(name: str, work: Callable[[Any, int], Any], n: int, variables: int) -> None:
    times: dict[str, float] = {}
    counts: dict[str, int] = {}
    for name_, make in managers().items():
        best = float("inf")
        for _ in range(3):  # a fresh manager each time: no memo table survives
            m = make(variables)
            start = time.perf_counter()
            result = work(m, n)
            best = min(best, time.perf_counter() - start)
        times[name_] = best
        counts[name_] = m.count(result)
    if len(set(counts.values())) != 1:
        raise AssertionError(f"{name} {n}: the managers disagree: {counts}")
    ours = times["ours"]
    cells = "  ".join(
        f"{k} {t:.4f} s ({t / ours:.2f}x)" if k != "ours" else f"ours {t:.4f} s"
        for k, t in times.items()
    )
    print(f"{name:<8}{n:>3}  models {counts['ours']:<12} {cells}", flush=True)


def main() -> None:
    print("workload  n  (dd's seconds over ours in parentheses: > 1, ours is faster)")
    for n in (6, 8, 9):
        row("cubes", cubes, n, n)
    for n in (5, 6, 7):
        row("queens", queens, n, n * n)
    for n in (20, 24):
        row("3-cnf", cnf, n, n)


if __name__ == "__main__":
    main()
