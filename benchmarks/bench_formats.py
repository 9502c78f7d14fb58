"""DFA file formats on wide exclusive alphabets: JSON and HOA, written and read back.

Run: ``.venv/bin/python -m benchmarks formats``.

The automaton is the seed-like ordered task ``F(a1 & F(a2 & F a3)) & G !b`` over
``n`` exclusive atoms (the other atoms are distractors), 5 states for every ``n``;
``exclusive atoms p0 … p999`` is a documented size. For each ``n`` it prints the
seconds of ``to_hoa`` / ``from_hoa`` / ``to_json`` / ``from_json`` and the HOA
text's size, and, as the baseline in the same run, the size and writing time of
the sum-of-products labels HOA used to carry (every letter of an edge written
out: n² symbols a state), for the sizes where that stays short. Ratios are
against the smallest ``n``: linear growth doubles with ``n``. The first read of a
process (it imports Lark and loads the HOA grammar's parser) is timed apart, on a
small file, before the table.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import TypeVar

from automata import formats
from automata.dfa import DFA, Edge
from automata.formats.hoa import _hoa_label
from automata.guards import TRUE, Guard

X = TypeVar("X")
Y = TypeVar("Y")

SIZES = (125, 250, 500, 1000, 2000)
BASELINE_UP_TO = 250  # the sum-of-products labels grow as n²: beyond this they take long


def wide_ordered(n: int) -> DFA:
    """``F(a1 & F(a2 & F a3)) & G !b`` over ``a1, a2, a3, b`` and ``n - 4`` distractors,
    with the guards the compiler gives it (``a1``, ``b``, ``!a1 & !b``, ...)."""
    atoms = ("a1", "a2", "a3", "b", *(f"p{i}" for i in range(n - 4)))
    a = [Guard.atom(f"a{i + 1}") for i in range(3)]
    b = Guard.atom("b")
    rows: list[tuple[Edge, ...]] = [((a[i], i + 1), (b, 4), (~a[i] & ~b, i)) for i in range(3)]
    rows += [((TRUE, 3),), ((TRUE, 4),)]
    return DFA(atoms, True, tuple(rows), frozenset({3}))


def _seconds(fn: Callable[[X], Y], arg: X) -> tuple[float, Y]:
    start = time.perf_counter()
    value = fn(arg)
    return time.perf_counter() - start, value


def _sum_of_products_chars(dfa: DFA) -> int:
    index = {a: i for i, a in enumerate(dfa.atoms)}
    return sum(len(_hoa_label(guard & dfa.care, index)) for row in dfa.edges for guard, _ in row)


def main() -> None:
    # the first read of a process imports Lark and loads the HOA parser's tables: timed
    # apart, so that the rows below measure reading alone
    t_first, _ = _seconds(formats.from_hoa, formats.to_hoa(wide_ordered(5)))
    print(f"first from_hoa of the process (Lark and the HOA parser loaded): {t_first:.3f} s")
    print(
        f"{'n':>6} {'to_hoa s':>9} {'from_hoa s':>11} {'to_json s':>10} {'from_json s':>12}"
        f" {'HOA chars':>10} {'ratio':>6} {'SOP chars':>10} {'SOP s':>7}"
    )
    first: int | None = None
    for n in SIZES:
        dfa = wide_ordered(n)
        t_write, hoa = _seconds(formats.to_hoa, dfa)
        t_read, back = _seconds(formats.from_hoa, hoa)
        t_jwrite, text = _seconds(formats.to_json, dfa)
        t_jread, jback = _seconds(formats.from_json, text)
        assert jback == dfa and back.num_states == dfa.num_states
        size = len(hoa)
        first = first or size
        baseline = ""
        if n <= BASELINE_UP_TO:
            t_sop, chars = _seconds(_sum_of_products_chars, dfa)
            baseline = f" {chars:>10} {t_sop:>7.2f}"
        print(
            f"{n:>6} {t_write:>9.3f} {t_read:>11.3f} {t_jwrite:>10.3f} {t_jread:>12.3f}"
            f" {size:>10} {size / first:>6.1f}{baseline}",
            flush=True,
        )


if __name__ == "__main__":
    main()
