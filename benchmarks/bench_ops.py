"""DFA toolbox timings: products, equivalence, formats, drawing, and the CLI's start-up.

Run: ``.venv/bin/python -m benchmarks ops``.

* ``F a1 & ... & F ak`` over k non-exclusive atoms by k−1 intersections
  (2^k states), then equivalence with the same conjunction built in the other
  order (they are equal, so the whole product is explored), and a
  counterexample search against the conjunction missing one conjunct;
* the seed-like ordered task ``F(a1 & F(a2 & … F ak)) & G !b`` over an
  exclusive alphabet for growing k;
* JSON and HOA round trips and DOT text of the largest automaton;
* ``todirl --help`` and ``todirl compile`` wall time in a fresh process.
"""

from __future__ import annotations

import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from functools import reduce
from pathlib import Path
from typing import TypeVar

from automata import formats, ops
from automata.dfa import DFA
from automata.guards import Guard
from automata.render import to_dot


def _eventually(atom: str, atoms: tuple[str, ...], exclusive: bool = False) -> DFA:
    return DFA.from_table(
        [{Guard.atom(atom): 1, "else": 0}, {"else": 1}], [1], atoms, exclusive=exclusive
    )


def _ordered(k: int) -> DFA:
    """F(a1 & F(a2 & ... F ak)) & G !b over exclusive atoms a1..ak, b (k + 2 states)."""
    atoms = (*(f"a{i}" for i in range(1, k + 1)), "b")
    b = Guard.atom("b")
    table: list[dict[object, int]] = []
    for i in range(k):
        table.append({Guard.atom(f"a{i + 1}"): i + 1, b: k + 1, "else": i})
    table.append({b: k + 1, "else": k})
    table.append({"else": k + 1})
    return DFA.from_table(table, [k], atoms, exclusive=True)


T = TypeVar("T")


def _time(fn: Callable[[], T], repeat: int = 3) -> tuple[float, T]:
    """The least wall time over ``repeat`` (>= 1) calls of ``fn()``, and the last result."""
    times = []
    for _ in range(max(repeat, 1)):
        t0 = time.perf_counter()
        result = fn()
        times.append(time.perf_counter() - t0)
    return min(times), result


def _conjunction_row(k: int) -> DFA:
    """Prints the row of ``F a1 & ... & F ak``; returns the conjunction."""
    atoms = tuple(f"a{i}" for i in range(k))
    parts = [_eventually(a, atoms) for a in atoms]
    t_int, conj = _time(lambda: reduce(ops.intersection, parts), repeat=1)
    other = reduce(ops.intersection, reversed(parts))
    missing = reduce(ops.intersection, parts[:-1])
    t_eq, same = _time(lambda: ops.equivalent(conj, other), repeat=1)
    t_ne, witness = _time(lambda: ops.equivalent(conj, missing), repeat=1)
    assert same is None and witness is not None
    print(
        f"{k:>3} {conj.num_states:>7} {t_int:>12.3f} {t_eq:>11.3f} {t_ne:>11.3f} {len(witness):>11}"
    )
    return conj


def _ordered_row(k: int) -> None:
    """Prints the row of the ordered task with k steps."""
    d = _ordered(k)
    t_c, c = _time(lambda: ops.complement(d))
    t_e, r = _time(lambda: ops.equivalent(d, ops.complement(c)))
    assert r is None
    print(f"{k:>3} {d.num_states:>7} {t_c:>13.4f} {t_e:>9.4f}")


def main() -> None:
    print("conjunction of k 'F a_i' (non-exclusive, 2^k states)")
    print(
        f"{'k':>3} {'states':>7} {'intersect s':>12} {'equiv(=) s':>11} {'equiv(≠) s':>11} "
        f"{'witness len':>11}"
    )
    biggest = [_conjunction_row(k) for k in (4, 6, 8)][-1]

    print("\nordered task F(a1 & F(a2 & ... F ak)) & G !b (exclusive), complement + equivalence")
    print(f"{'k':>3} {'states':>7} {'complement s':>13} {'equiv s':>9}")
    for k in (5, 20, 80):
        _ordered_row(k)

    t_json, _ = _time(lambda: formats.from_json(formats.to_json(biggest)))
    t_hoa, _ = _time(lambda: formats.from_hoa(formats.to_hoa(biggest)))
    t_dot, _ = _time(lambda: to_dot(biggest))
    print(
        f"\n{biggest.num_states}-state DFA, {biggest.num_edges} edges: JSON round trip "
        f"{t_json:.3f} s, HOA round trip {t_hoa:.3f} s, DOT text {t_dot:.3f} s"
    )

    todirl = Path(sys.executable).parent / "todirl"
    if todirl.exists():
        with tempfile.TemporaryDirectory() as tmp:
            task = Path(tmp) / "seed.json"
            formats.save(_ordered(3), task)
            for args in (["--help"], ["compile", str(task)]):
                walls = []
                for _ in range(5):
                    t0 = time.perf_counter()
                    subprocess.run([str(todirl), *args], capture_output=True, check=True)
                    walls.append(time.perf_counter() - t0)
                print(
                    f"todirl {args[0]}: median {statistics.median(walls):.3f} s wall "
                    f"(min {min(walls):.3f} s) over 5 fresh processes"
                )


if __name__ == "__main__":
    main()
