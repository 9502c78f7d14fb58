"""Benchmark: compiling formula families to minimal DFAs, against MONA and ltlf2dfa.

Each row: the family and size n, our minimal state count, its edges (one per
state and successor: ``F p1 & … & F pn`` has 3^n; the compiler never writes them
out, its diagram shared by the states needs n·2^(n-1) inner nodes, one per
distinct rest of a transition function, as MONA's BDD does; the column is counted
after the timing) and seconds (in-process ``spec.compile``, best of 3 runs), and
in the same run, taken in turns with ours (each best of 3 where a run takes under
``MONA_REPEAT_BELOW``, so that both see the same moments of a noisy machine), where
installed, MONA's (``mona -q -u -w`` on the program ltlf2dfa writes; its count
includes a dummy initial state, so we print MONA − 1, and MONA accepts the
empty trace for G/WX/R formulas where we never do: there we compare with the
minimal DFA of our language plus the empty trace)
and ltlf2dfa's ``to_dfa()`` (what its users call: MONA plus DOT through sympy).
``ratio`` is their seconds over ours (> 1: we are faster). Seconds are CPU
seconds (ours: this process's; MONA's and ltlf2dfa's: theirs, children
included), so that the ratio holds on a shared, loaded machine too.

Run: ``python -m benchmarks spec`` (``BENCH_SPEC_QUICK=1`` for a short run).
"""

from __future__ import annotations

import os
import random
import re
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable

import spec
from automata.dfa import DFA
from automata.minimize import minimize

MONA_TIMEOUT = float(os.environ.get("BENCH_MONA_TIMEOUT", "60"))
QUICK = os.environ.get("BENCH_SPEC_QUICK") == "1"
MONA_REPEAT_BELOW = 1.0  # MONA runs shorter than this (seconds) are repeated, as ours


# ----------------------------------------------------------------------------- families


def f_conj(n: int) -> str:
    return " & ".join(f"F p{i}" for i in range(1, n + 1))


def g_and_f(n: int) -> str:
    return " & ".join(["G p1", *(f"F p{i}" for i in range(2, n + 1))])


def ordered(n: int) -> str:
    text = f"F p{n}"
    for i in range(n - 1, 0, -1):
        text = f"F(p{i} & {text})"
    return text


def ordered_safe(n: int) -> str:
    return f"{ordered(n)} & G !q"


def response(n: int) -> str:
    return " & ".join(f"G(p{i} -> F q{i})" for i in range(1, n + 1))


def until_right(n: int) -> str:
    text = f"p{n}"
    for i in range(n - 1, 0, -1):
        text = f"p{i} U ({text})"
    return text


def until_left(n: int) -> str:
    text = "p1"
    for i in range(2, n + 1):
        text = f"({text}) U p{i}"
    return text


def x_chain(n: int) -> str:
    return "X " * n + "p"


def nth_from_end(n: int) -> str:
    # p holds at the n-th step from the end: F(p & X X ... X last) with n - 1 X's
    return "F(p & " + "X " * (n - 1) + "last)" if n > 1 else "F(p & last)"


def declare(n: int) -> str:
    """A conjunction of n Declare templates, template i over its own atoms a_i, b_i:
    existence, response, precedence, not-coexistence, chain response, in turn."""
    templates = [
        "F a{i}",
        "G(a{i} -> F b{i})",
        "(!b{i} U a{i}) | G !b{i}",
        "!(F a{i} & F b{i})",
        "G(a{i} -> X b{i})",
    ]
    return " & ".join(f"({templates[i % len(templates)].format(i=i)})" for i in range(n))


def chain_response(n: int) -> str:
    return " & ".join(f"G(p{i} -> X q{i})" for i in range(1, n + 1))


def random_formula(rng: random.Random, depth: int, atoms: tuple[str, ...]) -> str:
    if depth == 0 or rng.random() < 0.2:
        return rng.choice(atoms)
    op = rng.choice(["!", "X", "F", "G", "&", "|", "->", "U", "R"])
    if op in ("!", "X", "F", "G"):
        return f"{op}({random_formula(rng, depth - 1, atoms)})"
    left = random_formula(rng, depth - 1, atoms)
    right = random_formula(rng, depth - 1, atoms)
    return f"({left}) {op} ({right})"


# ----------------------------------------------------------------------------- runners


def _children_cpu() -> float:
    """CPU seconds of this process's finished children so far."""
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def ours(formula: str, exclusive: bool = False, repeat: int = 3) -> tuple[DFA, float]:
    best = float("inf")
    for _ in range(repeat):
        start = time.process_time()
        task = spec.compile(formula, exclusive=exclusive)
        best = min(best, time.process_time() - start)
    return task.dfa, best


def _mona_program(formula: str) -> str | None:
    try:
        from ltlf2dfa.ltlf2dfa import MonaProgram
        from ltlf2dfa.parser.ltlf import LTLfParser
    except ImportError:
        return None
    return MonaProgram(LTLfParser()(formula)).mona_program()


def mona(formula: str) -> tuple[int | None, float | None, bool]:
    """MONA's state count minus its dummy initial state, its seconds (process), and
    whether its automaton accepts the empty trace."""
    if shutil.which("mona") is None:
        return None, None, False
    program = _mona_program(formula)
    if program is None:
        return None, None, False
    with tempfile.NamedTemporaryFile("w", suffix=".mona", delete=False) as handle:
        handle.write(program)
        path = handle.name
    try:
        start = _children_cpu()
        out = subprocess.run(
            ["mona", "-q", "-u", "-w", path],
            capture_output=True,
            text=True,
            timeout=MONA_TIMEOUT,
            check=False,
        ).stdout
        seconds = _children_cpu() - start
    except subprocess.TimeoutExpired:
        return None, float("inf"), False
    finally:
        os.unlink(path)
    if "unsatisfiable" in out:
        return 1, seconds, False
    match = re.search(r"Automaton has (\d+) states", out)
    first = re.search(r"State 0: X+ -> state (\d+)", out)
    accepting = re.search(r"Accepting states: ([0-9 ]*)", out)
    eps = bool(first and accepting and first.group(1) in accepting.group(1).split())
    return (int(match.group(1)) - 1 if match else None), seconds, eps


def with_empty_trace(dfa: DFA) -> int:
    """States of the minimal DFA of our language plus the empty trace (MONA's reading)."""
    n = dfa.num_states
    edges = (*dfa.edges, dfa.edges[dfa.initial])
    return minimize(DFA(dfa.atoms, dfa.exclusive, edges, dfa.accepting | {n}, n)).num_states


def ltlf2dfa(formula: str) -> float | None:
    """Seconds of ltlf2dfa's to_dfa() in-process (None if not installed)."""
    try:
        from ltlf2dfa.parser.ltlf import LTLfParser
    except ImportError:
        return None
    start = time.process_time() + _children_cpu()
    LTLfParser()(formula).to_dfa()
    return time.process_time() + _children_cpu() - start


# ----------------------------------------------------------------------------- table


def _fmt(x: float | None) -> str:
    if x is None:
        return "-"
    if x == float("inf"):
        return f">{MONA_TIMEOUT:.0f}s"
    return f"{x:.4f}" if x < 10 else f"{x:.1f}"


def row(
    name: str,
    n: int,
    formula: str,
    *,
    exclusive: bool = False,
    use_mona: bool = True,
    use_ltlf2dfa: bool = False,
) -> dict:
    dfa, seconds = ours(formula, exclusive, repeat=1)
    m_states, m_seconds, m_eps = (
        mona(formula) if use_mona and not exclusive else (None, None, False)
    )
    for _ in range(0 if QUICK else 2):  # best of 3, taken in turns: both see the same load
        seconds = min(seconds, ours(formula, exclusive, repeat=1)[1])
        if m_seconds is not None and m_seconds < MONA_REPEAT_BELOW:
            m_seconds = min(m_seconds, mona(formula)[1] or m_seconds)
    states = dfa.num_states
    edges = sum(map(len, dfa.edges))
    use_ltlf2dfa = use_ltlf2dfa and states <= 16  # its DOT output through sympy is slow
    l_seconds = ltlf2dfa(formula) if use_ltlf2dfa and not exclusive else None
    if m_states is None:
        same = "-"
    elif m_states == states and not m_eps:
        same = "="
    elif m_eps and states <= 20_000 and with_empty_trace(dfa) == m_states:
        same = "= with ε"  # equal once we add the empty trace to ours, as MONA does
    else:
        same = f"DIFF {m_states}"
    ratio = (m_seconds / seconds) if m_seconds not in (None, float("inf")) else None
    print(
        f"{name:<16}{n:>4}{' ex' if exclusive else '   '} {states:>7} {edges:>7} "
        f"{_fmt(seconds):>9} | "
        f"{(m_states if m_states is not None else '-')!s:>7} {_fmt(m_seconds):>9} {same:<9}"
        f"{(f'{ratio:.1f}x' if ratio else '-'):>8} | ltlf2dfa {_fmt(l_seconds):>8}",
        flush=True,
    )
    return {
        "name": name,
        "n": n,
        "states": states,
        "edges": edges,
        "seconds": seconds,
        "mona_states": m_states,
        "same": same,
        "mona_seconds": m_seconds,
        "ltlf2dfa_seconds": l_seconds,
        "ratio": ratio,
    }


def main() -> None:
    print("family          n  ex  states   edges   seconds | MONA-1   seconds  count    MONA/us |")
    spec.compile("F a")  # build the parser once
    sizes: dict[str, tuple[Callable[[int], str], list[int]]] = {
        "F-conj": (f_conj, [2, 4, 6, 8, 10]),
        "G p1 & F..": (g_and_f, [2, 4, 6, 8, 10]),
        "ordered": (ordered, [4, 8, 12, 16, 18]),
        "ordered & G!q": (ordered_safe, [4, 8, 12, 16, 18]),
        "response": (response, [1, 2, 3, 4, 5]),
        "until right": (until_right, [4, 8, 12, 16, 18]),
        "until left": (until_left, [3, 4, 5, 6]),
        "X-chain": (x_chain, [5, 10, 20, 40]),
        "n-th from end": (nth_from_end, [2, 4, 6, 8, 10]),
        "declare": (declare, [2, 4, 6, 8]),
        "chain response": (chain_response, [1, 2, 3, 4, 5]),
    }
    if QUICK:
        sizes = {k: (f, ns[:3]) for k, (f, ns) in sizes.items()}
    rows = []
    for name, (family, ns) in sizes.items():
        for n in ns:
            rows.append(row(name, n, family(n), use_ltlf2dfa=n <= 4))
    for n in [8, 14] if not QUICK else [8]:
        rows.append(row("F-conj", n, f_conj(n), exclusive=True))
    rng = random.Random(2026)
    small_times = []
    mismatches = 0
    for i in range(10 if QUICK else 60):
        formula = random_formula(rng, 4, ("a", "b", "c", "d"))
        r = row("random", i, formula, use_ltlf2dfa=i < 5)
        if r["same"].startswith("DIFF"):
            mismatches += 1
            print(f"    count differs on: {formula}")
        if r["states"] <= 13:
            small_times.append(r["seconds"])
    if small_times:
        small_times.sort()
        print(
            f"\nsmall formulas (<= 13 states): {len(small_times)}, median "
            f"{1000 * small_times[len(small_times) // 2]:.2f} ms, max "
            f"{1000 * small_times[-1]:.2f} ms in-process"
        )
    print(f"formulas whose count differs from MONA's (ε taken into account): {mismatches}")
    behind = [
        f"{r['name']} {r['n']} ({r['ratio']:.2f}x)"
        for r in rows
        if r["name"] != "random" and r["ratio"] is not None and r["ratio"] < 1
    ]
    print(f"families where MONA is faster: {', '.join(behind) if behind else 'none'}")
    start = time.perf_counter()
    subprocess.run(
        [sys.executable, "-c", "import spec; spec.load('examples/tasks/temporal_gridworld.task')"],
        check=True,
    )
    print(f"fresh process: import spec + load the seed task: {time.perf_counter() - start:.3f} s")


if __name__ == "__main__":
    main()
